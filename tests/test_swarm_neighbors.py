"""Neighbour engine: dense vs kd-tree identity, radius masks, minimal image, caps (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_envs.neighbors import compute_neighborhood, target_geometry
from swarm_envs.world import Geometry

FIELDS = ("env", "src", "dst", "dx", "dy", "dist", "cos_bearing", "sin_bearing", "cos_rel", "sin_rel", "count")


def _layout(seed, E, N, torus, dead_frac=0.2):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (E, N, 2))
    if not torus:  # a few agents exactly on walls
        pos[:, 0, 0] = 0.0
        pos[:, 1, 1] = 100.0
    theta = rng.uniform(0, 2 * np.pi, (E, N))
    alive = rng.random((E, N)) > dead_frac
    return pos, theta, alive


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    E=st.integers(1, 3),
    N=st.integers(2, 40),
    torus=st.booleans(),
    radius=st.floats(1.0, 80.0),
)
def test_dense_and_kdtree_are_identical(seed, E, N, torus, radius):
    geom = Geometry(torus=torus)
    pos, theta, alive = _layout(seed, E, N, torus)
    a = compute_neighborhood(geom, pos, theta, alive, radius, backend="dense")
    b = compute_neighborhood(geom, pos, theta, alive, radius, backend="kdtree")
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert np.array_equal(a.mask, b.mask) and np.array_equal(a.idx, b.idx)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31), N=st.integers(2, 30), torus=st.booleans(), radius=st.one_of(st.none(), st.floats(1, 90))
)
def test_mask_matches_brute_force_radius(seed, N, torus, radius):
    geom = Geometry(torus=torus)
    pos, theta, alive = _layout(seed, 2, N, torus)
    nb = compute_neighborhood(geom, pos, theta, alive, radius)
    for e in range(2):
        for i in range(N):
            expect = []
            for j in range(N):
                d = pos[e, j] - pos[e, i]
                if torus:
                    d = (d + 50.0) % 100.0 - 50.0
                if i != j and alive[e, i] and alive[e, j] and (radius is None or np.hypot(*d) <= radius + 1e-9):
                    expect.append(j)
            got = nb.idx[e, i][nb.mask[e, i]].tolist()
            assert got == expect
            assert nb.count[e, i] == len(expect)
    # set masks: rows 0..count-1 valid, the rest padding
    rows = np.arange(nb.k)
    assert np.array_equal(nb.mask, rows[None, None, :] < nb.count[..., None])


def test_minimal_image_and_ccw_bearing():
    geom = Geometry(torus=True)
    pos = np.array([[[99.0, 50.0], [1.0, 50.0], [50.0, 99.5]]])
    theta = np.array([[0.0, np.pi / 2, 0.0]])
    nb = compute_neighborhood(geom, pos, theta, np.ones((1, 3), bool), None)
    e01 = np.flatnonzero((nb.src == 0) & (nb.dst == 1))[0]
    assert nb.dist[e01] == pytest.approx(2.0)  # across the seam, not 98
    assert nb.cos_bearing[e01] == pytest.approx(1.0)  # straight ahead of agent 0
    # agent 1 faces +y; agent 0 lies at -x, i.e. 90 degrees to its LEFT (CCW positive)
    e10 = np.flatnonzero((nb.src == 1) & (nb.dst == 0))[0]
    assert np.arctan2(nb.sin_bearing[e10], nb.cos_bearing[e10]) == pytest.approx(np.pi / 2)
    # relative orientation theta_{1,0}: where agent 1 appears in agent 0's frame (ahead)
    assert nb.cos_rel[e10] == pytest.approx(1.0)
    walls = compute_neighborhood(Geometry(torus=False), pos, theta, np.ones((1, 3), bool), None)
    assert walls.dist[np.flatnonzero((walls.src == 0) & (walls.dst == 1))[0]] == pytest.approx(98.0)


def test_max_neighbors_keeps_the_nearest_in_index_order():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 100, (2, 25, 2))
    theta = rng.uniform(0, 6, (2, 25))
    alive = np.ones((2, 25), bool)
    geom = Geometry()
    full = compute_neighborhood(geom, pos, theta, alive, None)
    capped = compute_neighborhood(geom, pos, theta, alive, None, max_neighbors=5)
    assert capped.k == 5 and capped.mask.all()
    for e in range(2):
        for i in range(25):
            sel = (full.env == e) & (full.src == i)
            nearest = np.sort(full.dst[sel][np.argsort(full.dist[sel], kind="stable")[:5]])
            assert capped.idx[e, i].tolist() == nearest.tolist()
    # the reward still sees every edge
    assert capped.env.size == full.env.size


def test_target_geometry_matches_pairwise():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 100, (2, 6, 2))
    theta = rng.uniform(0, 6, (2, 6))
    targets = rng.uniform(0, 100, (2, 3, 2))
    for torus in (False, True):
        geom = Geometry(torus=torus)
        dist, cb, sb, _ = target_geometry(geom, pos, theta, targets)
        d = geom.displacement(targets[:, None] - pos[:, :, None])
        ang = np.arctan2(d[..., 1], d[..., 0]) - theta[..., None]
        np.testing.assert_allclose(dist, np.hypot(d[..., 0], d[..., 1]))
        np.testing.assert_allclose(cb, np.cos(ang), atol=1e-12)
        np.testing.assert_allclose(sb, np.sin(ang), atol=1e-12)


def test_bad_backend_names_the_options():
    with pytest.raises(ValueError, match="neighbor_backend"):
        compute_neighborhood(Geometry(), np.zeros((1, 2, 2)), np.zeros((1, 2)), np.ones((1, 2), bool), 5.0, backend="x")
    with pytest.raises(ValueError, match="finite comm_radius"):
        compute_neighborhood(
            Geometry(), np.zeros((1, 2, 2)), np.zeros((1, 2)), np.ones((1, 2), bool), None, backend="kdtree"
        )


def test_auto_backend_choice():
    from swarm_envs.neighbors import _resolve_backend

    assert _resolve_backend("auto", 1, 1000, 40.0, 100.0) == "dense"  # thesis density: half of all pairs
    assert _resolve_backend("auto", 1, 1000, 10.0, 100.0) == "kdtree"  # sparse graph
    assert _resolve_backend("auto", 32, 1000, 40.0, 100.0) == "kdtree"  # dense arrays too large
    assert _resolve_backend("auto", 32, 1000, None, 100.0) == "dense"  # global graph
    assert _resolve_backend("auto", 1, 100, 5.0, 100.0) == "dense"  # small N


def test_task_observations_identical_for_both_backends():
    from swarm_envs.tasks.pursuit import Pursuit

    kw = dict(n_agents=40, comm_radius=15.0, obs_radius=10.0, feature_set="comm")
    a, b = Pursuit(2, neighbor_backend="dense", **kw), Pursuit(2, neighbor_backend="kdtree", **kw)
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9)
    rng = np.random.default_rng(0)
    for _ in range(5):
        act = rng.uniform(-1, 1, a.action_shape)
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        assert np.array_equal(ra, rb)
        assert all(np.array_equal(oa[k], ob[k]) for k in oa)
