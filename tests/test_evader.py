"""Voronoi evader: golden agreement, hand-computed cases, edge cases, invariances, bad input.

Golden tolerance: 1e-12 absolute per component (observed max deviation ≈ 5e-15) against the directions the
original deep_rl_for_swarms evader produced (golden/swarm_voronoi_evader_{box,torus}.npz), and the same
tolerance on the positions of the 50 recorded evader steps of each pursuit rollout (golden/swarm_pursuit_*.npz).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from golden_data import require_golden
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_envs.evader import evader_velocity, voronoi_direction

W = 100.0


def direction(e, p, alive=None, *, r=20.0, torus=False, **kw) -> np.ndarray:
    return voronoi_direction(e, p, alive, obs_radius=r, world_size=W, torus=torus, **kw)


# --- golden ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name,torus", [("box", False), ("torus", True)])
def test_golden_directions(name: str, torus: bool) -> None:
    data = np.load(require_golden() / f"swarm_voronoi_evader_{name}.npz")
    got = voronoi_direction(data["evader"], data["pursuers"], obs_radius=data["obs_radius"], world_size=W, torus=torus)
    np.testing.assert_allclose(got, data["direction"], rtol=0, atol=1e-12)
    still = data["n_in_radius"] == 0
    assert still.any() and (~still).any()
    assert np.array_equal(got[still], np.zeros((still.sum(), 2)))
    np.testing.assert_allclose(np.linalg.norm(got[~still], axis=1), 1.0, atol=1e-12)


def test_golden_velocity_is_speed_times_direction() -> None:
    data = np.load(require_golden() / "swarm_voronoi_evader_torus.npz")
    vel = evader_velocity(
        data["evader"], data["pursuers"], obs_radius=data["obs_radius"], max_speed=20.0, world_size=W, torus=True
    )
    np.testing.assert_allclose(vel, 20.0 * data["direction"], rtol=0, atol=1e-11)


@pytest.mark.parametrize("case", ["c283_interior", "c283_corner", "c40_interior", "c40_corner"])
def test_golden_pursuit_rollouts_replay_the_evader(case: str) -> None:
    """Every recorded evader step is e + 2·d(e, pursuers of the previous step), wrapped as the reference does."""
    meta = json.loads((require_golden() / "swarm_meta.json").read_text())["cases"][case]
    data = np.load(require_golden() / meta["file"])
    pursuers, evader = data["states"][:-1, :, :2], data["evader"]
    d = voronoi_direction(evader[:-1], pursuers, obs_radius=meta["obs_radius"], world_size=W, torus=True)
    nxt = evader[:-1] + 2.0 * d
    nxt = np.where(nxt < 0, nxt + W, np.where(nxt > W, nxt - W, nxt))
    np.testing.assert_allclose(nxt, evader[1:], rtol=0, atol=1e-12)


# --- hand-computed cases -------------------------------------------------------------------------------------


def test_single_pursuer_centred_ridge_flees_straight_away() -> None:
    # bisector x = 55 spans y in [0, 100]; the midpoint (55, 50) halves it -> alpha_v = 0
    np.testing.assert_allclose(direction([50.0, 50.0], [[60.0, 50.0]]), [-1.0, 0.0], atol=1e-15)


def test_single_pursuer_moves_towards_longer_ridge_part() -> None:
    # ridge x = 55, y in [0, 100], midpoint y = 30: l = 30 below, 70 above, |xi| = 10
    alpha_h, alpha_v = -50.0, (30.0**2 - 70.0**2) / 20.0
    want = np.array([alpha_h, -alpha_v]) / np.hypot(alpha_h, alpha_v)
    np.testing.assert_allclose(direction([50.0, 30.0], [[60.0, 30.0]]), want, atol=1e-14)


def test_second_pursuer_clips_the_ridge() -> None:
    # evader (50, 50), closest (56, 50) -> bisector x = 53; pursuer (50, 58) -> half-plane y <= 54.
    # ridge: x = 53, y in [0, 54], midpoint y = 50: l = 50 (below), L - l = 4 above.
    alpha_h, alpha_v = -27.0, (50.0**2 - 4.0**2) / 12.0
    want = np.array([alpha_h, -alpha_v]) / np.hypot(alpha_h, alpha_v)
    np.testing.assert_allclose(direction([50.0, 50.0], [[56.0, 50.0], [50.0, 58.0]]), want, atol=1e-14)


def test_torus_wraps_across_the_seam() -> None:
    # evader (99, 60) -> copy (99, 60); pursuer (1, 60) -> nearest image (101, 60) at distance 2.
    # ridge x = 100 in the [0, 200]^2 reference box: y in [0, 200], midpoint y = 60.
    alpha_h, alpha_v = -100.0, (60.0**2 - 140.0**2) / 4.0
    want = np.array([alpha_h, -alpha_v]) / np.hypot(alpha_h, alpha_v)
    got = direction([99.0, 60.0], [[1.0, 60.0]], torus=True)
    np.testing.assert_allclose(got, want, atol=1e-14)
    assert got[0] < 0  # away from the pursuer across the seam
    # the same pair in the box world is 98 apart, out of range: stand still
    assert np.array_equal(direction([99.0, 60.0], [[1.0, 60.0]], torus=False), [0.0, 0.0])


# --- edge cases ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("torus", [False, True])
def test_stands_still_without_pursuers_in_range(torus: bool) -> None:
    e = np.array([[30.0, 30.0], [70.0, 20.0]])
    p = np.array([[[30.0, 51.0], [55.0, 30.0]], [[70.0, 41.0], [70.0, 40.5]]])
    assert np.array_equal(direction(e, p, torus=torus), np.zeros((2, 2)))
    assert np.array_equal(direction(e, p, np.zeros((2, 2), bool), r=1e9, torus=torus), np.zeros((2, 2)))
    assert direction(e, np.zeros((2, 0, 2)), torus=torus).shape == (2, 2)
    assert direction(np.zeros((0, 2)), np.zeros((0, 3, 2)), torus=torus).shape == (0, 2)


def test_range_is_strict() -> None:
    assert np.array_equal(direction([50.0, 50.0], [[70.0, 50.0]], r=20.0), [0.0, 0.0])
    assert np.linalg.norm(direction([50.0, 50.0], [[70.0, 50.0]], r=20.0 + 1e-9)) == pytest.approx(1.0)


@pytest.mark.parametrize("torus", [False, True])
def test_dead_pursuers_are_ignored(torus: bool) -> None:
    rng = np.random.default_rng(3)
    e = rng.uniform(10, 90, (8, 2))
    live = e[:, None, :] + rng.uniform(-12, 12, (8, 5, 2))
    ghosts = np.where(rng.uniform(size=(8, 3, 1)) < 0.5, np.nan, e[:, None, :] + 0.5)  # NaN or very close
    p = np.concatenate([live, ghosts], axis=1)
    alive = np.concatenate([np.ones((8, 5), bool), np.zeros((8, 3), bool)], axis=1)
    np.testing.assert_array_equal(direction(e, p, alive, torus=torus), direction(e, live, torus=torus))


def test_pursuer_on_the_evader_gives_standstill_not_nan() -> None:
    got = direction([[40.0, 40.0]], [[[40.0, 40.0], [45.0, 41.0]]])
    assert np.array_equal(got, [[0.0, 0.0]])


def test_coincident_pursuers_act_as_one() -> None:
    single = direction([50.0, 50.0], [[56.0, 52.0], [44.0, 58.0]])
    doubled = direction([50.0, 50.0], [[56.0, 52.0], [56.0, 52.0], [44.0, 58.0], [44.0, 58.0]])
    np.testing.assert_allclose(doubled, single, atol=1e-14)


@pytest.mark.parametrize("e", [[0.0, 0.0], [100.0, 100.0], [0.0, 50.0], [100.0, 30.0]])
def test_evader_at_wall_or_corner_gets_unit_direction(e: list[float]) -> None:
    p = np.array([[10.0, 10.0], [90.0, 90.0], [10.0, 50.0], [90.0, 30.0], [5.0, 40.0]])
    got = direction(e, p, r=30.0)
    assert np.isfinite(got).all()
    assert np.linalg.norm(got) == pytest.approx(1.0)


def test_evader_on_torus_half_line_is_handled() -> None:
    # the reference crashes at an evader coordinate of exactly W/2; here it is simply not shifted
    got = direction([50.0, 50.0], [[55.0, 50.0], [50.0, 44.0]], torus=True)
    assert np.linalg.norm(got) == pytest.approx(1.0)
    # pinned (this implementation; shifting the half line as well gives (-0.106, 0.994))
    np.testing.assert_allclose(got, [-0.03399395, 0.99942204], atol=1e-7)


# --- batching and invariances -------------------------------------------------------------------------------


def test_broadcast_many_evaders_per_copy_equals_loop() -> None:
    rng = np.random.default_rng(4)
    e = rng.uniform(0, W, (3, 5, 2))
    p = rng.uniform(0, W, (3, 12, 2))
    radius = np.array([20.0, 35.0, 80.0])
    got = voronoi_direction(e, p[:, None], obs_radius=radius[:, None], world_size=W, torus=True)
    assert got.shape == (3, 5, 2)
    for i in range(3):
        for m in range(5):
            np.testing.assert_array_equal(got[i, m], direction(e[i, m], p[i], r=radius[i], torus=True))
    # a per-evader alive mask broadcasts against shared pursuer positions
    alive = rng.uniform(size=(3, 5, 12)) < 0.6
    got = voronoi_direction(e, p[:, None], alive, obs_radius=35.0, world_size=W, torus=False)
    for i in range(3):
        for m in range(5):
            np.testing.assert_array_equal(got[i, m], direction(e[i, m], p[i][alive[i, m]], r=35.0))


def _ring(rng: np.random.Generator, centre: np.ndarray, n: int) -> np.ndarray:
    """n pursuers around ``centre`` at radius 4..12 with jittered, evenly spread angles (a closed cell)."""
    phi = (np.arange(n) + rng.uniform(-0.3, 0.3, n)) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi)
    rad = rng.uniform(4, 12, n)
    return centre + rad[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(5, 10))
def test_torus_translation_invariance_of_enclosed_evader(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    e = rng.uniform(0, W, 2)
    p = np.mod(_ring(rng, e, n), W)
    shift = rng.uniform(0, W, 2)
    base = direction(e, p, torus=True)
    moved = direction(np.mod(e + shift, W), np.mod(p + shift, W), torus=True)
    np.testing.assert_allclose(moved, base, atol=1e-9)
    assert np.linalg.norm(base) == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 14), quarter_turns=st.integers(1, 3))
def test_box_rotation_equivariance(seed: int, n: int, quarter_turns: int) -> None:
    rng = np.random.default_rng(seed)
    e = rng.uniform(0, W, 2)
    p = rng.uniform(0, W, (n, 2))
    rot = np.linalg.matrix_power(np.array([[0.0, -1.0], [1.0, 0.0]]), quarter_turns)
    centre = np.array([W / 2, W / 2])
    base = direction(e, p, r=35.0)
    turned = direction((e - centre) @ rot.T + centre, (p - centre) @ rot.T + centre, r=35.0)
    np.testing.assert_allclose(turned, base @ rot.T, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 25), torus=st.booleans())
def test_pursuer_order_does_not_matter(seed: int, n: int, torus: bool) -> None:
    rng = np.random.default_rng(seed)
    e = rng.uniform(0, W, (4, 2))
    p = rng.uniform(0, W, (4, n, 2))
    alive = rng.uniform(size=(4, n)) < 0.8
    perm = rng.permutation(n)
    base = direction(e, p, alive, r=30.0, torus=torus)
    np.testing.assert_allclose(direction(e, p[:, perm], alive[:, perm], r=30.0, torus=torus), base, atol=1e-12)


# --- bad input ----------------------------------------------------------------------------------------------


E2 = np.full((2, 2), 50.0)
P2 = np.full((2, 3, 2), 40.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"evader_pos": np.zeros((2, 3))}, "evader_pos must have shape"),
        ({"pursuer_pos": np.zeros((2, 3))}, "pursuer_pos must have shape"),
        ({"alive": np.ones((2, 4), bool)}, "alive must have shape"),
        ({"alive": np.ones((2, 3))}, "alive must be a bool"),
        ({"pursuer_pos": np.full((3, 3, 2), 40.0)}, "leading shapes do not broadcast"),
        ({"evader_pos": np.array([[50.0, np.nan], [1.0, 1.0]])}, "evader_pos contains NaN"),
        ({"pursuer_pos": np.where(np.arange(3)[None, :, None] == 1, np.inf, P2)}, "pursuer_pos contains NaN or inf"),
        ({"evader_pos": np.array([[101.0, 5.0], [1.0, 1.0]])}, r"evader_pos must lie in \[0, world_size"),
        ({"pursuer_pos": P2 - 41.0}, "pursuer_pos of alive pursuers must lie"),
        ({"obs_radius": np.nan}, "obs_radius must be > 0"),
        ({"obs_radius": 0.0}, "obs_radius must be > 0"),
        ({"obs_radius": np.ones(3)}, "obs_radius with shape"),
        ({"world_size": 0.0}, "world_size must be a positive finite"),
        ({"world_size": np.inf}, "world_size must be a positive finite"),
        ({"max_considered": 0}, "max_considered must be a positive int"),
        ({"max_considered": 2.5}, "max_considered must be a positive int"),
        ({"max_speed": -1.0}, "max_speed must be a positive finite"),
        ({"max_speed": "fast"}, "max_speed must be a positive number"),
        ({"obs_radius": "far"}, "obs_radius must be a numeric array"),
        ({"pursuer_pos": [[["a", "b"]]]}, "pursuer_pos must be a numeric array"),
    ],
)
def test_bad_input_raises_clear_value_error(kwargs: dict, match: str) -> None:
    args = {"evader_pos": E2, "pursuer_pos": P2, "alive": None, "obs_radius": 20.0, "max_speed": 20.0}
    args |= {"world_size": W, "torus": True, **kwargs}
    with pytest.raises(ValueError, match=match):
        evader_velocity(**args)
