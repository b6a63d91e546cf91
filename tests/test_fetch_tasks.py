"""Fetch tasks (issue 27): the MuJoCo-4 shim, the task-space ProMP black-box envs, the step envs.

Equivalence with gymnasium-robotics is exact (``np.array_equal``): the black-box episode runs the
env's own control code on its own model and data, so any difference is a bug.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from system_deps import require_module  # noqa: E402

require_module("mujoco", "mujoco")
require_module("gymnasium_robotics", "robotics")  # skips (fails under CI) when the extra is missing

import registry  # noqa: E402,F401  (registers the pszoo ids)
from episodic_envs import fetch_compat  # noqa: E402

TASKS = ("Reach", "Push", "Slide", "PickAndPlace")
DIMS = {"Reach": 15, "Push": 15, "Slide": 15, "PickAndPlace": 20}


def _smooth(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + (b - a) * (3 * s**2 - 2 * s**3)


def _reach_weights(u) -> np.ndarray:
    """Hand-made Reach trajectory: the gripper site straight to the goal in 40 steps, then held."""
    m = u.model
    m.env.reset(seed=m.reset_seed)
    d = m.env.data
    x0 = d.xpos[m._body].copy()
    target = m.env.goal - (d.site_xpos[m._grip] - x0)
    path = np.vstack([_smooth(x0, target, 40), np.repeat(target[None], 10, 0)])
    return m.fit_weights(path, x0)


def _sweep_weights(u) -> np.ndarray:
    """Hand-made sweep through the object: behind it at its height, then 10 cm past it
    (PickAndPlace: fingers open, then closing)."""
    m = u.model
    m.env.reset(seed=m.reset_seed)
    d = m.env.data
    x0 = d.xpos[m._body].copy()
    o = d.site_xpos[m._object] - (d.site_xpos[m._grip] - x0)
    dirn = np.r_[(o - x0)[:2] / np.linalg.norm((o - x0)[:2]), 0.0]
    behind, past = o - 0.08 * dirn, o + 0.1 * dirn
    path = np.vstack([_smooth(x0, np.r_[behind[:2], x0[2]], 12), _smooth(np.r_[behind[:2], x0[2]], behind, 10),
                      _smooth(behind, past, 18), np.repeat(past[None], 10, 0)])  # fmt: skip
    if m.gripper:
        path = np.hstack([path, np.r_[np.ones(25), -np.ones(25)][:, None]])
    return m.fit_weights(path, x0)


def _step_loop(model, w: np.ndarray, reset_seed: int):
    """gymnasium-robotics' own step loop (gym.make, its wrappers) fed the same tracking actions."""
    env = gym.make(model.env_id)
    env.reset(seed=reset_seed)
    inner = env.unwrapped
    des = model.desired(w, inner.data.xpos[model._body].copy())
    for t in range(model.n_steps):
        obs, _, _, truncated, info = env.step(model.action(inner, des[t]))
    env.close()
    return obs, info, truncated


# ------------------------------------------------------------------ shim
def test_shim_fixes_the_mujoco4_enum_comparison():
    import mujoco
    from gymnasium_robotics.utils import mujoco_utils

    fetch_compat.install()
    if not fetch_compat.needs_shim():
        pytest.skip("this MuJoCo compares its enums with NumPy integers correctly; the shim is inactive")
    assert fetch_compat.installed()
    fetch_compat.uninstall()
    try:
        with pytest.raises(AssertionError):  # gymnasium-robotics' own check, unpatched
            gym.make("FetchPush-v4")
    finally:
        assert fetch_compat.install()
    env = gym.make("FetchPush-v4")
    env.reset(seed=0)
    m, d = env.unwrapped.model, env.unwrapped.data
    assert mujoco_utils.get_joint_qpos(m, d, "object0:joint").shape == (7,)
    assert mujoco_utils.get_joint_qvel(m, d, "object0:joint").shape == (6,)
    assert mujoco_utils.get_joint_qpos(m, d, "robot0:slide0").shape == (1,)
    assert int(m.jnt_type[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "robot0:slide0")]) == 2
    with pytest.raises(ValueError, match="no_such_joint"):
        mujoco_utils.set_joint_qpos(m, d, "no_such_joint", 0.0)
    with pytest.raises(ValueError, match="incorrect shape"):
        mujoco_utils.set_joint_qpos(m, d, "object0:joint", np.zeros(3))
    assert fetch_compat.install()  # idempotent
    env.close()


