"""Hole reacher: geometry, reward, golden agreement with fancy_gym, ProMP vs step twin, rendering."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from golden_data import require_golden
from hypothesis import given, settings
from hypothesis import strategies as st
from render_checks import arm_drawn_at_joints, arm_mask

import registry  # noqa: F401  (registers the ids)
from episodic_envs import planar
from episodic_envs.tasks.hole_reacher import (
    FANCY,
    THESIS,
    HoleReacherEnv,
    HoleReacherModel,
    HoleReacherProMPEnv,
    make_config,
)

FIXED = dict(random_start=False, hole_width=0.25, hole_x=2.0, hole_depth=1.0)


def seg(*pts: tuple[float, float]) -> np.ndarray:
    """Joint positions (n+1, 2) of a polyline."""
    return np.array(pts, dtype=np.float64)


# ----------------------------------------------------------------------------- geometry
@pytest.mark.parametrize(
    "joints,hit",
    [
        (seg((0, 0), (0, 1), (1, 1)), False),  # above ground
        (seg((0, 0), (1, -0.5)), True),  # into the ground left of the hole
        (seg((2, 0.5), (2, -0.5)), False),  # straight down the hole centre
        (seg((2, 0.5), (2, -1.5)), True),  # through the hole floor
        (seg((2.05, 0.5), (2.3, -0.3)), True),  # through the right wall
        (seg((1.9, 0.0), (1.9, -0.9)), False),  # along the left wall (boundary x is free)
        (seg((0, 0), (1.0, 0.0), (2.0, 0.0)), False),  # lying on the ground (y = 0 is free)
        (seg((3, 1), (3, -1e-9)), True),  # just below ground right of the hole
    ],
)
def test_soil_collision_constructed_cases(joints: np.ndarray, hit: bool) -> None:
    for n in (None, 100):
        assert bool(planar.soil_collision(joints[None], 2.0, 0.2, 1.0, n_samples=n)[0]) is hit


def test_sampled_check_misses_a_corner_the_continuous_one_catches() -> None:
    # both end points are free, the middle of the link cuts the hole's left corner (1.9, 0)
    link = seg((1.5, 0.05), (2.0, -0.06))
    assert planar.soil_collision(link[None], 2.0, 0.2, 1.0)[0]
    assert not planar.soil_collision(link[None], 2.0, 0.2, 1.0, n_samples=2)[0]
    assert planar.soil_collision(link[None], 2.0, 0.2, 1.0, n_samples=100)[0]
    short = seg((0.904, 0.0995), (1.904, -0.0005))  # in the soil only for s in (0.995, 0.996)
    assert planar.soil_collision(short[None], 2.0, 0.2, 1.0)[0]
    assert not planar.soil_collision(short[None], 2.0, 0.2, 1.0, n_samples=100)[0]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=4, max_size=4), st.integers(2, 40))
def test_sampled_soil_check_equals_brute_force(coords: list[float], n: int) -> None:
    a, b = np.array(coords[:2]), np.array(coords[2:])
    pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
    left, right, floor = 1.9, 2.1, -1.0
    x, y = pts[:, 0], pts[:, 1]
    brute = np.any(((x < left) & (y < 0)) | ((x > right) & (y < 0)) | ((x > left) & (x < right) & (y < floor)))
    fast = planar.soil_collision(np.stack([a, b])[None], 2.0, 0.2, 1.0, n_samples=n)[0]
    margin = min(np.abs(x - left).min(), np.abs(x - right).min(), np.abs(y).min(), np.abs(y - floor).min())
    if margin > 1e-9:  # away from exact-boundary ties
        assert bool(fast) == bool(brute)


def _brute_soil(pts: np.ndarray, left: float, right: float, floor: float) -> tuple[bool, float]:
    """Point-wise soil test of ``pts`` and their smallest distance to a boundary (for ties)."""
    x, y = pts[:, 0], pts[:, 1]
    hit = np.any(((x < left) & (y < 0)) | ((x > right) & (y < 0)) | ((x > left) & (x < right) & (y < floor)))
    margin = min(np.abs(x - left).min(), np.abs(x - right).min(), np.abs(y).min(), np.abs(y - floor).min())
    return bool(hit), float(margin)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(2, 40),
    st.floats(0.0, 1.0),
    st.floats(0.01, 0.99),
    st.sampled_from(["left", "right", "floor"]),
    st.floats(0.02, 0.15),
    st.floats(-0.9, -0.05),
)
def test_sampled_soil_check_on_stretches_shorter_than_the_grid(
    n: int, s0: float, frac: float, where: str, dx: float, dy: float
) -> None:
    """Segments in the soil only for ``s`` in ``(s0, s0 + frac / (n - 1))``: whether a grid point lands
    there decides the answer, so a shifted or miscounted grid disagrees with the point-wise check."""
    hole_x, width, depth = 2.0, 0.2, 1.0
    left, right, floor = hole_x - width / 2, hole_x + width / 2, -depth
    m = n - 1
    if where == "floor":  # inside the hole, crossing the floor at s0 near the end: in soil on (s0, 1]
        s0 = 1.0 - frac / m
        a = np.array([hole_x + dx * 0.3, floor - s0 * dy])
        b = a + np.array([0.0, dy])
    else:  # crossing y = 0 at s0 while outside the wall, then the wall at s1: in soil on (s0, s1)
        s0 = s0 * (1.0 - frac / m)
        s1 = s0 + frac / m
        a = np.array([left - s1 * dx, -s0 * dy])
        b = a + np.array([dx, dy])
        if where == "right":  # the mirror image about the hole's centre
            a[0], b[0] = 2 * hole_x - a[0], 2 * hole_x - b[0]
    pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
    brute, margin = _brute_soil(pts, left, right, floor)
    fast = planar.soil_collision(np.stack([a, b])[None], hole_x, width, depth, n_samples=n)[0]
    if margin > 1e-9:  # away from exact-boundary ties
        assert bool(fast) == brute
    assert planar.soil_collision(np.stack([a, b])[None], hole_x, width, depth)[0]  # continuous: always in


def test_self_collision_and_prefilter() -> None:
    folded = np.array([0.0, 2.5, 2.5, 0.0, 0.0])  # links 1 and 3 cross
    joints, angles = planar.forward_kinematics(folded[None], np.ones(5), return_angles=True)
    assert planar.self_collision(joints)[0] and planar.self_collision(joints, angles)[0]
    bent = np.array([np.pi / 2, -0.6, -0.6, -0.6, -0.6])  # a smooth curve: no collision
    joints, angles = planar.forward_kinematics(bent[None], np.ones(5), return_angles=True)
    assert not planar.self_collision(joints)[0] and not planar.self_collision(joints, angles)[0]
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, size=(2000, 5))
    joints, angles = planar.forward_kinematics(q, np.ones(5), return_angles=True)
    full = planar.self_collision(joints)
    assert 0 < full.sum() < len(q)
    np.testing.assert_array_equal(planar.self_collision(joints, angles), full)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=4, max_size=4), st.lists(st.floats(0.1, 3), min_size=4, max_size=4))
def test_forward_kinematics_keeps_link_lengths(q: list[float], lengths: list[float]) -> None:
    joints, angles = planar.forward_kinematics(np.array([q]), np.array(lengths), return_angles=True)
    np.testing.assert_allclose(np.linalg.norm(np.diff(joints[0], axis=0), axis=1), lengths, rtol=1e-9)
    np.testing.assert_allclose(angles[0], np.cumsum(q), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(joints[0, 0], [0.0, 0.0])


def test_forward_kinematics_upright_and_base() -> None:
    joints = planar.forward_kinematics(np.array([[np.pi / 2, 0, 0, 0, 0]]), np.ones(5), base=np.array([3.0, 0.0]))
    np.testing.assert_allclose(joints[0, :, 0], 3.0, atol=1e-12)
    np.testing.assert_allclose(joints[0, :, 1], np.arange(6.0), atol=1e-12)


# ----------------------------------------------------------------------------- reward
def test_thesis_reward_terms() -> None:
    m = HoleReacherModel(THESIS)
    ctx = {k: np.asarray(v)[None] for k, v in m.sample_context(np.random.default_rng(0)).items()}
    u = np.full((1, 5), 2.0)  # tau = 20
    z = np.zeros((1, 5))

    def r(ee: tuple[float, float], collided: bool, terminal: bool, dense: bool = True) -> float:
        mm = m if dense else HoleReacherModel(make_config(reward="sparse"))
        joints = np.zeros((1, 6, 2))
        joints[0, -1] = ee
        return float(mm.reward(joints, u, z, np.array([collided]), np.array([terminal]), ctx)[0][0])

    d = np.hypot(1.0, 1.1)
    assert r((1.0, 1.0), False, False) == pytest.approx(np.exp(-d) - 0.2)
    assert r((2.0, -0.6), False, False) == pytest.approx(1.6 - 0.2)
    assert r((2.0, -0.6), False, True) == pytest.approx(np.exp(-0.5) - 0.2)
    assert r((2.0, -0.6), True, True) == pytest.approx(0.25 * np.exp(-0.5) - 0.2)
    assert r((2.0, -0.6), False, False, dense=False) == pytest.approx(-0.02)
    assert r((2.0, -0.6), True, True, dense=False) == pytest.approx(0.25 * np.exp(-0.5) - 0.02)


def test_noisy_depth_and_fixed_geometry() -> None:
    env = HoleReacherProMPEnv(noisy=True)
    assert env.model.cfg.depth_noise == (0.98, 1.02)
    depths = np.array([env.model.sample_context(np.random.default_rng(i))["hole_depth"] for i in range(200)])
    assert depths.min() >= 0.98 and depths.max() <= 1.02 and depths.std() > 0.005
    ctx = HoleReacherProMPEnv().model.sample_context(np.random.default_rng(0))
    assert (ctx["hole_x"], ctx["hole_width"], ctx["hole_depth"]) == (2.0, 0.2, 1.0)
    np.testing.assert_allclose(ctx["goal"], [2.0, -0.1])
    np.testing.assert_allclose(ctx["q0"], [np.pi / 2, 0, 0, 0, 0])


def test_control_modes_resolve_their_limits() -> None:
    assert THESIS.control == "velocity" and THESIS.max_action == pytest.approx(2 * np.pi)
    torque = make_config(control="torque")
    assert torque.max_action == 100.0 and HoleReacherEnv(control="torque").action_space.high[0] == 100.0
    assert make_config(control="torque", max_action=5.0).max_action == 5.0


def test_torque_mode_tracks_with_pd() -> None:
    env = HoleReacherProMPEnv(control="torque")
    params = np.tile([0.0, 0.0, -0.6], 5)[None]
    out = env.evaluate(params, seeds=0, return_trajectories=True)
    err = np.abs(out["pos"][0, -1] - out["des_pos"][0, -1]).max()
    assert err < 0.05 and np.abs(out["action"]).max() <= 100.0


def test_param_dims_and_bounds() -> None:
    env = gym.make("pszoo/HoleReacherProMP-v0")
    assert env.unwrapped.param_dim == 15 and np.all(np.isfinite(env.action_space.high))
    fancy = gym.make("pszoo/HoleReacherProMP-v0", config="fancy")
    assert fancy.unwrapped.param_dim == 25 and np.all(np.isfinite(fancy.action_space.high))


def test_unknown_and_bad_kwargs_raise() -> None:
    with pytest.raises(TypeError, match="hole_wdth"):
        HoleReacherProMPEnv(hole_wdth=0.3)
    with pytest.raises(ValueError, match="reward"):
        HoleReacherProMPEnv(reward="medium")
    with pytest.raises(ValueError, match="config"):
        HoleReacherProMPEnv(config="alr")
    with pytest.raises(ValueError, match="hole_depth"):
        HoleReacherEnv(hole_depth=-1.0)
    with pytest.raises(ValueError, match="noisy"):
        HoleReacherEnv(noisy="yes")


# ----------------------------------------------------------------------------- episodes
#: Mean of a CMA-ES run on the dense thesis task (300 iterations, popsize 32): reaches ~0.49 m
#: into the hole without touching anything.
SOLVED = [0.898, 0.254, 0.098, 1.095, -1.097, 2.117, 2.199, 3.578, -0.543, 3.413, 0.72, 2.834, 2.914, 0.319, 2.202]


@pytest.mark.parametrize("kwargs", [dict(), dict(noisy=True), dict(reward="sparse")])
def test_known_solution_reaches_into_the_hole(kwargs: dict) -> None:
    env = HoleReacherProMPEnv(**kwargs)
    out = env.evaluate(np.repeat(np.array(SOLVED)[None], 8, axis=0), seeds=0)
    assert np.all(out["is_success"]) and not out["collision"].any() and np.all(out["length"] == 200)
    assert np.all(out["max_depth"] > 0.4) and np.all(np.abs(out["final_ee_x"] - 2.0) < 0.1)
    tipped = env.evaluate(np.array(SOLVED)[None] * 1.15, seeds=[0])  # a little further: the arm hits the wall
    assert tipped["collision"][0]
    if "reward" not in kwargs:  # (sparse: a shorter, colliding episode may pay less action cost)
        assert np.all(out["return"] > 100)  # ~200 steps of 1 + |y| below ground minus action costs
        assert tipped["return"][0] < out["return"][0]


def test_zero_params_stay_upright_without_collision() -> None:
    env = HoleReacherProMPEnv()
    out = env.evaluate(np.zeros((1, 15)), seeds=0)
    assert out["length"][0] == 200 and not out["collision"][0]
    assert out["action_cost"][0] == 0.0 and out["final_ee_y"][0] == pytest.approx(5.0)


def test_folding_params_end_with_penalty_not_nan() -> None:
    env = HoleReacherProMPEnv(reward="sparse")
    last_basis = np.tile([0.0, 0.0, 1.0], 5)  # constant weights would cancel with the zero start
    out = env.evaluate(np.stack([2 * np.pi * last_basis, -2 * np.pi * last_basis, 1e9 * last_basis]), seeds=0)
    assert np.all(out["collision"]) and np.all(out["length"] < 200) and np.all(np.isfinite(out["return"]))


@pytest.mark.parametrize(
    "kwargs", [dict(), dict(reward="sparse", noisy=True), dict(config="fancy"), dict(control="torque")]
)
def test_evaluate_rows_equal_steps(kwargs: dict) -> None:
    env = gym.make("pszoo/HoleReacherProMP-v0", **kwargs)
    base = env.unwrapped
    env.reset(seed=42)
    params = np.random.default_rng(1).normal(scale=0.4, size=(6, base.param_dim))
    infos = []
    for p in params:  # one episode per reset (a contextual env needs it: fancy observes its context)
        infos.append(env.step(p))
        env.reset()
    batch = base.evaluate(params, seeds=[i[4]["episode_seed"] for i in infos])
    for k, (_, ret, _, _, info) in enumerate(infos):
        assert batch["return"][k] == ret
        for key in ("is_success", "length", "collision", "final_goal_dist"):
            assert batch[key][k] == info[key]


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.sampled_from(["thesis", "fancy"]))
def test_rows_do_not_depend_on_the_batch(seed: int, k: int, config: str) -> None:
    """Permuting/sub-setting the rows of evaluate permutes/sub-sets the results bit for bit."""
    env = HoleReacherProMPEnv(config=config)
    rng = np.random.default_rng(seed)
    params = rng.normal(scale=0.5, size=(k, env.param_dim))
    seeds = rng.integers(0, 2**62, size=k)
    full = env.evaluate(params, seeds=seeds)
    perm = rng.permutation(k)[: max(1, k // 2)]
    part = env.evaluate(params[perm], seeds=seeds[perm])
    for key, value in part.items():
        np.testing.assert_array_equal(value, full[key][perm], err_msg=key)
    assert np.all(np.isfinite(full["return"])) and np.all((full["length"] >= 1) & (full["length"] <= 200))


def test_step_twin_reproduces_promp_episode() -> None:
    """Feeding the ProMP env's executed commands to the step twin gives the same rewards."""
    for kwargs in (dict(), dict(config="fancy"), dict(reward="sparse", noisy=True), dict(control="torque")):
        promp = HoleReacherProMPEnv(**kwargs)
        params = np.random.default_rng(3).normal(scale=0.5, size=(4, promp.param_dim))
        out = promp.evaluate(params, seeds=[0, 1, 2, 3], return_trajectories=True)
        twin = HoleReacherEnv(**kwargs)
        for k in range(4):
            twin.reset(seed=int(out["episode_seed"][k]))
            total, t = 0.0, 0
            while True:
                obs, r, term, trunc, info = twin.step(out["action"][k, t].astype(np.float32))
                assert r == pytest.approx(out["step_reward"][k, t], abs=1e-5)
                total, t = total + r, t + 1
                if term or trunc:
                    break
            assert t == out["length"][k] and total == pytest.approx(out["return"][k], abs=1e-4)
            assert info["collision"] == out["collision"][k] and info["is_success"] == out["is_success"][k]
            np.testing.assert_allclose(obs[:5], out["pos"][k, t - 1], atol=1e-4)


