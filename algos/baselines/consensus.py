"""Consensus-protocol rendezvous controller with the unicycle conversion of thesis App. A.4.

The consensus protocol ``xdot_i = -gain * sum_{j in N(i)} (x_i - x_j)`` (thesis 4.4.2) gives a
desired planar velocity; a PD law turns it into unicycle commands:

* double integrator: ``a_v = K1 (v_d - v)``, ``a_w = K2 wrap(phi_d - phi) + D2 (w_d - w)``;
* single integrator: ``v = v_d``, ``w = K2 wrap(phi_d - phi)``;

with ``phi_d = atan2(ydot, xdot)``, ``w_d = 0`` and ``v_d = min(|xdot|, v_max) cos(phi_d - phi)``
(the projection onto the heading, so that an agent facing away first turns instead of driving
off; with it the unicycle may also reverse). Commands are divided by the task's action scales and
clipped to [-1, 1]. The gains were tuned by hand on ``pszoo/RendezvousGlobal-v0``.

It reads the positions of each agent's neighbours from the task's shared neighbour data, so it
uses exactly the information of the neighbourhood graph (global or Delta-disk).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_envs.core import SwarmTask
from swarm_envs.world import wrap_angle


@dataclass(frozen=True)
class ConsensusController:
    """Batched consensus + PD controller; :meth:`act` returns actions ``(E, N, 2)``."""

    gain: float = 0.2
    k1: float = 4.0
    k2: float = 8.0
    d2: float = 2.0

    def desired_velocity(self, task: SwarmTask) -> np.ndarray:
        """Consensus velocity ``(E, N, 2)`` from the current neighbourhood (zero for isolated agents)."""
        nb = task.nb if task.nb is not None else task.compute_neighborhood()
        E, N = task.num_envs, task.n_agents
        g = nb.group
        vx = np.bincount(g, weights=nb.dx, minlength=E * N)
        vy = np.bincount(g, weights=nb.dy, minlength=E * N)
        return self.gain * np.stack([vx, vy], axis=-1).reshape(E, N, 2)

    def act(self, task: SwarmTask) -> np.ndarray:
        """Actions ``(E, N, 2)`` in [-1, 1] for the task's current state."""
        u = task.unicycle
        xdot = self.desired_velocity(task)
        speed = np.minimum(np.hypot(xdot[..., 0], xdot[..., 1]), u.v_max)
        err = wrap_angle(np.arctan2(xdot[..., 1], xdot[..., 0]) - task.theta)
        err = np.where(speed > 0, err, 0.0)
        v_d = speed * np.cos(err)
        v, w = task.vel[..., 0], task.vel[..., 1]
        if u.dynamics == "double":
            a_v = self.k1 * (v_d - v)
            a_w = self.k2 * err + self.d2 * (0.0 - w)
        else:
            a_v, a_w = v_d, self.k2 * err
        actions = np.stack([a_v / u.v_max, a_w / u.omega_max], axis=-1)
        return np.where(task.alive[..., None], np.clip(actions, -1.0, 1.0), 0.0)
