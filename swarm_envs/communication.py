"""Communication features over the Δ-disk comm graph, batched over env copies (thesis 4.2, 4.4.2.2, 4.4.3.2).

Pure functions over arrays; ``E`` env copies, ``N`` agent capacity, ``alive (E, N)`` bool (``None`` = all
alive). ``adjacency (E, N, N)`` is the bool comm graph (``adjacency[e, i, j]``: i and j communicate); it must
be symmetric, its diagonal is ignored, and dead agents are removed from it here.

Public API
----------
``neighbourhood_sizes(adjacency, alive=None) -> (E, N) int64``
    ``|N(i)|``, the number of alive agents ``j ≠ i`` adjacent to ``i`` (0 for dead agents).
``neighbour_sizes(adjacency, alive=None) -> (E, N, N) int64``
    ``[e, i, j] = |N(j)|`` when ``j ∈ N(i)``, else 0 — the message agent ``i`` receives from ``j``.
``normalise_sizes(sizes, alive=None) -> float64``, same shape
    ``sizes / max(n_alive − 1, 1)`` per env copy, in ``[0, 1]`` (the old code divides by ``N − 1``).
``evader_path_lengths(distances, adjacency, evader_dist, observes, alive=None) -> (E, N) float64``
    Length of the shortest path from each pursuer to the evader over the comm graph: a pursuer that observes
    the evader has an edge of length ``evader_dist[e, i]`` to it, adjacent pursuers are joined by edges of
    length ``distances[e, i, j]`` (``distances (E, N, N)``, symmetric). ``inf`` where no path exists (and for
    dead pursuers). One ``scipy.sparse.csgraph.dijkstra`` call on the block-diagonal graph of all copies
    (``E·N`` pursuer nodes followed by ``E`` evader nodes, every evader node a source, ``min_only``; directed
    edges evader -> observer and both directions between pursuers, so ``distances`` must be symmetric).
    ``observes (E, N)`` bool is decided by the task (thesis: ``d_ie ≤ d_o``; the old code used ``<``).
``normalise_path_lengths(lengths, comm_radius, *, cap_factor=5.0) -> float64``, same shape
    ``min(length / (cap_factor · comm_radius), 1)``; unreachable (``inf``) maps to 1 — the old code's
    "capped and normalised at 5·d_c" convention, which is also the thesis's "pre-defined value" for agents
    outside the evader's sub-graph.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = [
    "evader_path_lengths",
    "neighbour_sizes",
    "neighbourhood_sizes",
    "normalise_path_lengths",
    "normalise_sizes",
]


def _alive_mask(alive: Any, e: int, n: int) -> np.ndarray:
    if alive is None:
        return np.ones((e, n), dtype=bool)
    a = np.asarray(alive)
    if a.dtype != np.bool_:
        raise ValueError(f"alive must be a bool array, got dtype {a.dtype}")
    if a.shape != (e, n):
        raise ValueError(f"alive must have shape (E, N) = {(e, n)}, got {a.shape}")
    return a


def _comm_graph(adjacency: Any, alive: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated adjacency without self-loops and dead agents, and the alive mask."""
    adj = np.asarray(adjacency)
    if adj.ndim != 3 or adj.shape[1] != adj.shape[2]:
        raise ValueError(f"adjacency must have shape (E, N, N), got {adj.shape}")
    if adj.dtype != np.bool_:
        raise ValueError(f"adjacency must be a bool array, got dtype {adj.dtype}")
    e, n, _ = adj.shape
    a = _alive_mask(alive, e, n)
    if not np.array_equal(adj, adj.transpose(0, 2, 1)):
        raise ValueError("adjacency must be symmetric (adjacency[e, i, j] == adjacency[e, j, i])")
    adj = adj & a[:, :, None] & a[:, None, :] & ~np.eye(n, dtype=bool)
    return adj, a


def neighbourhood_sizes(adjacency: Any, alive: Any = None) -> np.ndarray:
    """``|N(i)|`` per agent, shape ``(E, N)`` int64 (dead agents: 0)."""
    adj, _ = _comm_graph(adjacency, alive)
    return adj.sum(axis=2, dtype=np.int64)


