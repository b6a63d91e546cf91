"""Voronoi-partition pursuit of Zhou et al. (2016), the scripted pursuit baseline of thesis 4.4.3.

Zhou, Z., Zhang, W., Ding, J., Huang, H., Stipanovic, D. M., Tomlin, C. J. (2016): "Cooperative
pursuit with Voronoi partitions", Automatica 72. Every pursuer whose Voronoi cell shares a boundary
with the evader's cell moves at full speed towards the midpoint of that shared boundary (this
shrinks the evader's cell); every other pursuer moves straight at the evader. The thesis compares
its learned pursuit policies against this strategy (Figs 4.8, 4.9), noting that it was not designed
for an evader twice as fast as the pursuers.

Geometry
--------
The evader's cell is computed as in :mod:`swarm_envs.evader` (ridges as intervals on bisectors,
:func:`swarm_envs.evader.ridge_interval`), with every pursuer:

* walls: the pursuers as they are, the world box ``[0, L]^2`` bounding the cell;
* torus: the 3 x 3 periodic images of every pursuer around the evader, and the square of side
  ``L`` centred on the evader (the bisectors with the evader's own images) bounding the cell — the
  exact Voronoi cell on the torus. A pursuer touches the cell through the image with the longest
  shared boundary.

To keep the step cost independent of ``N``, the cell is built from the ``max_sites`` nearest
pursuer images (default 24, far above the usual 4–8 Voronoi neighbours of the evader); a pursuer
outside them counts as not touching the cell. Pursuers use the full state (Zhou et al. assume the
evader is always visible), also in the local-observation presets. Only one evader per copy is
supported. Desired velocities ``v_max * unit direction`` become unicycle actions through the PD
conversion of :mod:`algos.baselines.unicycle`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from algos.baselines.unicycle import PDGains, velocity_to_actions
from swarm_envs.core import SwarmTask
from swarm_envs.evader import ridge_interval

_OFFSETS = np.array([(i, j) for i in (-1.0, 0.0, 1.0) for j in (-1.0, 0.0, 1.0)])  # (9, 2)


@dataclass(frozen=True)
class VoronoiPursuit:
    """Batched Voronoi pursuit; :meth:`act` returns actions ``(E, N, 2)`` for a single-evader task."""

    max_sites: int = 24
    gains: PDGains = PDGains()

    def __post_init__(self) -> None:
        if isinstance(self.max_sites, bool) or not isinstance(self.max_sites, (int, np.integer)) or self.max_sites < 1:
            raise ValueError(f"max_sites must be a positive int, got {self.max_sites!r}")

    @staticmethod
    def check_task(task: SwarmTask) -> np.ndarray:
        """The evader positions ``(E, 2)``; raises ``ValueError`` unless ``task`` has exactly one evader."""
        ev = getattr(task, "evaders", None)
        if ev is None:
            raise ValueError(f"VoronoiPursuit needs a pursuit task with an evader, got {type(task).__name__}")
        if ev.shape[1] != 1:
            raise ValueError(f"VoronoiPursuit supports one evader per copy, the task has {ev.shape[1]}")
        return ev[:, 0, :]

    def targets(self, task: SwarmTask) -> tuple[np.ndarray, np.ndarray]:
        """Where each pursuer heads, as a displacement from the pursuer ``(E, N, 2)`` (minimal image
        on the torus), and whether it shares a boundary with the evader's cell ``(E, N)`` bool."""
        e = self.check_task(task)
        E, N = task.num_envs, task.n_agents
        size = task.geom.size
        rel0 = task.geom.displacement(task.pos - e[:, None, :])  # pursuer - evader, minimal image
        if task.geom.torus:
            rel = (rel0[:, None, :, :] + size * _OFFSETS[None, :, None, :]).reshape(E, 9 * N, 2)
            alive = np.tile(task.alive, (1, 9))
            site = np.full((E, 2), 0.5 * size)  # the evader at the centre of its periodic square
        else:
            rel, alive, site = rel0, task.alive, e
        dist = np.where(alive, np.hypot(rel[..., 0], rel[..., 1]), np.inf)
        C = rel.shape[1]
        K = min(self.max_sites, C)
        rows = np.arange(E)[:, None]
        keep = np.sort(np.argpartition(dist, K - 1, axis=1)[:, :K], axis=1) if K < C else np.tile(np.arange(C), (E, 1))
        rel_k, dist_k = rel[rows, keep], dist[rows, keep]
        valid = np.isfinite(dist_k) & (dist_k > 0)
        safe = np.where(valid, dist_k, 1.0)
        sel = np.tile(np.arange(K), (E, 1))
        _, eta_v, lower, upper = ridge_interval(site, rel_k, valid, sel, safe, size)
        length = np.where(valid, np.maximum(upper - lower, 0.0), 0.0)
        with np.errstate(invalid="ignore"):  # empty ridges may be (inf, -inf)
            t_mid = np.where(length > 0, 0.5 * (lower + upper), 0.0)
        # boundary midpoint (relative to the evader) minus the pursuer image (relative to the evader)
        to_mid = 0.5 * rel_k + t_mid[..., None] * eta_v - rel_k
        # scatter back to (E, tiles, N) and pick, per pursuer, the image with the longest boundary
        full_len = np.zeros((E, C))
        full_len[rows, keep] = length
        full_dir = np.zeros((E, C, 2))
        full_dir[rows, keep] = to_mid
        tiles = C // N
        full_len, full_dir = full_len.reshape(E, tiles, N), full_dir.reshape(E, tiles, N, 2)
        best = np.argmax(full_len, axis=1)  # (E, N)
        shares = np.take_along_axis(full_len, best[:, None, :], axis=1)[:, 0] > 0
        to_boundary = np.take_along_axis(full_dir, best[:, None, :, None], axis=1)[:, 0]
        direction = np.where(shares[..., None], to_boundary, -rel0)
        shares &= task.alive
        return np.where(task.alive[..., None], direction, 0.0), shares

    def desired_velocity(self, task: SwarmTask) -> np.ndarray:
        """Full-speed velocity towards each pursuer's target ``(E, N, 2)`` (zero where it is reached)."""
        d, _ = self.targets(task)
        norm = np.hypot(d[..., 0], d[..., 1])
        unit = d / np.where(norm > 0, norm, 1.0)[..., None]
        return task.unicycle.v_max * unit

    def act(self, task: SwarmTask) -> np.ndarray:
        """Actions ``(E, N, 2)`` in [-1, 1] for the task's current state."""
        return velocity_to_actions(task, self.desired_velocity(task), self.gains)
