"""Communication protocols: neighbourhood sizes and the shortest comm-graph path to the evader."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_envs.communication import (
    evader_path_lengths,
    neighbour_sizes,
    neighbourhood_sizes,
    normalise_path_lengths,
    normalise_sizes,
)


def _adjacency(n: int, edges: list[tuple[int, int]]) -> np.ndarray:
    adj = np.zeros((1, n, n), bool)
    for i, j in edges:
        adj[0, i, j] = adj[0, j, i] = True
    return adj


def _line_world(xs: list[float], evader_x: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise and evader distances of pursuers on a line, batch of one."""
    x = np.asarray(xs, dtype=float)
    return np.abs(x[:, None] - x[None, :])[None], np.abs(x - evader_x)[None]


# --- neighbourhood sizes ------------------------------------------------------------------------------------


def test_sizes_by_hand() -> None:
    adj = _adjacency(5, [(0, 1), (1, 2), (1, 3)])  # star around 1, agent 4 isolated
    adj[0, 2, 2] = True  # self-loops are ignored
    np.testing.assert_array_equal(neighbourhood_sizes(adj), [[1, 3, 1, 1, 0]])
    want = np.zeros((5, 5), int)
    want[0, 1] = want[2, 1] = want[3, 1] = 3  # what 0, 2, 3 hear from 1
    want[1, 0] = want[1, 2] = want[1, 3] = 1
    np.testing.assert_array_equal(neighbour_sizes(adj)[0], want)


def test_sizes_drop_dead_agents() -> None:
    adj = _adjacency(4, [(0, 1), (1, 2), (2, 3), (0, 3)])  # ring
    alive = np.array([[True, False, True, True]])
    np.testing.assert_array_equal(neighbourhood_sizes(adj, alive), [[1, 0, 1, 2]])
    got = neighbour_sizes(adj, alive)[0]
    assert got[0, 1] == 0 and got[1].sum() == 0
    assert got[0, 3] == 2 and got[3, 0] == 1 and got[3, 2] == 1


def test_normalise_sizes_per_copy() -> None:
    sizes = np.array([[3, 1, 0, 2], [1, 1, 0, 0]])
    alive = np.array([[True, True, True, True], [True, True, False, False]])
    np.testing.assert_allclose(normalise_sizes(sizes, alive), [[1.0, 1 / 3, 0.0, 2 / 3], [1.0, 1.0, 0.0, 0.0]])
    one_alive = np.array([[True, False]])
    np.testing.assert_allclose(normalise_sizes(np.array([[0, 0]]), one_alive), [[0.0, 0.0]])
    ns = normalise_sizes(np.zeros((2, 4, 4), int), alive)
    assert ns.shape == (2, 4, 4)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12))
def test_sizes_permute_with_agents(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (3, n, 2))
    adj = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1) < 40
    alive = rng.uniform(size=(3, n)) < 0.8
    perm = rng.permutation(n)
    base = neighbour_sizes(adj, alive)
    permuted = neighbour_sizes(adj[:, perm][:, :, perm], alive[:, perm])
    np.testing.assert_array_equal(permuted, base[:, perm][:, :, perm])
    own = neighbourhood_sizes(adj, alive)
    assert (own <= np.maximum(alive.sum(axis=1, keepdims=True) - 1, 0)).all()
    assert (normalise_sizes(own, alive) <= 1).all()


# --- shortest path to the evader ----------------------------------------------------------------------------


def test_path_lengths_on_a_line_by_hand() -> None:
    dist, de = _line_world([0.0, 10.0, 25.0, 45.0], evader_x=30.0)
    adj = (dist < 16) & ~np.eye(4, dtype=bool)  # edges 0-1 (10), 1-2 (15); 3 is 20 away from 2
    got = evader_path_lengths(dist, adj, de, de < 6)  # only pursuer 2 (5 away) sees the evader
    np.testing.assert_allclose(got, [[30.0, 20.0, 5.0, np.inf]])


def test_path_prefers_shorter_length_over_fewer_hops() -> None:
    # 0 sees the evader directly at 30, or via 1 (4 + 5) and 2 (3 + ...): Dijkstra by hand
    dist = np.full((1, 4, 4), 99.0)
    for (i, j), w in {(0, 1): 4.0, (1, 2): 3.0, (0, 3): 2.0, (3, 2): 9.0}.items():
        dist[0, i, j] = dist[0, j, i] = w
    adj = dist < 50
    de = np.array([[30.0, 50.0, 5.0, 60.0]])
    observes = np.array([[True, False, True, False]])
    # 2: 5;  1: 3 + 5 = 8;  0: min(30, 4 + 8, 2 + 9 + 5) = 12;  3: min(9 + 5, 2 + 12) = 14
    np.testing.assert_allclose(evader_path_lengths(dist, adj, de, observes), [[12.0, 8.0, 5.0, 14.0]])


def test_dead_relay_disconnects_and_dead_agents_are_unreachable() -> None:
    dist, de = _line_world([0.0, 10.0, 20.0], evader_x=22.0)
    adj = (dist < 12) & ~np.eye(3, dtype=bool)
    obs = de < 5
    np.testing.assert_allclose(evader_path_lengths(dist, adj, de, obs), [[22.0, 12.0, 2.0]])
    alive = np.array([[True, False, True]])
    np.testing.assert_allclose(evader_path_lengths(dist, adj, de, obs, alive), [[np.inf, np.inf, 2.0]])
    dead_observer = np.array([[True, True, False]])
    np.testing.assert_allclose(evader_path_lengths(dist, adj, de, obs, dead_observer), np.full((1, 3), np.inf))


