"""SB3 learners in the runner (algos/sb3_learners.py): every learner on a step twin and on a swarm
task, seeded reproducibility, time-limit bootstrapping through the swarm façade, masks outside
VecNormalize, the Table B.2 preset, bad input and divergence."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from system_deps import require_module

require_module("sb3_contrib", "sb3")
torch = require_module("torch", "torch")

import registry  # noqa: E402
from algos.sb3_learners import MaskedVecNormalize  # noqa: E402
from benchmarks.runner.protocols import run_learner, run_swarm_learner  # noqa: E402

TWIN = "pszoo/HoleReacher-v0"
TWIN_KW = dict(reward="dense", noisy=False)
SWARM = "pszoo/RendezvousGlobal-v0"
SWARM_KW = dict(n_agents=3, max_steps=10)
#: budgets small enough for CI: on-policy 2 rollouts, off-policy 2 reports with a few updates
TINY = {
    "sb3_ppo": dict(n_steps=128, batch_size=64, n_epochs=1),
    "sb3c_trpo": dict(n_steps=128, batch_size=64, n_critic_updates=1),
    "sb3_sac": dict(learning_starts=100, batch_size=32, report_every=128),
    "sb3_td3": dict(learning_starts=100, batch_size=32, report_every=128),
}
SWARM_TINY = {
    "sb3_ppo": dict(num_envs=2, horizon=10, batch_size=30, n_epochs=1),
    "sb3c_trpo": dict(num_envs=2, horizon=10, n_critic_updates=1),
    "sb3_sac": dict(num_envs=2, learning_starts=20, batch_size=16, report_every=10),
    "sb3_td3": dict(num_envs=2, learning_starts=20, batch_size=16, report_every=10),
}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _twin_rows(name: str, seed: int = 0, budget: int = 256, **hyper) -> tuple[str, list[dict]]:
    rows: list[dict] = []
    learner = registry.make_learner(name, seed=seed + 1, **{**TINY[name], **hyper})
    reason = run_learner(
        lambda: registry.make(TWIN, **TWIN_KW), learner, seed=seed, budget=budget, eval_every=1, eval_episodes=1,
        log=rows.append,
    )  # fmt: skip
    return reason, rows


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TINY))
def test_learner_on_the_step_twin(name):
    reason, rows = _twin_rows(name)
    assert reason == "budget"
    assert len(rows) == 2 and rows[-1]["evaluations"] >= 256
    assert all(math.isfinite(r["mean_return"]) for r in rows)  # the deterministic policy, every row
    assert rows[-1]["mean_success"] in (0.0, 1.0) and rows[-1]["mean_collision"] in (0.0, 1.0)
    assert rows[-1]["extra"]["agent_transitions"] == rows[-1]["evaluations"]


@pytest.mark.parametrize("name", sorted(SWARM_TINY))
def test_learner_on_a_swarm_task(name):
    rows: list[dict] = []
    learner = registry.make_learner(name, seed=3, **SWARM_TINY[name])
    reason = run_swarm_learner(SWARM, SWARM_KW, learner, seed=0, budget=40, eval_every=1, eval_episodes=2,
                               log=rows.append)  # fmt: skip
    assert reason == "budget" and rows[-1]["evaluations"] >= 40
    # env steps are copy steps: SB3 counted N agent transitions per copy step
    assert rows[-1]["extra"]["agent_transitions"] == 3 * rows[-1]["evaluations"]
    ended = [r for r in rows if r["sample_return"] is not None]
    assert ended and all(r["extra"]["episode_length"] == 10 for r in ended)
    assert math.isfinite(rows[-1]["mean_return"]) and rows[-1]["extra"]["mean_length"] == 10


@pytest.mark.slow
def test_seeded_runs_are_reproducible():
    def strip(rows):
        return [{k: v for k, v in r.items() if k not in ("wall_time", "opt_time")} for r in rows]

    a, b = _twin_rows("sb3_ppo", seed=4)[1], _twin_rows("sb3_ppo", seed=4)[1]
    c = _twin_rows("sb3_ppo", seed=5)[1]
    assert strip(a) == strip(b)
    assert strip(a) != strip(c)


def test_swarm_timeouts_bootstrap_from_the_terminal_observation():
    """A constructed episode: 3 steps, truncated at the 3rd. SB3's buffer must hold r + gamma V(s_T)
    there, where s_T is the façade's ``terminal_observation`` (not the reset observation)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    kw = dict(n_agents=3, max_steps=3, obs_model="concat")
    venv = registry.make_sb3_vec(SWARM, num_envs=1, **kw)  # PPO(seed=0) seeds its first reset with 0
    model = PPO("MlpPolicy", venv, n_steps=3, batch_size=9, seed=0, device="cpu", gamma=0.9)
    model._setup_learn(total_timesteps=9, callback=None)

    class Nop(BaseCallback):
        def _on_step(self) -> bool:
            return True

    cb = Nop()
    cb.init_callback(model)
    model.collect_rollouts(venv, cb, model.rollout_buffer, n_rollout_steps=3)
    buf = model.rollout_buffer
    # replay the same clipped actions on a twin façade: raw rewards and the terminal observation
    twin = registry.make_sb3_vec(SWARM, num_envs=1, seed=0, **kw)
    twin.reset()
    actions = np.clip(buf.actions, -1.0, 1.0)
    raw = []
    for t in range(3):
        _, rew, dones, infos = twin.step(actions[t])
        raw.append(rew)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    term = np.stack([i["terminal_observation"] for i in infos])
    with torch.no_grad():
        v_term = model.policy.predict_values(torch.as_tensor(term)).numpy().ravel()
    np.testing.assert_allclose(buf.rewards[:2], np.stack(raw[:2]), rtol=1e-6)
    np.testing.assert_allclose(buf.rewards[2], raw[2] + 0.9 * v_term, rtol=1e-5)
    assert not np.allclose(v_term, 0.0)  # the bootstrap term is really there