# ------------------------------------------------------------------ black-box envs
@pytest.mark.parametrize("task", TASKS)
def test_registered_variants_pass_the_env_checker(task):
    from gymnasium.utils.env_checker import check_env

    for variant in ("", "RandomGoal"):
        env = gym.make(f"pszoo/Fetch{task}{variant}ProMP-v0")
        assert env.action_space.shape == (DIMS[task],)
        check_env(env.unwrapped, skip_render_check=True)
        env.close()


@pytest.mark.parametrize("task", ["Push", "PickAndPlace"])
def test_evaluate_equals_gymnasium_robotics_step_loop(task):
    env = gym.make(f"pszoo/Fetch{task}ProMP-v0")
    u = env.unwrapped
    w = np.stack([_sweep_weights(u), np.random.default_rng(3).normal(size=u.param_dim)])
    out = u.evaluate(w, seeds=0, return_trajectories=True)
    moved = 0
    for k in range(2):
        obs, info, truncated = _step_loop(u.model, w[k], 0)
        assert truncated
        assert np.array_equal(obs["achieved_goal"], out["object_pos"][k, -1])
        assert np.array_equal(obs["observation"][:3], out["gripper_pos"][k, -1])
        assert bool(info["is_success"]) == bool(out["is_success"][k])
        moved += out["object_displacement"][k] > 0.01
    assert moved >= 1, "no row moved the object: the equivalence would not cover contact"


def test_hand_made_reach_succeeds_and_success_is_gymnasium_robotics_criterion():
    env = gym.make("pszoo/FetchReachProMP-v0")
    u = env.unwrapped
    w = _reach_weights(u)
    out = u.evaluate(np.stack([w, np.zeros_like(w)]), seeds=0)
    assert out["is_success"].tolist() == [True, False]
    assert out["final_distance"][0] < 0.05 <= out["final_distance"][1]
    np.testing.assert_allclose(out["return"], -out["final_distance"])
    obs, info, _ = _step_loop(u.model, w, 0)
    assert bool(info["is_success"]) and np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) < 0.05


def test_zero_start_and_weight_scale():
    u = gym.make("pszoo/FetchPickAndPlaceProMP-v0").unwrapped
    m = u.model
    x0 = np.array([1.0, 0.5, 0.6])
    w = np.zeros(20)
    w[4] = 1.0  # last basis of x
    w[15:] = 2.0  # gripper
    des = m.desired(w, x0)
    basis = m.promp.position_basis  # zero start: phi_i(z_t) - phi_i(0)
    assert des.shape == (50, 4)
    np.testing.assert_allclose(des[:, 0] - x0[0], 0.1 * basis[:, 4], atol=1e-12)  # 0.1 m per unit weight
    np.testing.assert_allclose(des[:, 3], 2.0 * basis.sum(axis=1))  # gripper: 1 action per unit
    np.testing.assert_allclose(des[:, 1:3], np.broadcast_to(x0[1:], (50, 2)))
    np.testing.assert_allclose(des[-10:], np.repeat(des[-1:], 10, 0))  # held after the 1.6 s phase
    assert abs(des[0, 0] - x0[0]) < 0.1 * abs(basis[-1, 4]) / 10  # starts at x0 (phase 0.025 at t = dt)
    a = m.action(m.env, np.r_[m.env.data.xpos[m._body] + [1.0, -0.01, 0.0], 5.0])
    np.testing.assert_allclose(a, [1.0, -0.2, 0.0, 1.0])  # 5 cm per step at most; gripper clipped


