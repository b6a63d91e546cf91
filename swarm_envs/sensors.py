"""Sensors and histogram observations of the chapter-3 robots (thesis 3.2-3.3), batched.

* :func:`proximity`: IR proximity sensors as ring segments around the body: sensor ``s`` looks
  along bearing ``beta_s`` (CCW from the heading) and covers ``|phi - beta_s| <= half_width``; its
  reading is ``1 - gap / max_range`` for the nearest robot whose centre bearing lies in the
  segment (``gap`` = distance between the two body surfaces) or the wall along the segment's
  axis (``gap`` = distance from the body surface to the wall), 0 when nothing is within range.
* :func:`distance_histogram`, :func:`bearing_histogram`, :func:`joint_histogram`: counts of the
  neighbours within the sensing range per distance bin (``[0, d_c]``), bearing bin
  (``[-pi, pi)``) or both, divided by ``n - 1`` (``n`` active agents) so they lie in [0, 1].
* :func:`path_histogram`: the shortest-path partition of 3.2 — per (distance x bearing) cell the
  smallest normalised shortest-path length to a point of interest that a neighbour in that cell
  reports; 1 for empty cells (and for neighbours without a path).
"""

from __future__ import annotations

import numpy as np

from swarm_envs.native import core_kernels
from swarm_envs.neighbors import Neighborhood
from swarm_envs.world import wrap_angle


def pair_geometry(pos: np.ndarray, theta: np.ndarray, alive: np.ndarray, body_radius: float):
    """Surface gaps ``(E, i, j)`` between bodies (``inf`` for pairs with an inactive robot and on the
    diagonal) and the CCW bearing of ``j`` in ``i``'s frame; shared by all sensor groups of a step."""
    diff = pos[:, None, :, :] - pos[:, :, None, :]  # (E, i, j, 2): j relative to i
    gap = np.hypot(diff[..., 0], diff[..., 1]) - 2.0 * body_radius
    phi = wrap_angle(np.arctan2(diff[..., 1], diff[..., 0]) - theta[..., None])
    n = pos.shape[1]
    other = alive[:, None, :] & alive[:, :, None] & ~np.eye(n, dtype=bool)
    return np.where(other, gap, np.inf), phi


def proximity(
    pos: np.ndarray,
    theta: np.ndarray,
    alive: np.ndarray,
    size: float,
    directions: np.ndarray,
    half_width: float,
    max_range: float,
    body_radius: float,
    pairs: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Readings ``(E, N, S)`` in [0, 1] of ``S`` ring-segment sensors per agent (0 for inactive agents).

    ``pairs``: :func:`pair_geometry` of this state, when already computed. With the swarm core's kernels
    (:mod:`swarm_envs.native`) the readings come from one native pass over the same expressions (the same
    numbers; ``pairs`` is then not needed)."""
    directions = np.asarray(directions, dtype=np.float64)
    if core_kernels.available():
        return core_kernels.proximity(pos, theta, alive, size, directions, half_width, max_range, body_radius)
    gap, phi = pair_geometry(pos, theta, alive, body_radius) if pairs is None else pairs
    in_seg = np.abs(wrap_angle(phi[..., None] - directions)) <= half_width  # (E, i, j, S)
    robot_gap = np.where(in_seg, gap[..., None], np.inf).min(axis=2)  # (E, i, S)
    # wall along the segment's axis
    ang = theta[..., None] + directions  # (E, i, S)
    ux, uy = np.cos(ang), np.sin(ang)
    x, y = pos[..., 0:1], pos[..., 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(ux > 0, (size - x) / ux, np.where(ux < 0, -x / ux, np.inf))
        ty = np.where(uy > 0, (size - y) / uy, np.where(uy < 0, -y / uy, np.inf))
    wall_gap = np.minimum(tx, ty) - body_radius
    g = np.maximum(np.minimum(robot_gap, wall_gap), 0.0)
    reading = np.clip(1.0 - g / max_range, 0.0, 1.0)
    return np.where(alive[..., None], reading, 0.0)


def _bins(nb: Neighborhood, radius: float, d_bins: int, b_bins: int) -> tuple[np.ndarray, np.ndarray]:
    db = np.clip((nb.dist / radius * d_bins).astype(np.intp), 0, d_bins - 1)
    phi = np.arctan2(nb.sin_bearing, nb.cos_bearing)
    bb = np.clip(((phi + np.pi) / (2.0 * np.pi) * b_bins).astype(np.intp), 0, b_bins - 1)
    return db, bb


def _count(nb: Neighborhood, cell: np.ndarray, cells: int, alive: np.ndarray) -> np.ndarray:
    E, N = nb.num_envs, nb.n_agents
    flat = (nb.env * N + nb.src) * cells + cell
    h = np.bincount(flat, minlength=E * N * cells).reshape(E, N, cells).astype(np.float64)
    others = np.maximum(alive.sum(axis=1) - 1, 1)[:, None, None]
    return h / others


def distance_histogram(nb: Neighborhood, radius: float, bins: int, alive: np.ndarray) -> np.ndarray:
    """``(E, N, bins)``: neighbours per distance bin over ``[0, radius]``, divided by ``n - 1``."""
    db, _ = _bins(nb, radius, bins, 1)
    return _count(nb, db, bins, alive)


def bearing_histogram(nb: Neighborhood, bins: int, alive: np.ndarray) -> np.ndarray:
    """``(E, N, bins)``: neighbours per bearing bin over ``[-pi, pi)``, divided by ``n - 1``."""
    _, bb = _bins(nb, 1.0, 1, bins)
    return _count(nb, bb, bins, alive)


def joint_histogram(nb: Neighborhood, radius: float, d_bins: int, b_bins: int, alive: np.ndarray) -> np.ndarray:
    """``(E, N, d_bins * b_bins)``: neighbours per (distance, bearing) cell (row-major), / ``n - 1``."""
    db, bb = _bins(nb, radius, d_bins, b_bins)
    return _count(nb, db * b_bins + bb, d_bins * b_bins, alive)


def path_histogram(nb: Neighborhood, radius: float, d_bins: int, b_bins: int, path: np.ndarray) -> np.ndarray:
    """``(E, N, d_bins * b_bins)``: per cell the minimum normalised path length ``path (E, N)`` in
    [0, 1] of the neighbours in it; 1 where no neighbour is."""
    E, N = nb.num_envs, nb.n_agents
    cells = d_bins * b_bins
    db, bb = _bins(nb, radius, d_bins, b_bins)
    out = np.ones(E * N * cells)
    np.minimum.at(out, (nb.env * N + nb.src) * cells + db * b_bins + bb, path[nb.env, nb.dst])
    return out.reshape(E, N, cells)