def neighbour_sizes(adjacency: Any, alive: Any = None) -> np.ndarray:
    """``|N(j)|`` as received by ``i`` from each neighbour ``j``, shape ``(E, N, N)`` int64, 0 off the graph."""
    adj, _ = _comm_graph(adjacency, alive)
    sizes = adj.sum(axis=2, dtype=np.int64)
    return np.where(adj, sizes[:, None, :], 0)


def normalise_sizes(sizes: Any, alive: Any = None) -> np.ndarray:
    """Neighbourhood sizes divided by ``max(n_alive − 1, 1)`` of their env copy (leading axis ``E``)."""
    s = np.asarray(sizes)
    if s.ndim < 2 or not np.issubdtype(s.dtype, np.integer):
        raise ValueError(f"sizes must be an integer array of shape (E, N, ...), got {s.dtype} {s.shape}")
    a = _alive_mask(alive, s.shape[0], s.shape[1])
    denom = np.maximum(a.sum(axis=1) - 1, 1).astype(np.float64)
    return s / denom.reshape((-1,) + (1,) * (s.ndim - 1))


def evader_path_lengths(
    distances: Any, adjacency: Any, evader_dist: Any, observes: Any, alive: Any = None
) -> np.ndarray:
    """Shortest comm-graph path length from each pursuer to the evader, ``(E, N)`` float64, ``inf`` if none."""
    adj, a = _comm_graph(adjacency, alive)
    e, n, _ = adj.shape
    d = np.asarray(distances, dtype=np.float64)
    if d.shape != (e, n, n):
        raise ValueError(f"distances must have shape (E, N, N) = {(e, n, n)}, got {d.shape}")
    de = np.asarray(evader_dist, dtype=np.float64)
    if de.shape != (e, n):
        raise ValueError(f"evader_dist must have shape (E, N) = {(e, n)}, got {de.shape}")
    obs = np.asarray(observes)
    if obs.dtype != np.bool_ or obs.shape != (e, n):
        raise ValueError(f"observes must be a bool array of shape (E, N) = {(e, n)}, got {obs.dtype} {obs.shape}")
    obs = obs & a

    # CSR rows in order: pursuer (e, i) at e*N + i with its neighbours (both directions), then evader e at
    # E*N + e with its observers; np.nonzero yields them sorted, so the CSR arrays are built directly.
    rows_pp, cols_local = np.nonzero(adj.reshape(e * n, n))
    w_pp = d.reshape(e * n, n)[rows_pp, cols_local]
    if not (np.isfinite(w_pp).all() and (w_pp >= 0).all()):
        raise ValueError("distances must be finite and >= 0 for every pair of adjacent alive agents")
    se, si = np.nonzero(obs)
    w_pe = de[se, si]
    if not (np.isfinite(w_pe).all() and (w_pe >= 0).all()):
        raise ValueError("evader_dist must be finite and >= 0 for every alive pursuer that observes the evader")

    n_nodes = e * n + e
    counts = np.concatenate([np.bincount(rows_pp, minlength=e * n), obs.sum(axis=1)])
    indptr = np.zeros(n_nodes + 1, dtype=np.int32)
    np.cumsum(counts, out=indptr[1:])
    indices = np.concatenate([(rows_pp // n) * n + cols_local, se * n + si]).astype(np.int32)
    # explicit zeros (coincident agents) stay edges in a csr matrix built from (data, indices, indptr)
    graph = csr_matrix((np.concatenate([w_pp, w_pe]), indices, indptr), shape=(n_nodes, n_nodes))
    sources = e * n + np.unique(se)
    if sources.size == 0:
        return np.full((e, n), np.inf)
    lengths = dijkstra(graph, directed=True, indices=sources, min_only=True)
    out = lengths[: e * n].reshape(e, n)
    out[~a] = np.inf
    return out


def normalise_path_lengths(lengths: Any, comm_radius: float, *, cap_factor: float = 5.0) -> np.ndarray:
    """``min(lengths / (cap_factor · comm_radius), 1)``; ``inf`` (no path) -> 1."""
    cap = float(cap_factor) * float(comm_radius)
    if not (np.isfinite(cap) and cap > 0):
        raise ValueError(f"cap_factor * comm_radius must be positive and finite, got {cap_factor!r} * {comm_radius!r}")
    x = np.asarray(lengths, dtype=np.float64)
    if np.isnan(x).any() or (x < 0).any():
        raise ValueError("lengths must be >= 0 (inf allowed), without NaN")
    return np.minimum(x / cap, 1.0)
