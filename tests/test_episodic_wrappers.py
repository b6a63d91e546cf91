"""The generic ProMP wrapper on Gymnasium's Reacher-v5 (kept small: MuJoCo episodes are slow)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from system_deps import require_gl, require_module

import registry  # noqa: F401
from episodic_envs.wrappers import ProMPWrapper, make_reacher_promp

require_module("mujoco", "mujoco")


def test_reacher_promp_tracks_and_reports() -> None:
    env = gym.make("pszoo/ReacherProMP-v0")
    base = env.unwrapped
    assert base.param_dim == 10 and base.model.joint_names == ["joint0", "joint1"]
    params = np.zeros((2, 10))
    params[1, 9] = 0.6  # joint1 bends (last basis; constant weights would cancel with the zero start)
    out = base.evaluate(params, seeds=0, return_trajectories=True)
    assert out["pos"].shape == (2, 50, 2) and np.all(out["length"] == 50)
    assert np.all(out["final_distance"] >= 0) and np.all(np.isfinite(out["return"]))
    wanted = out["des_pos"][1, -1, 1] - out["des_pos"][1, 0, 1]
    assert wanted > 0.3 and abs(out["pos"][1, -1, 1] - out["des_pos"][1, -1, 1]) < 0.15 * wanted  # PD follows
    np.testing.assert_allclose(out["des_pos"][0], np.broadcast_to(out["des_pos"][0, 0], (50, 2)))


def test_wrapper_rejects_bad_configuration() -> None:
    with pytest.raises(TypeError, match="n_basiss"):
        make_reacher_promp(n_basiss=3)
    with pytest.raises(ValueError, match="unknown joint"):
        ProMPWrapper("Reacher-v5", joints=["elbow"])
    with pytest.raises(ValueError, match="controller"):
        ProMPWrapper("Reacher-v5", controller="impedance")
    with pytest.raises(ValueError, match="MuJoCo"):
        ProMPWrapper("CartPole-v1")


def test_reacher_render_frames() -> None:
    require_gl()
    env = make_reacher_promp(env_kwargs=dict(width=64, height=64))
    frames = env.render_frames(np.zeros(10), seed=0, every=25)
    env.close()
    assert len(frames) == 3 and frames[0].shape == (64, 64, 3) and frames[0].dtype == np.uint8