def test_step_env_bad_actions_and_order() -> None:
    env = HoleReacherEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (11,) and obs[-1] == 0.0
    state = env.np_random.bit_generator.state
    with pytest.raises(ValueError, match=r"\(5,\)"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(5, np.nan))
    assert env.np_random.bit_generator.state == state
    obs2 = env.step(np.zeros(5, np.float32))[0]
    np.testing.assert_array_equal(obs2[:10], obs[:10])  # the bad actions did not move the arm
    assert obs2[-1] == pytest.approx(1 / 200)
    for _ in range(199):
        *_, term, trunc, _ = env.step(np.zeros(5, np.float32))
    assert trunc and not term
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.zeros(5, np.float32))


# ----------------------------------------------------------------------------- golden
@pytest.mark.parametrize("variant", ["v0", "fixed"])
@pytest.mark.parametrize("group", ["std", "s03"])
def test_golden_promp_episodes(variant: str, group: str) -> None:
    g = dict(np.load(require_golden() / f"holereacher_promp_{variant}_{group}.npz"))
    env = HoleReacherProMPEnv(config="fancy", **(FIXED if variant == "fixed" else {}))
    out = env.evaluate(g["params"], seeds=g["reset_seed"].astype(np.int64), return_trajectories=True)
    np.testing.assert_array_equal(out["length"], g["ep_length"])
    np.testing.assert_array_equal(out["collision"], g["is_collided"])
    np.testing.assert_array_equal(out["is_success"], g["is_success"])
    np.testing.assert_allclose(out["return"], g["ep_return"], rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(out["des_pos"], g["des_pos"], atol=2e-6)
    rows = np.arange(len(g["params"]))
    final_ee = out["joints"][rows, out["length"] - 1, -1]
    np.testing.assert_allclose(final_ee, g["final_ee"], atol=1e-5)
    np.testing.assert_allclose(np.nan_to_num(out["step_reward"]), np.nan_to_num(g["step_rewards"]), atol=1e-5)
    # the context observation fancy_gym's black-box wrapper returns at reset (18 values; fixed: 2)
    ctx_obs = env.context_observation(g["reset_seed"].astype(np.int64))
    np.testing.assert_allclose(ctx_obs, g["context_obs"], atol=1e-5)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs, env.context_observation([info["episode_seed"]])[0])
    assert env.observation_space.contains(obs) and obs.shape == g["context_obs"].shape[1:]


