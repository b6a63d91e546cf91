"""sb3-contrib TRPO cross-check (algos/sb3.py): the extractor is the zoo's set embedding, masked rows
do nothing, the SB3 policy equals a SwarmPolicy with the same weights, and a short run on a tiny
rendezvous goes through with time limits bootstrapped from ``terminal_observation``."""

from __future__ import annotations

import numpy as np
import pytest
from system_deps import require_module

require_module("sb3_contrib", "sb3")
torch = require_module("torch", "torch")

from algos.policies import SetEmbedding, make_policy, obs_to_torch  # noqa: E402
from algos.sb3 import SetEmbeddingExtractor, load_swarm_policy_, make_sb3_trpo  # noqa: E402
from registry import make_sb3_vec  # noqa: E402

TINY = dict(n_agents=4, max_steps=16, feature_set="extended")


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """SB3 leaves torch's thread count alone; on a busy 2-core machine several threads on these tiny
    batches are 20x slower than one (algos.trpo sets 1 thread itself)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _venv(num_envs: int = 2, seed: int = 0, **kw):
    return make_sb3_vec("pszoo/RendezvousGlobal-v0", num_envs=num_envs, seed=seed, **{**TINY, **kw})


def _torch_obs(obs: dict) -> dict:
    return {k: torch.as_tensor(v) for k, v in obs.items()}


def test_extractor_is_the_set_embedding():
    venv = _venv()
    ext = SetEmbeddingExtractor(venv.observation_space, features=64, seed=3)
    ref = SetEmbedding(venv.observation_space["neighbors"].shape[-1], 64)
    ref.load_state_dict(ext.embed.state_dict())
    obs = _torch_obs(venv.reset())
    out = ext(obs)
    assert ext.features_dim == 64 + venv.observation_space["local"].shape[-1] == out.shape[-1]
    expect = torch.cat([ref(obs["neighbors"], obs["mask"]), obs["local"]], dim=-1)
    torch.testing.assert_close(out, expect, rtol=0, atol=0)


def test_masked_rows_have_no_effect():
    venv = _venv()
    ext = SetEmbeddingExtractor(venv.observation_space, seed=0)
    obs = _torch_obs(venv.reset())
    obs["mask"][:, 1:] = 0.0  # only the first neighbour counts
    junk = {**obs, "neighbors": obs["neighbors"].clone()}
    junk["neighbors"][:, 1:] = torch.randn(junk["neighbors"][:, 1:].shape) * 100
    torch.testing.assert_close(ext(obs), ext(junk), rtol=0, atol=0)
    only = {**obs, "neighbors": obs["neighbors"][:, :1], "mask": obs["mask"][:, :1]}
    torch.testing.assert_close(ext(obs), ext(only), rtol=1e-6, atol=1e-6)


def test_rejects_flat_observations():
    venv = make_sb3_vec("pszoo/RendezvousGlobal-v0", num_envs=1, n_agents=4, obs_model="concat")
    with pytest.raises(ValueError, match="set"):
        SetEmbeddingExtractor(venv.observation_space)


def test_sb3_policy_matches_swarm_policy():
    venv = _venv()
    model = make_sb3_trpo(venv, horizon=16, seed=0)
    ours = make_policy("nn_mean", venv.observation_space, venv.action_space, seed=5)
    with torch.no_grad():
        ours.log_std.fill_(-0.3)
    load_swarm_policy_(model.policy, ours)
    obs = venv.reset()
    x, _ = obs_to_torch(obs, ours.layout)
    t, _ = model.policy.obs_to_tensor(obs)
    with torch.no_grad():
        dist = model.policy.get_distribution(t).distribution
        torch.testing.assert_close(dist.mean, ours.mean(x))
        torch.testing.assert_close(dist.stddev, ours.log_std.exp().expand_as(dist.stddev))
        torch.testing.assert_close(model.policy.predict_values(t)[:, 0], ours.value(x))


def test_settings_follow_the_thesis():
    venv = _venv(num_envs=3)
    m = make_sb3_trpo(venv, horizon=32, seed=0)
    assert (m.n_steps, m.batch_size, m.n_critic_updates, m.cg_max_steps) == (32, 64 * 3, 5, 10)
    assert (m.gae_lambda, m.gamma, m.target_kl, m.line_search_shrinking_factor) == (0.98, 0.99, 0.01, 0.5)
    assert not m.policy.share_features_extractor
    assert float(m.policy.log_std.detach().abs().max()) == 0.0
    # normc: every output unit's weights have norm 1 (0.01 for the action mean), biases zero
    torch.testing.assert_close(m.policy.action_net.weight.detach().norm(dim=1), torch.full((2,), 0.01))
    embed = m.policy.pi_features_extractor.embed
    torch.testing.assert_close(embed.weight.detach().norm(dim=0), torch.ones(64))  # stored (in, out)
    assert float(embed.bias.detach().abs().max()) == 0.0
    assert float(m.policy.value_net.bias.detach().abs().max()) == 0.0


def test_short_run_bootstraps_time_limits():
    from stable_baselines3.common.callbacks import BaseCallback

    class Record(BaseCallback):
        def __init__(self):
            super().__init__()
            self.steps = []

        def _on_step(self) -> bool:  # before SB3 adds gamma V(terminal_observation) in place
            self.steps.append((self.locals["rewards"].copy(), self.locals["dones"].copy(), self.locals["infos"]))
            return True

    venv = _venv(num_envs=2)
    model = make_sb3_trpo(venv, horizon=16, seed=0)
    rec = Record()
    total, callback = model._setup_learn(16 * venv.num_envs, rec)
    callback.on_training_start(locals(), globals())
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=model.n_steps)
    rew, dones, infos = rec.steps[-1]  # step 16 = the time limit of every copy
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    term = infos[0]["terminal_observation"]
    assert set(term) == set(venv.observation_space.spaces)
    assert term["neighbors"].shape == venv.observation_space["neighbors"].shape
    with torch.no_grad():
        v = np.array([float(model.policy.predict_values(model.policy.obs_to_tensor(i["terminal_observation"])[0])[0])
                      for i in infos])
    np.testing.assert_allclose(model.rollout_buffer.rewards[-1], rew + model.gamma * v, rtol=1e-5, atol=1e-6)
    assert not any(d.any() for _, d, _ in rec.steps[:-1])
    # and a few hundred more steps of training (3 rollouts x 8 agents x 16 steps)
    model.learn(3 * 16 * venv.num_envs, reset_num_timesteps=False)
    assert model.num_timesteps >= 4 * 16 * venv.num_envs
    assert np.isfinite(model.policy.log_std.detach().numpy()).all()