def test_coincident_agents_and_pursuer_on_evader_give_zero_length_edges() -> None:
    dist, de = _line_world([5.0, 5.0, 5.0, 12.0], evader_x=5.0)
    adj = (dist < 10) & ~np.eye(4, dtype=bool)
    obs = np.array([[True, False, False, False]])
    np.testing.assert_allclose(evader_path_lengths(dist, adj, de, obs), [[0.0, 0.0, 0.0, 7.0]])


def test_no_observer_gives_inf_and_cap_one() -> None:
    dist, de = _line_world([0.0, 10.0], evader_x=80.0)
    adj = (dist < 40) & ~np.eye(2, dtype=bool)
    got = evader_path_lengths(dist, adj, de, np.zeros((1, 2), bool))
    assert np.isinf(got).all()
    np.testing.assert_array_equal(normalise_path_lengths(got, 40.0), [[1.0, 1.0]])


def _floyd_warshall(dist: np.ndarray, adj: np.ndarray, de: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """All-pairs shortest paths of one copy with the evader as node N; returns each pursuer's length to it."""
    n = dist.shape[0]
    w = np.full((n + 1, n + 1), np.inf)
    np.fill_diagonal(w, 0.0)
    w[:n, :n][adj] = dist[adj]
    w[:n, n][obs] = de[obs]
    w[n, :n][obs] = de[obs]
    for k in range(n + 1):
        w = np.minimum(w, w[:, k : k + 1] + w[k : k + 1, :])
    return w[:n, n]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 15), n_env=st.integers(1, 5))
def test_batched_path_lengths_match_floyd_warshall_per_copy(seed: int, n: int, n_env: int) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (n_env, n, 2))
    evader = rng.uniform(0, 100, (n_env, 2))
    dist = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    de = np.linalg.norm(pos - evader[:, None], axis=-1)
    alive = rng.uniform(size=(n_env, n)) < 0.85
    adj = (dist < 40) & ~np.eye(n, dtype=bool)
    obs = de < 20
    got = evader_path_lengths(dist, adj, de, obs, alive)
    for e in range(n_env):
        live = alive[e]
        want = np.full(n, np.inf)
        sub_adj = adj[e][np.ix_(live, live)]
        want[live] = _floyd_warshall(dist[e][np.ix_(live, live)], sub_adj, de[e][live], obs[e][live])
        np.testing.assert_allclose(got[e], want, rtol=1e-12)
        # block-diagonal: one copy alone gives the same numbers
        alone = evader_path_lengths(dist[e : e + 1], adj[e : e + 1], de[e : e + 1], obs[e : e + 1], alive[e : e + 1])
        np.testing.assert_array_equal(alone[0], got[e])
    # a path is never shorter than the straight line to the evader (triangle inequality)
    assert (got >= de - 1e-9).all()


def test_normalise_path_lengths_caps_at_five_comm_radii() -> None:
    got = normalise_path_lengths(np.array([0.0, 100.0, 200.0, 250.0, np.inf]), 40.0)
    np.testing.assert_allclose(got, [0.0, 0.5, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(normalise_path_lengths(np.array([30.0]), 40.0, cap_factor=1.5), [0.5])


# --- bad input ----------------------------------------------------------------------------------------------


def test_bad_adjacency_raises() -> None:
    with pytest.raises(ValueError, match=r"adjacency must have shape \(E, N, N\)"):
        neighbourhood_sizes(np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match="adjacency must be a bool"):
        neighbourhood_sizes(np.zeros((1, 3, 3)))
    asym = np.zeros((1, 3, 3), bool)
    asym[0, 0, 1] = True
    with pytest.raises(ValueError, match="adjacency must be symmetric"):
        neighbour_sizes(asym)
    with pytest.raises(ValueError, match=r"alive must have shape \(E, N\)"):
        neighbourhood_sizes(np.zeros((1, 3, 3), bool), np.ones((1, 4), bool))
    with pytest.raises(ValueError, match="alive must be a bool"):
        neighbourhood_sizes(np.zeros((1, 3, 3), bool), np.ones((1, 3)))
    with pytest.raises(ValueError, match="sizes must be an integer array"):
        normalise_sizes(np.ones((1, 3)) * 0.5)


def test_bad_path_inputs_raise() -> None:
    dist, de = _line_world([0.0, 10.0, 20.0], evader_x=22.0)
    adj = (dist < 12) & ~np.eye(3, dtype=bool)
    obs = de < 5
    with pytest.raises(ValueError, match=r"distances must have shape \(E, N, N\)"):
        evader_path_lengths(dist[0], adj, de, obs)
    with pytest.raises(ValueError, match=r"evader_dist must have shape \(E, N\)"):
        evader_path_lengths(dist, adj, de[0], obs)
    with pytest.raises(ValueError, match="observes must be a bool array"):
        evader_path_lengths(dist, adj, de, obs.astype(float))
    bad = dist.copy()
    bad[0, 0, 1] = bad[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="distances must be finite"):
        evader_path_lengths(bad, adj, de, obs)
    bad_de = de.copy()
    bad_de[0, 2] = np.nan
    with pytest.raises(ValueError, match="evader_dist must be finite"):
        evader_path_lengths(dist, adj, bad_de, obs)
    # NaN where no edge exists is fine (e.g. garbage for a far or dead agent)
    far = dist.copy()
    far[0, 0, 2] = far[0, 2, 0] = np.nan
    bad_de[0, 2] = 2.0
    bad_de[0, 0] = np.nan
    np.testing.assert_allclose(evader_path_lengths(far, adj, bad_de, obs), [[22.0, 12.0, 2.0]])
    with pytest.raises(ValueError, match="lengths must be >= 0"):
        normalise_path_lengths(np.array([np.nan]), 40.0)
    with pytest.raises(ValueError, match="cap_factor \\* comm_radius must be positive"):
        normalise_path_lengths(np.array([1.0]), 0.0)