def test_fixed_variant_is_deterministic_and_rows_independent():
    u = gym.make("pszoo/FetchPushProMP-v0").unwrapped
    w = np.random.default_rng(0).normal(size=(3, 15))
    a = u.evaluate(w, seeds=[1, 2, 3])
    b = u.evaluate(w[[2, 0]], seeds=[9, 8])
    np.testing.assert_array_equal(a["return"][[2, 0]], b["return"])
    other = gym.make("pszoo/FetchPushProMP-v0", task_seed=5).unwrapped
    assert not np.allclose(other.evaluate(w[:1], seeds=[1])["return"], a["return"][:1])


def test_random_goal_variant_is_contextual_and_consistent():
    env = gym.make("pszoo/FetchPushRandomGoalProMP-v0")
    u = env.unwrapped
    obs, info = env.reset(seed=4)
    assert obs.shape == (5,) and env.observation_space.contains(obs)
    seed = info["episode_seed"]
    out = u.evaluate(np.zeros((1, 15)), seeds=[seed], return_trajectories=True)
    np.testing.assert_array_equal(out["context"][0], obs)
    np.testing.assert_array_equal(u.context_observation([seed])[0], obs)
    _, r, term, _, step_info = env.step(np.zeros(15))
    assert term and r == out["return"][0] and step_info["episode_seed"] == seed
    ctx = u.context_observation([1, 2, 3, 4])
    assert len({tuple(c) for c in ctx}) == 4  # goals differ between episodes
    reach = gym.make("pszoo/FetchReachRandomGoalProMP-v0")
    assert reach.reset(seed=0)[0].shape == (3,)


@pytest.mark.parametrize(
    "params, error, match",
    [
        (np.zeros((2, 14)), ValueError, r"shape \(K, 15\)"),
        (np.zeros(15), ValueError, r"shape \(K, 15\)"),
        (np.full((1, 15), np.nan), ValueError, r"finite.*index \[0, 0\]"),
        (np.array([[0.0] * 14 + [np.inf]]), ValueError, r"index \[0, 14\]"),
        (np.array([["a"] * 15]), ValueError, "dtype"),
    ],
)
def test_bad_params_are_refused_with_the_item(params, error, match):
    u = gym.make("pszoo/FetchSlideProMP-v0").unwrapped
    with pytest.raises(error, match=match):
        u.evaluate(params)


def test_bad_constructor_arguments():
    from episodic_envs.task_space import FetchTaskSpaceModel

    with pytest.raises(ValueError, match="reset_seed"):
        FetchTaskSpaceModel("FetchReach-v4", gripper=False, reset_seed=-1)
    with pytest.raises(ValueError, match="blocked"):
        FetchTaskSpaceModel("FetchPush-v4", gripper=True)
    with pytest.raises(ValueError, match="duration_steps"):
        FetchTaskSpaceModel("FetchReach-v4", gripper=False, duration_steps=51)
    with pytest.raises(ValueError, match="weight_scale"):
        FetchTaskSpaceModel("FetchReach-v4", gripper=False, weight_scale=float("nan"))
    with pytest.raises(ValueError, match="render_mode"):
        FetchTaskSpaceModel("FetchReach-v4", gripper=False, env_kwargs={"render_mode": "rgb_array"})
    u = gym.make("pszoo/FetchReachProMP-v0").unwrapped
    with pytest.raises(ValueError, match=r"path must have shape \(50, 3\)"):
        u.model.fit_weights(np.zeros((10, 3)), np.zeros(3))


def test_bring_your_own_wrapper_equals_the_registered_task():
    from episodic_envs.task_space import TaskSpaceProMPWrapper

    own = TaskSpaceProMPWrapper("FetchPush-v4", gripper=False, reset_seed=0, env_kwargs={"reward_type": "dense"})
    reg = gym.make("pszoo/FetchPushProMP-v0").unwrapped
    w = np.random.default_rng(1).normal(size=(2, 15))
    np.testing.assert_array_equal(own.evaluate(w, seeds=0)["return"], reg.evaluate(w, seeds=0)["return"])
    assert own.model.env.reward_type == "dense"


