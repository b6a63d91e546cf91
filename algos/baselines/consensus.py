"""Consensus-protocol rendezvous controller with the unicycle conversion of thesis App. A.4.

The consensus protocol ``xdot_i = -gain * sum_{j in N(i)} (x_i - x_j)`` (thesis 4.4.2) gives a
desired planar velocity; the PD law of :mod:`algos.baselines.unicycle` turns it into unicycle
commands. The gains were tuned by hand on ``pszoo/RendezvousGlobal-v0``.

It reads the positions of each agent's neighbours from the task's shared neighbour data, so it
uses exactly the information of the neighbourhood graph (global or Delta-disk).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from algos.baselines.unicycle import PDGains, velocity_to_actions
from swarm_envs.core import SwarmTask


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
        return velocity_to_actions(task, self.desired_velocity(task), PDGains(self.k1, self.k2, self.d2))