def test_facade_infos_only_on_done_steps_with_the_monitor_episode():
    venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, n_agents=2, max_steps=3)
    venv.reset()
    for t in range(3):
        _, rew, dones, infos = venv.step(np.zeros((4, 2)))
        if t < 2:
            assert not dones.any() and all(i == {} for i in infos)
    assert dones.all()
    assert all({"terminal_observation", "TimeLimit.truncated", "episode"} <= set(i) for i in infos)
    assert all(i["episode"]["l"] == 3 for i in infos)


def test_masks_are_not_normalised():
    # set model: the mask keys stay out of VecNormalize
    learner = registry.make_learner("sb3_ppo", seed=0, **SWARM_TINY["sb3_ppo"])
    run_swarm_learner(SWARM, SWARM_KW, learner, seed=0, budget=20, eval_every=1, eval_episodes=1, log=lambda r: None)
    assert learner.vec_norm is not None and "mask" not in learner.vec_norm.norm_obs_keys
    assert "neighbors" in learner.vec_norm.norm_obs_keys
    # concat model: the mask columns pass through unchanged, the others are normalised
    venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, obs_model="concat", **SWARM_KW)
    cols = venv.mask_columns
    assert cols.size == SWARM_KW["n_agents"] - 1
    np.testing.assert_array_equal(venv.reset()[:, cols], 1.0)  # global observations: all neighbours valid
    norm = MaskedVecNormalize(venv, cols)
    norm.reset()
    for _ in range(5):
        obs, *_ = norm.step(np.random.default_rng(0).uniform(-1, 1, (6, 2)))
    raw = norm.get_original_obs()
    np.testing.assert_array_equal(obs[:, cols], raw[:, cols])
    other = np.setdiff1d(np.arange(raw.shape[1]), cols)
    assert not np.allclose(obs[:, other], raw[:, other])


