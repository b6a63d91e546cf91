"""Multi-arm hole reacher (thesis 6.1.3): layout, weight blocks, arm-arm collisions, reward, twin."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from render_checks import arm_drawn_at_joints, arm_mask

import registry  # noqa: F401
from episodic_envs import planar
from episodic_envs.tasks.hole_reacher import HoleReacherProMPEnv
from episodic_envs.tasks.multi_hole_reacher import (
    MultiHoleReacherEnv,
    MultiHoleReacherModel,
    MultiHoleReacherProMPEnv,
    multi_arm_layout,
)


@pytest.mark.parametrize("n_arms", [1, 2, 3, 4, 8])
def test_layout(n_arms: int) -> None:
    bases, goals, width = multi_arm_layout(n_arms)
    assert bases.shape == goals.shape == (n_arms, 2) and width == pytest.approx(0.2 * n_arms)
    assert np.all(np.diff(bases[:, 0]) > 0)  # ordered left to right
    assert np.all(np.abs(bases[:, 0]) > width / 2) and np.all(bases[:, 1] == 0)
    assert np.all(np.abs(goals[:, 0]) < width / 2) and np.all(goals[:, 1] == -0.1)
    assert len(set(np.round(goals[:, 0], 9))) == n_arms  # one slot per arm
    assert np.all(np.linalg.norm(goals - bases, axis=1) < 5.0)  # every goal within reach


@pytest.mark.parametrize("n_arms,dim", [(4, 60), (8, 120)])
def test_param_counts_match_table_6_1(n_arms: int, dim: int) -> None:
    env = gym.make("pszoo/MultiHoleReacherProMP-v0", n_arms=n_arms)
    assert env.unwrapped.param_dim == dim and env.unwrapped.block_size == 15


def test_blocks_are_arm_major() -> None:
    env = MultiHoleReacherProMPEnv(n_arms=3)
    params = np.zeros((1, 45))
    params[0, 15 + 2] = 0.8  # arm 1, joint 0, last basis
    out = env.evaluate(params, seeds=0, return_trajectories=True)
    moved = np.abs(out["pos"][0, -1] - out["pos"][0, 0]) > 1e-3
    assert moved[5] and moved.sum() == 1  # only q[arm 1, joint 0]


def test_single_arm_hole_reacher_is_the_one_arm_case() -> None:
    """The thesis arm moves identically in both tasks (same model code)."""
    params = np.random.default_rng(0).normal(scale=0.3, size=(3, 15))
    multi = MultiHoleReacherProMPEnv(n_arms=1).evaluate(params, seeds=1, return_trajectories=True)
    single = HoleReacherProMPEnv().evaluate(params, seeds=1, return_trajectories=True)
    np.testing.assert_array_equal(multi["pos"], single["pos"])
    np.testing.assert_array_equal(multi["action_cost"], single["action_cost"])


def test_arm_arm_collision_constructed() -> None:
    vertical = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]])
    crossing = np.array([[-1.0, 1.5], [1.0, 1.5], [2.0, 1.5]])
    apart = vertical + [3.0, 0.0]
    assert planar.arm_arm_collision(np.stack([vertical, crossing])[None])[0]
    assert not planar.arm_arm_collision(np.stack([vertical, apart])[None])[0]
    assert planar.arm_arm_collision(np.stack([apart, vertical, crossing])[None])[0]
    # bounding-box prefilter never changes the answer
    rng = np.random.default_rng(0)
    joints = rng.uniform(-2, 2, size=(500, 3, 4, 2))
    brute = np.zeros(500, bool)
    for a in range(3):
        for b in range(a + 1, 3):
            for i in range(3):
                for j in range(3):
                    pa, pb = joints[:, a], joints[:, b]
                    brute |= planar.segments_intersect(pa[:, i], pa[:, i + 1], pb[:, j], pb[:, j + 1])
    np.testing.assert_array_equal(planar.arm_arm_collision(joints), brute)


def test_reward_terms_6_1_3() -> None:
    m = MultiHoleReacherModel(n_arms=2)
    ctx = {k: np.asarray(v)[None] for k, v in m.sample_context(np.random.default_rng(0)).items()}
    joints = np.zeros((1, 2, 6, 2))
    joints[0, :, -1] = m.goals + [[0.0, 0.3], [0.0, 0.5]]  # mean distance 0.4
    u = np.full((1, 10), 3.0)  # tau = 90

    def r(collided: bool, terminal: bool) -> float:
        return float(m.reward(joints, u, u, np.array([collided]), np.array([terminal]), ctx)[0][0])

    assert r(False, False) == pytest.approx(-90e-5)
    assert r(False, True) == pytest.approx(0.25 + np.exp(-0.4) - 90e-5)
    assert r(True, True) == pytest.approx(0.25 * np.exp(-0.4) - 90e-5)


def test_episode_metrics_and_noise() -> None:
    env = MultiHoleReacherProMPEnv(n_arms=4, noisy=True)
    out = env.evaluate(np.zeros((2, 60)), seeds=0)
    assert np.all(out["length"] == 200) and not out["collision"].any()
    assert out["mean_ee_height"][0] == pytest.approx(5.0)
    assert out["return"][0] == pytest.approx(0.25 + np.exp(-out["mean_goal_dist"][0]))
    tilt = np.zeros((1, 60))
    tilt[0, 2] = -1.2  # the leftmost arm falls right onto its neighbour
    hit = env.evaluate(tilt, seeds=0)
    assert hit["collision"][0] and hit["arm_collision"][0] and hit["length"][0] < 200
    assert np.isfinite(hit["return"][0])


def test_step_twin_matches_promp() -> None:
    promp = MultiHoleReacherProMPEnv(n_arms=2)
    params = np.random.default_rng(2).normal(scale=0.3, size=(2, 30))
    out = promp.evaluate(params, seeds=[5, 6], return_trajectories=True)
    twin = MultiHoleReacherEnv(n_arms=2)
    for k in range(2):
        obs, _ = twin.reset(seed=int(out["episode_seed"][k]))
        assert obs.shape == (21,)
        total = 0.0
        for t in range(200):
            obs, r, term, trunc, info = twin.step(out["action"][k, t].astype(np.float32))
            total += r
            if term or trunc:
                break
        assert t + 1 == out["length"][k] and total == pytest.approx(out["return"][k], abs=1e-4)
        assert info["arm_collision"] == out["arm_collision"][k]


def test_bad_kwargs() -> None:
    with pytest.raises(TypeError, match="hole_x"):
        MultiHoleReacherProMPEnv(hole_x=1.0)
    with pytest.raises(ValueError, match="n_arms"):
        MultiHoleReacherProMPEnv(n_arms=0)
    with pytest.raises(ValueError, match="base_spacing"):
        MultiHoleReacherEnv(base_spacing=-1.0)
    with pytest.raises(TypeError, match="bogus.*n_arms"):
        MultiHoleReacherProMPEnv(bogus=1)


def test_render_frames() -> None:
    env = MultiHoleReacherProMPEnv(n_arms=4, render_mode="rgb_array")
    frames = env.render_frames(np.zeros(60), seed=0, every=100)
    assert len(frames) == 3 and frames[0].dtype == np.uint8
    step = MultiHoleReacherEnv(n_arms=4, render_mode="rgb_array")
    step.reset(seed=0)
    first = step.render()
    arm_drawn_at_joints(step, first, step.model.joints(step.episode.q, step.episode.ctx)[0][0])  # all four arms
    for _ in range(10):
        step.step(np.full(step.action_space.shape, 0.8, dtype=np.float32))
    last = step.render()
    arm_drawn_at_joints(step, last, step.model.joints(step.episode.q, step.episode.ctx)[0][0])
    assert (arm_mask(first) != arm_mask(last)).sum() > 100


def test_four_arm_returns_are_pinned() -> None:
    """Returns recorded before the issue-15.2 refactor (kept bit for bit); tolerance 1e-12 (round-off)."""
    env = MultiHoleReacherProMPEnv(n_arms=4)
    params = np.random.default_rng(8).uniform(-1, 1, (5, 60)) * 0.6
    out = env.evaluate(params, seeds=7)
    expected = [
        2.203715449520921e-4, 6.554659892083712e-4, 0.25066970839904545, 1.422675341854549e-4, 7.695902755209896e-4
    ]
    np.testing.assert_allclose(out["return"], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(out["length"], [44, 25, 200, 43, 22])