# ------------------------------------------------------------------ step envs (SB3 + HER)
def test_step_envs_are_gymnasium_robotics_own():
    env = gym.make("pszoo/FetchPush-v0")
    from gymnasium_robotics.envs.fetch.push import MujocoFetchPushEnv

    assert isinstance(env.unwrapped, MujocoFetchPushEnv) and type(env.unwrapped).__name__ == "FetchPushEnv"
    assert env.spec.max_episode_steps == 50
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    for _ in range(50):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert trunc and r in (-1.0, 0.0) and "is_success" in info
    dense = gym.make("pszoo/FetchReach-v0", reward_type="dense")
    dense.reset(seed=0)
    assert dense.step(np.zeros(4))[1] < 0
    with pytest.raises(ValueError, match="unknown Fetch task 'Lift'"):
        from episodic_envs.tasks.fetch import fetch_step_env

        fetch_step_env("Lift")


def test_sb3_sac_with_her_replay_buffer_trains_on_fetch_reach():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import HerReplayBuffer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny networks: more threads only contend on a loaded machine
    try:
        _her_run(HerReplayBuffer)
    finally:
        torch.set_num_threads(threads)


def _her_run(her_class: type) -> None:
    learner = registry.make_learner(
        "sb3_sac", seed=0, preset="sb3", replay_buffer_class="HerReplayBuffer",
        replay_buffer_kwargs={"n_sampled_goal": 2, "goal_selection_strategy": "future"},
        learning_starts=100, batch_size=32, buffer_size=1000, net_arch=[32, 32], report_every=50,
    )  # fmt: skip
    reports = []
    learner.learn(gym.make("pszoo/FetchReach-v0"), 150, lambda r: reports.append(dict(r)) or True)
    assert isinstance(learner.model.replay_buffer, her_class)
    assert reports and reports[-1]["steps"] == 150
    obs, _ = gym.make("pszoo/FetchReach-v0").reset(seed=0)
    assert learner.predict(obs).shape == (4,)
    with pytest.raises(ValueError, match="replay_buffer_class must be one of"):
        registry.make_learner("sb3_sac", seed=0, replay_buffer_class="Her").learn(
            gym.make("pszoo/FetchReach-v0"), 10, lambda r: True
        )


def test_kept_reset_state_is_gymnasium_robotics_reset_and_follows_the_seed():
    """The fixed variant copies its first reset back for later episodes: that state is the env's own
    reset (every field an episode reads), and a changed reset seed is reset afresh, not copied."""
    u = gym.make("pszoo/FetchPushProMP-v0").unwrapped
    m = u.model
    w = np.random.default_rng(3).normal(size=(2, 15))
    first = u.evaluate(w, seeds=[0, 1])
    m.env.reset(seed=7)  # leave the env elsewhere: the next episode must not start from here
    m._reset_episode(m.env, np.random.default_rng(0))
    fresh = gym.make("FetchPush-v4").unwrapped
    fresh.reset(seed=0)
    for name in ("qpos", "qvel", "qacc_warmstart", "xpos", "xquat", "site_xpos", "mocap_pos", "mocap_quat", "time"):
        assert np.array_equal(getattr(m.env.data, name), getattr(fresh.data, name)), name
    assert np.array_equal(m.env.goal, fresh.goal)
    assert np.array_equal(u.evaluate(w, seeds=[0, 1])["return"], first["return"])
    m.reset_seed = 5
    other = gym.make("pszoo/FetchPushProMP-v0", task_seed=5).unwrapped
    assert np.array_equal(u.evaluate(w, seeds=[0, 1])["return"], other.evaluate(w, seeds=[0, 1])["return"])
    assert not np.array_equal(first["return"], other.evaluate(w, seeds=[0, 1])["return"])