def test_thesis_preset_is_table_b2():
    learner = registry.make_learner("sb3_ppo", seed=0)
    env = registry.make(TWIN, **TWIN_KW)
    venv, n = learner._wrap(env)
    learner._build(venv, n)
    m = learner.model
    assert (m.n_steps, m.batch_size, m.n_epochs, m.learning_rate, m.gamma, m.gae_lambda) == (
        16000, 512, 10, 3e-4, 0.99, 0.95,
    )  # fmt: skip
    assert m.clip_range(1.0) == 0.2 and m.clip_range_vf(1.0) == 0.2
    assert isinstance(m.get_env(), MaskedVecNormalize) and m.get_env().norm_reward
    assert m.policy.net_arch == dict(pi=[256, 256], vf=[256, 256]) and m.policy.activation_fn is torch.nn.Tanh
    np.testing.assert_allclose(torch.exp(m.policy.log_std).detach().numpy(), 0.6, rtol=1e-6)
    for name, warm_up in (("sb3_sac", 10_000), ("sb3_td3", 25_000)):
        learner = registry.make_learner(name, seed=0)
        venv, n = learner._wrap(registry.make(TWIN, **TWIN_KW))
        learner._build(venv, n)
        m = learner.model
        assert (m.learning_starts, m.batch_size, m.buffer_size, m.tau, m.gamma) == (warm_up, 256, 1_000_000, 5e-3, 0.99)
        q_hidden = [x.out_features for x in m.policy.critic.q_networks[0] if isinstance(x, torch.nn.Linear)][:-1]
        assert m.policy.actor.net_arch == [256, 256] and q_hidden == [256, 256]
        assert m.policy.actor.activation_fn is torch.nn.ReLU
    sac = registry.make_learner("sb3_sac", seed=0)
    venv, n = sac._wrap(registry.make(TWIN, **TWIN_KW))
    sac._build(venv, n)
    obs = torch.as_tensor(venv.reset())
    _, log_std, _ = sac.model.policy.actor.get_action_dist_params(obs)
    np.testing.assert_allclose(log_std.exp().detach().numpy(), 1.0)  # initial std 1.0 in every state
    td3 = registry.make_learner("sb3_td3", seed=0)
    venv, n = td3._wrap(registry.make(TWIN, **TWIN_KW))
    td3._build(venv, n)
    np.testing.assert_allclose(td3.model.action_noise._sigma, 0.1)


def test_bad_input_names_the_problem():
    with pytest.raises(KeyError, match="sb3_ppo"):
        registry.make_learner("sb3_ppx")
    with pytest.raises(TypeError, match="n_stepz"):
        registry.make_learner("sb3_ppo", n_stepz=3)
    with pytest.raises(ValueError, match="preset"):
        registry.make_learner("sb3_sac", preset="paper")
    with pytest.raises(ValueError, match="init_std"):
        registry.make_learner("sb3_td3", init_std=-1.0)

    class Unbounded(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        action_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)

    with pytest.raises(ValueError, match="finite"):
        registry.make_learner("sb3_sac").check_env(Unbounded())
    registry.make_learner("sb3_ppo").check_env(Unbounded())  # PPO samples unbounded Gaussians: fine

    class Degenerate(Unbounded):  # a zero-width action dimension
        action_space = gym.spaces.Box(np.array([0.0, -1.0], np.float32), np.array([0.0, 1.0], np.float32))

    with pytest.raises(ValueError, match="low < high"):
        registry.make_learner("sb3_ppo").check_env(Degenerate())

    class Discrete(Unbounded):
        action_space = gym.spaces.Discrete(3)

    with pytest.raises(TypeError, match="Box action"):
        registry.make_learner("sb3_td3").check_env(Discrete())


def test_config_check_rejects_a_learner_on_the_wrong_task_kind():
    from benchmarks.runner.config import ConfigError, check_buildable, parse_config

    raw = {"name": "x", "seeds": 1, "budget": 10, "tasks": {"twin": {"id": TWIN}}, "algorithms": {"trpo": {}}}
    with pytest.raises(ConfigError, match="trpo"):
        check_buildable(parse_config(raw))
    raw["algorithms"] = {"sb3_sac": {}}
    check_buildable(parse_config(raw))  # SB3 learners take the step twins
    raw["tasks"] = {"rdv": {"id": SWARM, "kwargs": SWARM_KW}}
    check_buildable(parse_config(raw))  # ... and swarm tasks


class NaNAfter(gym.Wrapper):
    """Rewards turn NaN after ``after`` steps: the update then writes NaN into the policy."""

    def __init__(self, env: gym.Env, after: int) -> None:
        super().__init__(env)
        self.after, self.t = after, 0

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.t += 1
        return obs, (float("nan") if self.t > self.after else r), term, trunc, info


def test_divergence_ends_the_run_with_a_reason():
    rows: list[dict] = []
    learner = registry.make_learner("sb3_ppo", seed=0, normalize=False, **TINY["sb3_ppo"])
    reason = run_learner(
        lambda: NaNAfter(registry.make(TWIN, **TWIN_KW), after=150), learner, seed=0, budget=1024, eval_every=1,
        eval_episodes=1, log=rows.append,
    )  # fmt: skip
    assert reason.startswith("diverged") and learner.stop_reason == reason
    assert rows and rows[-1]["evaluations"] < 1024  # stopped early, rows kept
