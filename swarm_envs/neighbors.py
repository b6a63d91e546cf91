"""Neighbour engine: one pairwise computation per env step, shared by observations, rewards,
evaders and communication protocols.

The neighbourhood graph is the global graph (all other active agents) or the Delta-disk graph
``d_ij <= comm_radius`` (thesis 4.4.1), with minimal-image distances on a torus. It is found
either densely (broadcasting over ``(E, N, N)``) or with one :class:`scipy.spatial.cKDTree` over
all env copies (env copies are stacked along a third, periodic coordinate spaced ``3 r`` apart,
``boxsize`` handles the torus). Both paths evaluate every pair quantity with the same elementwise
expressions on the same inputs, so their results are identical, bit for bit. ``backend="auto"``
uses the kd-tree for a finite radius when the dense ``(E, N, N)`` arrays would exceed
``DENSE_MAX_PAIRS`` entries, or when ``N >= KDTREE_MIN_AGENTS`` and the disk covers less than
``SPARSE_FRACTION`` of the world (a sparse graph). At the thesis's density (``d_c = 40`` in a
100 x 100 world, half of all pairs are neighbours) broadcasting is faster than any tree, also for
N = 1000.

Result layout (:class:`Neighborhood`):

* *edges*: directed pairs ``(env, i, j)`` sorted lexicographically, with per-edge quantities;
* *padded*: the edges of agent ``i`` in the rows ``0..count-1`` of a ``(E, N, K)`` block (in
  increasing ``j``), padding rows masked out. ``K = N - 1`` unless ``max_neighbors`` caps it, in
  which case the ``K`` nearest neighbours are kept (ties by index).

Angles are counter-clockwise (mathematical convention): the bearing of ``j`` seen from ``i`` is
``phi_ij = atan2(dy, dx) - theta_i`` with ``(dx, dy) = p_j - p_i``; the relative orientation
``theta_ij`` (thesis A.2) is the bearing of ``i`` seen from ``j``. They are stored as cosines
and sines, computed from the unit displacement and the headings without any ``atan2``;
coincident agents have no direction (all four are 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

from swarm_envs.native import core_kernels
from swarm_envs.world import Geometry

Backend = Literal["auto", "dense", "kdtree"]
BACKENDS: tuple[str, ...] = ("auto", "dense", "kdtree")
#: ``backend="auto"`` uses the kd-tree above this many dense pair entries ``E * N * N`` ...
DENSE_MAX_PAIRS = 4_000_000
#: ... or from this many agents when the disk covers less than this share of the world.
KDTREE_MIN_AGENTS = 256
SPARSE_FRACTION = 0.15


@dataclass
class Neighborhood:
    """Neighbour data of one env step (see the module docstring for the layout)."""

    num_envs: int
    n_agents: int
    # edges (M,)
    env: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    dx: np.ndarray  # (M,) x of p_dst - p_src (minimal image)
    dy: np.ndarray
    dist: np.ndarray
    cos_bearing: np.ndarray
    sin_bearing: np.ndarray
    cos_rel: np.ndarray | None  # None when computed with ``with_rel_orient=False``
    sin_rel: np.ndarray | None
    count: np.ndarray  # (E, N) neighbourhood size |N(i)| (before any cap)
    # padded (E, N, K) block
    k: int
    keep: np.ndarray | None  # (M,) bool edge kept in the padded block; None = all
    slot: np.ndarray | None  # (M_kept,) flat index into E*N*K; None = edges fill the block in order
    mask: np.ndarray  # (E, N, K) bool
    idx: np.ndarray  # (E, N, K) neighbour index (0 in padding rows)

    @property
    def group(self) -> np.ndarray:
        """Flat (env, i) id ``env * N + src`` of every edge."""
        return self.env * self.n_agents + self.src

    @property
    def disp(self) -> np.ndarray:
        """Displacement ``p_dst - p_src`` per edge, ``(M, 2)``."""
        return np.stack([self.dx, self.dy], axis=-1)

    @property
    def bearing(self) -> np.ndarray:
        """CCW bearing ``phi_ij`` in ``[-pi, pi]`` per edge."""
        return np.arctan2(self.sin_bearing, self.cos_bearing)

    @property
    def rel_orient(self) -> np.ndarray:
        """Relative orientation ``theta_ij`` in ``[-pi, pi]`` per edge."""
        return np.arctan2(self.sin_rel, self.cos_rel)

    def adjacency(self) -> np.ndarray:
        """The neighbourhood graph as a dense bool matrix ``(E, N, N)``."""
        adj = np.zeros((self.num_envs, self.n_agents, self.n_agents), dtype=bool)
        adj[self.env, self.src, self.dst] = True
        return adj

    def dense(self, values: np.ndarray, fill: float = np.inf) -> np.ndarray:
        """Per-edge ``values`` (M,) as a dense ``(E, N, N)`` matrix (``fill`` off the graph)."""
        out = np.full((self.num_envs, self.n_agents, self.n_agents), fill)
        out[self.env, self.src, self.dst] = values
        return out

    def padded(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter per-edge ``values`` (M, ...) into a ``(E, N, K, ...)`` block."""
        shape = (self.num_envs, self.n_agents, self.k, *values.shape[1:])
        if self.slot is None:
            return values.reshape(shape)
        out = np.full((self.num_envs * self.n_agents * self.k, *values.shape[1:]), fill, dtype=values.dtype)
        out[self.slot] = values if self.keep is None else values[self.keep]
        return out.reshape(shape)

    def padded_columns(self, cols: list[np.ndarray], dtype: type = np.float32) -> np.ndarray:
        """Stack per-edge columns into a zero-padded ``(E, N, K, len(cols))`` block of ``dtype``."""
        shape = (self.num_envs, self.n_agents, self.k, len(cols))
        if self.slot is None:
            return np.stack(cols, axis=-1).astype(dtype, copy=False).reshape(shape)
        rows = np.empty((self.slot.size, len(cols)), dtype=dtype)
        for c, col in enumerate(cols):
            rows[:, c] = col if self.keep is None else col[self.keep]
        out = np.zeros((shape[0] * shape[1] * shape[2], len(cols)), dtype=dtype)
        out[self.slot] = rows
        return out.reshape(shape)


