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


def _evaluate(model, venv, seeds=(100, 101)) -> tuple[float, float]:
    """Deterministic policy on fixed starts: the mean summed agent reward, and the agents' mean pairwise
    distance before the last step, read from the core's state (independent of the adapter's rewards)."""
    returns, spreads = [], []
    for s in seeds:
        venv.seed(s)
        obs, total = venv.reset(), 0.0
        for t in range(venv.task.max_steps):
            if t == venv.task.max_steps - 1:  # the last step autoresets: measure before it
                pos = venv.task.pos
                n = pos.shape[1]
                d = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
                spreads.append(float(d.sum(axis=(1, 2)).mean() / (n * (n - 1))))
            action, _ = model.predict(obs, deterministic=True)
            obs, rew, dones, _ = venv.step(action)
            total += float(rew.mean())
            if dones.all():
                break
        returns.append(total)
    return float(np.mean(returns)), float(np.mean(spreads))


@pytest.mark.slow
def test_ppo_learns_without_glue():
    # budget: 16 384 agent steps (2 copies x 4 agents, 16 PPO iterations of 1 024), ~45 s on an idle core.
    # Measured: the return on two fixed starts goes from -22.3 to -14.2 (seed 0; seeds 1-3: -10.4, -12.7,
    # -14.7) and, on seed 0, the agents' mean distance before the last step from 44.6 to 17.7 (read from
    # the core's state, so a reward bug in the adapter cannot fake it). Asserted (seed 0): the return at
    # least 20 % of the way up, the distance at least 30 % down, and the actions' shape.
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = make_sb3_vec(
        "pszoo/RendezvousGlobal-v0", num_envs=2, seed=0, n_agents=4, obs_model="concat", dynamics="single", max_steps=50
    )
    model = PPO(
        "MlpPolicy", venv, n_steps=128, batch_size=128, n_epochs=10, learning_rate=1e-3, seed=0, device="cpu"
    )
    before, spread_before = _evaluate(model, venv)
    model.learn(total_timesteps=16_384)
    after, spread_after = _evaluate(model, venv)
    assert after > before + 0.2 * abs(before), (before, after)
    assert spread_after < 0.7 * spread_before, (spread_before, spread_after)  # the agents really gather
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (8, 2)