@pytest.mark.parametrize("variant", ["v0", "fixed"])
@pytest.mark.parametrize("group", ["random", "const"])
def test_golden_step_episodes(variant: str, group: str) -> None:
    g = dict(np.load(require_golden() / f"holereacher_step_{variant}_{group}.npz"))
    env = HoleReacherEnv(config="fancy", **(FIXED if variant == "fixed" else {}))
    for e, seed in enumerate(g["reset_seed"]):
        obs, _ = env.reset(seed=int(seed))
        np.testing.assert_array_equal(obs[:5], g["init_joint_angles"][e].astype(np.float32))
        steps = []
        for t in range(200):
            obs, r, term, trunc, info = env.step(g["actions"][e, t])
            flags = (info["collision"], info["soil_collision"], info["self_collision"] or info["joint_limit"])
            steps.append((r, *flags, *obs[:5]))
            if term or trunc:
                break
        n = g["length"][e]
        rec = np.array(steps, dtype=np.float64)
        assert len(rec) == n and term == g["terminated"][e, n - 1] and trunc == g["truncated"][e, n - 1]
        np.testing.assert_allclose(rec[:, 0], g["reward"][e, :n], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(rec[:, 1].astype(bool), g["is_collided"][e, :n])
        np.testing.assert_array_equal(rec[:, 2].astype(bool), g["wall_collision"][e, :n])
        np.testing.assert_array_equal(rec[:, 3].astype(bool), g["self_collision"][e, :n])
        np.testing.assert_allclose(rec[:, 4:], g["joint_pos"][e, :n], atol=1e-6)
        assert rec[:, 0].sum() == pytest.approx(g["ep_return"][e], abs=1e-10)


def test_fancy_preset_constants() -> None:
    assert FANCY.control == "velocity" and FANCY.collision_samples == 100 and FANCY.n_basis == 5
    assert FANCY.max_action == pytest.approx(2 * np.pi, abs=1e-6) and FANCY.weight_scale == 2.0


# ----------------------------------------------------------------------------- rendering
def test_render_frames_and_rgb_array() -> None:
    env = gym.make("pszoo/HoleReacherProMP-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    frames = env.unwrapped.render_frames(np.zeros(15), seed=0, every=50)
    assert len(frames) == 1 + 4 and all(f.shape == frame.shape for f in frames)
    step_env = gym.make("pszoo/HoleReacher-v0", render_mode="rgb_array")
    step_env.reset(seed=0)
    step_env.step(step_env.action_space.sample())
    assert step_env.render().shape == frame.shape
    params = np.random.default_rng(1).uniform(-1, 1, 15)  # the end effector travels ~4.3 m in 200 steps
    moving = env.unwrapped.render_frames(params, seed=0, every=50)
    assert (arm_mask(moving[0]) != arm_mask(moving[-1])).sum() > 100  # the arm moved across the frames


def test_render_draws_the_arm_where_its_joints_are() -> None:
    env = HoleReacherEnv(render_mode="rgb_array", **FIXED)
    env.reset(seed=0)
    first = env.render()
    joints0 = env.model.joints(env.episode.q, env.episode.ctx)[0][0]
    arm_drawn_at_joints(env, first, joints0)
    for _ in range(15):
        env.step(np.array([1.0, -1.0, 0.5, 0.0, 0.0], dtype=np.float32))
    last = env.render()
    joints1 = env.model.joints(env.episode.q, env.episode.ctx)[0][0]
    arm_drawn_at_joints(env, last, joints1)
    assert np.abs(joints1[-1] - joints0[-1]).max() > 0.2  # the end effector moved, and so do its pixels
    assert (arm_mask(first) != arm_mask(last)).sum() > 100
    soil = np.array([0x8D, 0x6E, 0x4F])  # the ground to the left of the hole, below y = 0
    ax = env.episode.renderer._fig.axes[0]
    x, y = ax.transData.transform([[FIXED["hole_x"] - 1.0, -0.3]])[0]
    assert np.abs(first[int(round(first.shape[0] - y)), int(round(x))].astype(int) - soil).sum() < 10


def test_pszoo_render_cli(tmp_path: Path) -> None:
    params = tmp_path / "p.npy"
    np.save(params, np.linspace(-0.5, 0.5, 15))
    out = tmp_path / "ep.gif"
    cmd = [sys.executable, "-m", "benchmarks.cli", "render", "pszoo/HoleReacherProMP-v0"]
    res = subprocess.run(cmd + ["--params", str(params), "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 1000 and out.read_bytes()[:3] == b"GIF"


def test_fancy_step_twin_executes_out_of_range_actions_as_fancy_gym() -> None:
    """fancy_gym's HoleReacher integrates the given velocity unclipped; the thesis twin clips it."""
    fancy, thesis = HoleReacherEnv(config="fancy"), HoleReacherEnv()
    big = np.full(5, 3 * np.pi, np.float32)  # 1.5x the 2 pi bound
    for env in (fancy, thesis):
        env.reset(seed=1)
    q_f = fancy.step(big)[0][:5] - fancy.reset(seed=1)[0][:5]
    q_t = thesis.step(big)[0][:5] - thesis.reset(seed=1)[0][:5]
    np.testing.assert_allclose(q_f, 0.01 * big, rtol=1e-5)  # q += dt * a, as given (float32 obs)
    np.testing.assert_allclose(q_t, 0.01 * 2 * np.pi, rtol=1e-5)  # clipped to 2 pi
    with pytest.raises(ValueError, match="clip_actions"):
        HoleReacherEnv(clip_actions="no")


def test_thesis_promp_env_stays_non_contextual() -> None:
    env = HoleReacherProMPEnv(noisy=True)
    obs, info = env.reset(seed=0)
    assert not env.contextual and obs.tolist() == [0.0] and "episode_seed" not in info
    env.step(np.zeros(15))
    env.step(np.zeros(15))  # non-contextual: steps without a reset in between stay allowed
    fancy = HoleReacherProMPEnv(config="fancy")
    fancy.reset(seed=0)
    fancy.step(np.zeros(25))
    with pytest.raises(RuntimeError, match="reset"):
        fancy.step(np.zeros(25))  # contextual: the observed episode was used up


#: Returns of ``evaluate(uniform(-0.6, 0.6) params from default_rng(case), seeds=7)`` recorded before
#: the issue-15.2 refactor (one model + generic envs), which kept them bit for bit; a change of the
#: physics or the reward must update them knowingly. Tolerance 1e-12 (relative): round-off only.
PINNED = {
    0: (
        dict(),
        [-0.4659958760074417, -0.4361641591054458, 1.1743512708709682, -0.5883722237197484, -0.1509758590979033],
    ),
    1: (
        dict(reward="sparse", noisy=True),
        [-0.10491336616168029, -0.09974497436867612, -0.0896321277066851, -0.11017745457706005, -0.10961288581946643],
    ),
    4: (
        dict(control="torque"),
        [-9.640348174523147, -6.2153105216294104, -3.9951602607380616, -13.984841555462026, -5.892417461735192],
    ),
}


@pytest.mark.parametrize("case", sorted(PINNED))
def test_thesis_returns_are_pinned(case: int) -> None:
    kwargs, returns = PINNED[case]
    env = HoleReacherProMPEnv(**kwargs)
    params = np.random.default_rng(case).uniform(-1, 1, (5, env.param_dim)) * 0.6
    out = env.evaluate(params, seeds=7)
    np.testing.assert_allclose(out["return"], returns, rtol=1e-12, atol=1e-12)
    assert np.all(out["length"] == 200) and not out["collision"].any()