def _resolve_backend(backend: str, num_envs: int, n_agents: int, radius: float | None, size: float) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"neighbor_backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        if radius is None:
            return "dense"
        big = num_envs * n_agents * n_agents > DENSE_MAX_PAIRS
        sparse = n_agents >= KDTREE_MIN_AGENTS and np.pi * radius**2 < SPARSE_FRACTION * size**2
        return "kdtree" if big or sparse else "dense"
    if backend == "kdtree" and radius is None:
        raise ValueError("neighbor_backend='kdtree' needs a finite comm_radius")
    return backend


@lru_cache(maxsize=16)
def _complete_edges(num_envs: int, n_agents: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All directed pairs ``i != j`` of every copy, in lexicographic order (read-only)."""
    off = ~np.eye(n_agents, dtype=bool)
    src, dst = np.nonzero(off)
    env = np.repeat(np.arange(num_envs), src.size)
    out = (env, np.tile(src, num_envs), np.tile(dst, num_envs))
    for a in out:
        a.flags.writeable = False
    return out


def _off_diagonal(a: np.ndarray) -> np.ndarray:
    """Entries ``[e, i, j], i != j`` of ``(E, N, N, ...)`` in lexicographic order, flattened."""
    E, N = a.shape[:2]
    tail = a.shape[3:]
    flat = a.reshape(E, N * N, *tail)[:, 1:]
    return flat.reshape(E, N - 1, N + 1, *tail)[:, :, :N].reshape(E * N * (N - 1), *tail)


def _direction_terms(dx, dy, dist, ci, si, cj=None, sj=None):
    """cos/sin of the bearing (seen from i) and of the relative orientation (i seen from j;
    ``None`` when ``cj`` is not given)."""
    inv = 1.0 / np.maximum(dist, 1e-300)
    ux, uy = dx * inv, dy * inv
    if cj is None:
        return ux * ci + uy * si, uy * ci - ux * si, None, None
    return ux * ci + uy * si, uy * ci - ux * si, -(ux * cj + uy * sj), ux * sj - uy * cj


def compute_neighborhood(
    geom: Geometry,
    pos: np.ndarray,
    theta: np.ndarray,
    alive: np.ndarray,
    radius: float | None,
    max_neighbors: int | None = None,
    backend: Backend = "auto",
    with_rel_orient: bool = True,
) -> Neighborhood:
    """Neighbourhoods of all active agents; ``radius=None`` is the global graph.

    ``with_rel_orient=False`` skips the relative orientation (``cos_rel``/``sin_rel`` are None).
    """
    E, N = alive.shape
    backend = _resolve_backend(backend, E, N, radius, geom.size)
    complete = backend == "dense" and radius is None and bool(alive.all())
    if complete and core_kernels.available():  # the same numbers in one pass (tests/test_swarm_native.py)
        env, src, dst = _complete_edges(E, N)
        dx, dy, dist, cos_bearing, sin_bearing, cos_rel, sin_rel = core_kernels.complete_pairs(
            pos, theta, geom.size, geom.torus, with_rel_orient
        )
        count_flat = np.full(E * N, N - 1, dtype=np.intp)
    else:
        env, src, dst, dx, dy, dist, count_flat, cos_bearing, sin_bearing, cos_rel, sin_rel = _pairs_numpy(
            geom, pos, theta, alive, radius, backend, complete, with_rel_orient
        )
    k = max(N - 1, 1) if max_neighbors is None else max(min(max_neighbors, N - 1), 1)
    keep: np.ndarray | None = None
    if count_flat.max(initial=0) > k:
        # keep the k nearest per agent (ties by index), in increasing index order
        group = env * N + src
        starts = np.concatenate([[0], np.cumsum(count_flat)[:-1]])
        by_dist = np.lexsort((dst, dist, group))
        rank_d = np.empty_like(by_dist)
        rank_d[by_dist] = np.arange(by_dist.size) - starts[group[by_dist]]
        keep = rank_d < k
        kept_group = group[keep]
        kept_dst = dst[keep]
    else:
        kept_group, kept_dst = None, dst
    if kept_dst.size == E * N * k:
        slot = None  # every row valid, edges already in block order
        mask = np.ones((E, N, k), dtype=bool)
        idx = kept_dst.reshape(E, N, k)
    else:
        kept_counts = count_flat if kept_group is None else np.bincount(kept_group, minlength=E * N)
        kept_starts = np.cumsum(kept_counts) - kept_counts
        row0 = np.repeat(np.arange(E * N) * k - kept_starts, kept_counts)  # slot of each group's first row
        slot = row0 + np.arange(kept_dst.size)
        mask = np.zeros(E * N * k, dtype=bool)
        mask[slot] = True
        idx = np.zeros(E * N * k, dtype=np.intp)
        idx[slot] = kept_dst
        mask, idx = mask.reshape(E, N, k), idx.reshape(E, N, k)
    return Neighborhood(
        num_envs=E,
        n_agents=N,
        env=env,
        src=src,
        dst=dst,
        dx=dx,
        dy=dy,
        dist=dist,
        cos_bearing=cos_bearing,
        sin_bearing=sin_bearing,
        cos_rel=cos_rel,
        sin_rel=sin_rel,
        count=count_flat.reshape(E, N),
        k=k,
        keep=keep,
        slot=slot,
        mask=mask,
        idx=idx,
    )


def _pairs_numpy(geom, pos, theta, alive, radius, backend, complete, with_rel_orient):
    """Edges (env, src, dst), their dx, dy, dist, the counts per agent and the direction terms, in numpy."""
    E, N = alive.shape
    if backend == "dense":
        px, py = pos[..., 0], pos[..., 1]
        dx_d = geom.displacement(px[:, None, :] - px[:, :, None])
        dy_d = geom.displacement(py[:, None, :] - py[:, :, None])
        if complete:  # complete graph: a fixed edge pattern
            env, src, dst = _complete_edges(E, N)
            dx, dy = _off_diagonal(dx_d), _off_diagonal(dy_d)
            dist = np.sqrt(dx * dx + dy * dy)
            count_flat = np.full(E * N, N - 1, dtype=np.intp)
        else:
            d2_d = dx_d * dx_d + dy_d * dy_d
            if radius is None:
                ok = np.ones((E, N, N), dtype=bool)
            else:
                ok = d2_d <= radius * radius
            if not alive.all():
                ok &= alive[:, :, None] & alive[:, None, :]
            ok.reshape(E, N * N)[:, :: N + 1] = False  # no self-edges
            group, dst = np.nonzero(ok.reshape(E * N, N))
            env, src = np.divmod(group, N)
            flat = group * N + dst
            dx, dy, d2 = (a.reshape(-1).take(flat) for a in (dx_d, dy_d, d2_d))
            dist = np.sqrt(d2)
            count_flat = np.bincount(group, minlength=E * N)
    else:
        env, src, dst = _kdtree_edges(geom, pos, alive, radius)
        disp = geom.displacement(pos[env, dst] - pos[env, src])
        dx, dy = disp[:, 0], disp[:, 1]
        d2 = dx * dx + dy * dy
        ok = d2 <= radius * radius  # exact radius test with the shared expression
        env, src, dst, dx, dy = env[ok], src[ok], dst[ok], dx[ok], dy[ok]
        dist = np.sqrt(d2[ok])
        count_flat = np.bincount(env * N + src, minlength=E * N)
    # edges are grouped by (env, src): repeat the source's heading, gather the destination's
    c, s = np.cos(theta).reshape(-1), np.sin(theta).reshape(-1)
    reps = N - 1 if complete else count_flat  # a scalar count repeats faster
    ci, si = np.repeat(c, reps), np.repeat(s, reps)
    if with_rel_orient:
        gj = env * N + dst
        cj, sj = c.take(gj), s.take(gj)
    else:
        cj = sj = None
    return (env, src, dst, dx, dy, dist, count_flat, *_direction_terms(dx, dy, dist, ci, si, cj, sj))


def _kdtree_edges(geom, pos, alive, radius):
    E, N = alive.shape
    env_all, agent_all = np.nonzero(alive)
    if env_all.size < 2:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, empty
    spacing = 3.0 * radius + 1.0
    pts = np.column_stack([pos[env_all, agent_all], env_all * spacing])
    if geom.torus:
        pts[:, :2] = np.where(pts[:, :2] >= geom.size, 0.0, pts[:, :2])
        tree = cKDTree(pts, boxsize=[geom.size, geom.size, max(E, 1) * spacing])
    else:
        tree = cKDTree(pts)
    pairs = tree.query_pairs(radius * (1.0 + 1e-9) + 1e-9, output_type="ndarray")
    a = np.concatenate([pairs[:, 0], pairs[:, 1]])
    b = np.concatenate([pairs[:, 1], pairs[:, 0]])
    env, src, dst = env_all[a], agent_all[a], agent_all[b]
    order = np.lexsort((dst, src, env))
    return env[order], src[order], dst[order]


def target_geometry(
    geom: Geometry, pos: np.ndarray, theta: np.ndarray, targets: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Distance, cos and sin of the CCW bearing ``(E, N, M)`` and displacement ``(E, N, M, 2)``
    from every agent to every target point ``targets (E, M, 2)`` (e.g. evaders)."""
    disp = geom.displacement(targets[:, None, :, :] - pos[:, :, None, :])
    dx, dy = disp[..., 0], disp[..., 1]
    dist = np.sqrt(dx * dx + dy * dy)
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    cos_bearing, sin_bearing, _, _ = _direction_terms(dx, dy, dist, c, s, c, s)
    return dist, cos_bearing, sin_bearing, disp
