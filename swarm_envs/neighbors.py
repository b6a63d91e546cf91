"""Neighbour engine: one pairwise computation per env step, shared by observations, rewards,
evaders and communication protocols.

The neighbourhood graph is the global graph (all other active agents) or the Delta-disk graph
``d_ij <= comm_radius`` (thesis 4.4.1), with minimal-image distances on a torus. It is found
either densely (broadcasting over ``(E, N, N)``) or with one :class:`scipy.spatial.cKDTree` over
all env copies (env copies are stacked along a third, periodic coordinate spaced ``3 r`` apart,
``boxsize`` handles the torus). Both paths compute every pair quantity with the same elementwise
expression from the same inputs, so their results are identical, bit for bit.

Result layout (:class:`Neighborhood`):

* *edges*: directed pairs ``(env, i, j)`` sorted lexicographically, with per-edge quantities;
* *padded*: the edges of agent ``i`` in the rows ``0..count-1`` of a ``(E, N, K)`` block (in
  increasing ``j``), padding rows masked out. ``K = N - 1`` unless ``max_neighbors`` caps it, in
  which case the ``K`` nearest neighbours are kept (ties by index).

Angles are counter-clockwise (mathematical convention): ``bearing_ij = atan2(dy, dx) - theta_i``
wrapped into ``[-pi, pi)``, ``dy, dx = p_j - p_i``; ``rel_orient_ij`` is where ``i`` appears in
``j``'s frame (thesis ``theta^{i,j}``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

from swarm_envs.world import Geometry, wrap_angle

Backend = Literal["auto", "dense", "kdtree"]
BACKENDS: tuple[str, ...] = ("auto", "dense", "kdtree")
#: ``backend="auto"`` uses the kd-tree from this capacity on, when the radius is finite.
KDTREE_MIN_AGENTS = 256


@dataclass
class Neighborhood:
    """Neighbour data of one env step (see the module docstring for the layout)."""

    num_envs: int
    n_agents: int
    # edges (M,)
    env: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    disp: np.ndarray  # (M, 2) p_dst - p_src
    dist: np.ndarray
    bearing: np.ndarray
    rel_orient: np.ndarray
    count: np.ndarray  # (E, N) neighbourhood size |N(i)| (before any cap)
    # padded (E, N, K) views; ``slot`` maps each kept edge to its flat padded index
    k: int
    keep: np.ndarray  # (M,) bool, edge kept in the padded block
    slot: np.ndarray  # (M_kept,) flat index into E*N*K
    mask: np.ndarray  # (E, N, K) bool
    idx: np.ndarray  # (E, N, K) neighbour index (0 in padding rows)

    @property
    def group(self) -> np.ndarray:
        """Flat (env, i) id ``env * N + src`` of every edge."""
        return self.env * self.n_agents + self.src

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
        tail = values.shape[1:]
        out = np.full((self.num_envs * self.n_agents * self.k, *tail), fill, dtype=values.dtype)
        out[self.slot] = values[self.keep]
        return out.reshape(self.num_envs, self.n_agents, self.k, *tail)


def _resolve_backend(backend: str, n_agents: int, radius: float | None) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"neighbor_backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "kdtree" if radius is not None and n_agents >= KDTREE_MIN_AGENTS else "dense"
    if backend == "kdtree" and radius is None:
        raise ValueError("neighbor_backend='kdtree' needs a finite comm_radius")
    return backend


def _pair_quantities(geom, pos, theta, env, src, dst):
    disp = geom.displacement(pos[env, dst] - pos[env, src])
    dist = np.sqrt(disp[:, 0] * disp[:, 0] + disp[:, 1] * disp[:, 1])
    ang = np.arctan2(disp[:, 1], disp[:, 0])
    bearing = wrap_angle(ang - theta[env, src])
    rel_orient = wrap_angle(ang + np.pi - theta[env, dst])
    return disp, dist, bearing, rel_orient


def _dense_edges(geom, pos, alive, radius):
    E, N = alive.shape
    pair_ok = alive[:, :, None] & alive[:, None, :]
    pair_ok &= ~np.eye(N, dtype=bool)[None]
    if radius is not None:
        disp = geom.displacement(pos[:, None, :, :] - pos[:, :, None, :])
        dist = np.sqrt(disp[..., 0] * disp[..., 0] + disp[..., 1] * disp[..., 1])
        pair_ok &= dist <= radius
    return np.nonzero(pair_ok)


def _kdtree_edges(geom, pos, alive, radius):
    E, N = alive.shape
    env_all, agent_all = np.nonzero(alive)
    if env_all.size < 2:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, empty
    spacing = 3.0 * radius + 1.0
    pts = np.column_stack([pos[env_all, agent_all], env_all * spacing])
    if geom.torus:
        box = [geom.size, geom.size, max(E, 1) * spacing]
        pts[:, :2] = np.where(pts[:, :2] >= geom.size, 0.0, pts[:, :2])
        tree = cKDTree(pts, boxsize=box)
    else:
        tree = cKDTree(pts)
    pairs = tree.query_pairs(radius * (1.0 + 1e-9) + 1e-9, output_type="ndarray")
    a = np.concatenate([pairs[:, 0], pairs[:, 1]])
    b = np.concatenate([pairs[:, 1], pairs[:, 0]])
    env, src, dst = env_all[a], agent_all[a], agent_all[b]
    order = np.lexsort((dst, src, env))
    return env[order], src[order], dst[order]


def compute_neighborhood(
    geom: Geometry,
    pos: np.ndarray,
    theta: np.ndarray,
    alive: np.ndarray,
    radius: float | None,
    max_neighbors: int | None = None,
    backend: Backend = "auto",
) -> Neighborhood:
    """Neighbourhoods of all active agents; ``radius=None`` is the global graph."""
    E, N = alive.shape
    backend = _resolve_backend(backend, N, radius)
    if backend == "dense":
        env, src, dst = _dense_edges(geom, pos, alive, radius)
    else:
        env, src, dst = _kdtree_edges(geom, pos, alive, radius)
    disp, dist, bearing, rel_orient = _pair_quantities(geom, pos, theta, env, src, dst)
    if backend == "kdtree":  # exact radius test with the shared distance expression
        ok = dist <= radius
        env, src, dst, disp, dist, bearing, rel_orient = (
            x[ok] for x in (env, src, dst, disp, dist, bearing, rel_orient)
        )
    group = env * N + src
    count_flat = np.bincount(group, minlength=E * N)
    k = max(N - 1, 1) if max_neighbors is None else max(min(max_neighbors, N - 1), 1)
    starts = np.concatenate([[0], np.cumsum(count_flat)[:-1]])
    if count_flat.size and count_flat.max(initial=0) > k:
        # keep the k nearest per agent (ties by index), in increasing index order
        by_dist = np.lexsort((dst, dist, group))
        rank_d = np.empty_like(by_dist)
        rank_d[by_dist] = np.arange(by_dist.size) - starts[group[by_dist]]
        keep = rank_d < k
        kept_group = group[keep]
        kept_counts = np.bincount(kept_group, minlength=E * N)
        kept_starts = np.concatenate([[0], np.cumsum(kept_counts)[:-1]])
        rank = np.arange(kept_group.size) - kept_starts[kept_group]
    else:
        keep = np.ones(group.size, dtype=bool)
        kept_group = group
        rank = np.arange(group.size) - starts[group]
    slot = kept_group * k + rank
    mask = np.zeros(E * N * k, dtype=bool)
    mask[slot] = True
    idx = np.zeros(E * N * k, dtype=np.intp)
    idx[slot] = dst[keep]
    return Neighborhood(
        num_envs=E,
        n_agents=N,
        env=env,
        src=src,
        dst=dst,
        disp=disp,
        dist=dist,
        bearing=bearing,
        rel_orient=rel_orient,
        count=count_flat.reshape(E, N),
        k=k,
        keep=keep,
        slot=slot,
        mask=mask.reshape(E, N, k),
        idx=idx.reshape(E, N, k),
    )


def target_geometry(
    geom: Geometry, pos: np.ndarray, theta: np.ndarray, targets: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance ``(E, N, M)``, CCW bearing ``(E, N, M)`` and displacement ``(E, N, M, 2)`` from
    every agent to every target point ``targets (E, M, 2)`` (e.g. evaders)."""
    disp = geom.displacement(targets[:, None, :, :] - pos[:, :, None, :])
    dist = np.sqrt(disp[..., 0] * disp[..., 0] + disp[..., 1] * disp[..., 1])
    bearing = wrap_angle(np.arctan2(disp[..., 1], disp[..., 0]) - theta[:, :, None])
    return dist, bearing, disp
