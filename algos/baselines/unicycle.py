"""Desired planar velocities to unicycle commands (the PD conversion of thesis App. A.4).

Shared by the scripted baselines: a controller computes a desired velocity ``xdot (E, N, 2)`` per
agent and :func:`velocity_to_actions` turns it into normalised unicycle actions:

* double integrator: ``a_v = K1 (v_d - v)``, ``a_w = K2 wrap(phi_d - phi) + D2 (w_d - w)``;
* single integrator: ``v = v_d``, ``w = K2 wrap(phi_d - phi)``;

with ``phi_d = atan2(ydot, xdot)``, ``w_d = 0`` and ``v_d = min(|xdot|, v_max) cos(phi_d - phi)`` (the
projection onto the heading: an agent facing away first turns instead of driving off, and may
reverse). Commands are divided by the task's action scales and clipped to [-1, 1]; inactive slots
get zeros.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_envs.core import SwarmTask
from swarm_envs.world import wrap_angle


@dataclass(frozen=True)
class PDGains:
    """Gains of the conversion (hand-tuned on ``pszoo/RendezvousGlobal-v0``)."""

    k1: float = 4.0
    k2: float = 8.0
    d2: float = 2.0


def velocity_to_actions(task: SwarmTask, xdot: np.ndarray, gains: PDGains = PDGains()) -> np.ndarray:
    """Actions ``(E, N, 2)`` in [-1, 1] that steer each agent of ``task`` along ``xdot (E, N, 2)``."""
    u = task.unicycle
    speed = np.minimum(np.hypot(xdot[..., 0], xdot[..., 1]), u.v_max)
    err = wrap_angle(np.arctan2(xdot[..., 1], xdot[..., 0]) - task.theta)
    err = np.where(speed > 0, err, 0.0)
    v_d = speed * np.cos(err)
    v, w = task.vel[..., 0], task.vel[..., 1]
    if u.dynamics == "double":
        a_v = gains.k1 * (v_d - v)
        a_w = gains.k2 * err + gains.d2 * (0.0 - w)
    else:
        a_v, a_w = v_d, gains.k2 * err
    actions = np.stack([a_v / u.v_max, a_w / u.omega_max], axis=-1)
    return np.where(task.alive[..., None], np.clip(actions, -1.0, 1.0), 0.0)
