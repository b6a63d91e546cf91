"""The Voronoi-partition pursuit baseline (Zhou et al. 2016, thesis 4.4.3) on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Voronoi

import registry
from algos.baselines import VoronoiPursuit


def _task(positions, evader, torus=True, theta=None):
    env = registry.make_vec("pszoo/PursuitGlobal-v0", num_envs=1, seed=0, torus=torus, n_agents=max(2, len(positions)))
    env.reset(seed=0)
    n = len(positions)
    env.task.set_state(0, positions, np.zeros(n) if theta is None else theta, evaders=[evader])
    return env


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def test_walls_pursuers_head_for_the_midpoint_of_the_shared_boundary():
    # evader at the centre; its cell (box [0, 100]^2) is {x <= 55, y <= 55}: the boundary shared with
    # (60, 50) is x = 55, y in [0, 55] (midpoint (55, 27.5)); with (50, 60) it is y = 55, x in [0, 55]
    env = _task([[60, 50], [50, 60], [80, 50]], [50, 50], torus=False)
    d, shares = VoronoiPursuit().targets(env.task)
    np.testing.assert_allclose(d[0, 0], [55 - 60, 27.5 - 50], atol=1e-12)
    np.testing.assert_allclose(d[0, 1], [27.5 - 50, 55 - 60], atol=1e-12)
    # (80, 50) is hidden behind (60, 50): no shared boundary, it moves straight at the evader
    assert shares[0].tolist() == [True, True, False]
    np.testing.assert_allclose(_unit(d[0, 2]), [-1.0, 0.0], atol=1e-12)


def test_torus_boundary_across_the_seam():
    # one pursuer just across the seam (minimal image 4 units to the left of the evader): the cell is
    # bounded by the bisector x = 0 (relative -2) and the evader's own images; the midpoint is on the line
    env = _task([[98, 50], [98, 50.5]], [2, 50])
    d, shares = VoronoiPursuit().targets(env.task)
    assert shares[0].all()
    assert d[0, 0, 0] > 0  # moves to +x, across the seam, towards the boundary
    env = _task([[98, 50]], [2, 50])  # a single pursuer (the second slot inactive)
    d, shares = VoronoiPursuit().targets(env.task)
    np.testing.assert_allclose(d[0, 0], [2.0, 0.0], atol=1e-9)
    assert shares[0].tolist() == [True, False] and not d[0, 1].any()


def test_actions_drive_towards_the_target_and_the_boundary_gets_closer():
    env = _task([[60, 50], [50, 60], [80, 50]], [50, 50], torus=False)
    task = env.task
    ctrl = VoronoiPursuit()
    d0, _ = ctrl.targets(task)
    # headings along the desired direction: full speed ahead, no turn
    # (copies: set_state reads its arguments after clearing the copy's state)
    pos, ev = task.pos[0, :3].copy(), task.evaders[0].copy()
    task.set_state(0, pos, np.arctan2(d0[0, :3, 1], d0[0, :3, 0]), evaders=ev)
    a = ctrl.act(task)
    assert a.shape == (1, 3, 2)
    np.testing.assert_allclose(a[0], [[1.0, 0.0]] * 3, atol=1e-9)
    target = task.pos[0, :3] + d0[0, :3]
    env.step(a)
    after = np.linalg.norm(task.pos[0, :3] - target, axis=1)
    assert np.all(after < np.linalg.norm(d0[0, :3], axis=1))


def test_rejects_tasks_without_a_single_evader():
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=1, seed=0)
    env.reset()
    with pytest.raises(ValueError, match="pursuit task with an evader"):
        VoronoiPursuit().act(env.task)
    multi = registry.make_vec("pszoo/PursuitMulti-v0", num_envs=1, seed=0)
    multi.reset()
    with pytest.raises(ValueError, match="one evader per copy"):
        VoronoiPursuit().act(multi.task)
    with pytest.raises(ValueError, match="max_sites"):
        VoronoiPursuit(max_sites=0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 12))
def test_shared_boundaries_match_scipy_voronoi_on_walls(seed, n):
    """Which pursuers touch the evader's cell, against scipy's Voronoi diagram of evader + pursuers
    + their mirror images across the four walls (the bounded cell)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(10, 90, (n, 2))
    ev = rng.uniform(10, 90, 2)
    env = _task(pts, ev, torus=False)
    _, shares = VoronoiPursuit().targets(env.task)
    sites = np.vstack([ev, pts])
    mirrored = [sites, sites * [-1, 1], sites * [1, -1], sites * [-1, 1] + [200, 0], sites * [1, -1] + [0, 200]]
    vor = Voronoi(np.vstack(mirrored))
    touching = {int(b) - 1 for a, b in vor.ridge_points if a == 0 and 1 <= b <= n}
    touching |= {int(a) - 1 for a, b in vor.ridge_points if b == 0 and 1 <= a <= n}
    # scipy also reports ridges of zero length (4 co-circular sites); random points have none
    assert set(np.flatnonzero(shares[0, :n]).tolist()) == touching


def test_voronoi_pursuit_catches_more_than_random():
    env = registry.make_vec("pszoo/PursuitGlobal-v0", num_envs=8, seed=3)
    task = env.task
    rng = np.random.default_rng(0)
    caught = {}
    policies = {"voronoi": lambda: VoronoiPursuit().act(task), "random": lambda: rng.uniform(-1, 1, task.action_shape)}
    for name, policy in policies.items():
        task.reset(seed=3)
        done = np.zeros(task.num_envs, dtype=bool)
        for _ in range(400):
            _, _, term, _, _ = task.step(policy(), env_mask=~done)
            done |= term[:, 0]
        caught[name] = done.sum()
    assert caught["voronoi"] >= 4 and caught["voronoi"] > caught["random"]
