"""SB3 adapter: same-step autoreset with terminal observations, and a short PPO run."""

from __future__ import annotations

import numpy as np
import pytest
from system_deps import require_module

require_module("stable_baselines3", "sb3")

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


def _team_return(model, venv, seeds=(100, 101)) -> float:
    """Mean over fixed start seeds of the deterministic policy's summed mean agent reward."""
    out = []
    for s in seeds:
        venv.seed(s)
        obs, total = venv.reset(), 0.0
        for _ in range(venv.task.max_steps):
            action, _ = model.predict(obs, deterministic=True)
            obs, rew, dones, _ = venv.step(action)
            total += float(rew.mean())
            if dones.all():
                break
        out.append(total)
    return float(np.mean(out))


@pytest.mark.slow
def test_ppo_learns_without_glue():
    # budget: 16 384 agent steps (2 copies x 4 agents, 16 PPO iterations of 1 024), ~40 s on one core.
    # Measured on seeds 0-3: the deterministic return on two fixed starts goes from -22.3 to -14.2 /
    # -10.4 / -12.7 / -14.7; asserted (seed 0) is at least 20 % of the way up, and the actions' shape.
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = make_sb3_vec(
        "pszoo/RendezvousGlobal-v0", num_envs=2, seed=0, n_agents=4, obs_model="concat", dynamics="single", max_steps=50
    )
    model = PPO(
        "MlpPolicy", venv, n_steps=128, batch_size=128, n_epochs=10, learning_rate=1e-3, seed=0, device="cpu"
    )
    before = _team_return(model, venv)
    model.learn(total_timesteps=16_384)
    after = _team_return(model, venv)
    assert after > before + 0.2 * abs(before), (before, after)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (8, 2)
