"""SB3 adapter: same-step autoreset with terminal observations, and a short PPO run."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from registry import make_sb3_vec  # noqa: E402


def test_same_step_autoreset_and_terminal_observation():
    venv = make_sb3_vec("pszoo/PursuitGlobal-v0", num_envs=2, seed=0, n_agents=3, max_steps=4, obs_model="rbf")
    obs = venv.reset()
    assert obs.shape == (6, 67)
    for _ in range(4):
        obs, rew, dones, infos = venv.step(np.zeros((6, 2)))
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert not np.array_equal(infos[0]["terminal_observation"], obs[0])  # obs is the reset observation
    assert np.all(venv.task.t == 0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((5, 2)))


def test_ppo_learns_without_glue():
    from stable_baselines3 import PPO

    venv = make_sb3_vec("pszoo/RendezvousGlobal-v0", num_envs=1, seed=0, n_agents=4, obs_model="concat")
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 2)
