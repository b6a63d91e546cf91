"""The lean SB3 / torchrl swarm paths (issue 11's speed work) compute what the stock ones do:
the fused extractor pass and :class:`SwarmActorCriticPolicy` vs SB3's ``MultiInputPolicy`` with the
same weights, :class:`SwarmVecNormalize` vs ``VecNormalize``, the lean rollouts' episode infos, and
``SwarmTorchRLEnv`` stepping with torchrl's post-step completion skipped vs with it run."""

from __future__ import annotations

import numpy as np
import pytest
from system_deps import require_module
from vec_steps import assert_trains_alike, step_alike

require_module("sb3_contrib", "sb3")
torch = require_module("torch", "torch")

import registry  # noqa: E402
from algos.sb3 import SetEmbeddingExtractor, SwarmActorCriticPolicy, SwarmPPO, fused_set_features  # noqa: E402
from algos.sb3_learners import SwarmVecNormalize  # noqa: E402

SWARM = "pszoo/RendezvousGlobal-v0"
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _obs(num_envs: int = 3, seed: int = 0, **kw) -> tuple[object, dict[str, torch.Tensor]]:
    venv = registry.make_sb3_vec(SWARM, num_envs=num_envs, seed=seed, n_agents=5, **kw)
    obs = venv.reset()
    for _ in range(3):
        obs, *_ = venv.step(np.random.default_rng(seed).uniform(-1, 1, (venv.num_envs, 2)))
    return venv, {k: torch.as_tensor(v) for k, v in obs.items()}


@pytest.mark.parametrize("kw", [{}, {"n_agents": 6, "max_steps": 20}])
def test_fused_set_features_equal_the_extractors(kw):
    venv, obs = _obs()
    obs["mask"][0, :2] = 0.0  # some invalid rows: they must not count
    exs = [SetEmbeddingExtractor(venv.observation_space, features=16, seed=s) for s in (0, 1)]
    with torch.no_grad():
        got = fused_set_features(exs, obs)
        want = [ex(obs) for ex in exs]
    for g, w in zip(got, want, strict=True):
        torch.testing.assert_close(g, w, rtol=1e-6, atol=1e-6)
    with torch.enable_grad():  # with autograd: the extractors' own path, differentiable
        out = fused_set_features(exs, obs)
        assert all(o.requires_grad for o in out)


def test_fused_set_features_reject_bad_rows():
    venv, obs = _obs()
    exs = [SetEmbeddingExtractor(venv.observation_space, features=8, seed=0)]
    obs["neighbors"] = obs["neighbors"][..., :2]
    with torch.no_grad(), pytest.raises(ValueError, match="neighbors"):
        fused_set_features(exs, obs)


def test_swarm_policy_matches_sb3_policy():
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    venv, obs = _obs()
    kw = dict(
        features_extractor_class=SetEmbeddingExtractor,
        features_extractor_kwargs=dict(features=16, seed=0),
        share_features_extractor=False,
        net_arch=dict(pi=[16], vf=[16]),
    )
    lr = lambda _: 1e-3  # noqa: E731
    ours = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lr, **kw)
    stock = MultiInputActorCriticPolicy(venv.observation_space, venv.action_space, lr, **kw)
    stock.load_state_dict(ours.state_dict())
    with torch.no_grad():
        torch.manual_seed(3)
        a1, v1, lp1 = ours(obs)
        torch.manual_seed(3)
        a2, v2, lp2 = stock(obs)
        torch.testing.assert_close(ours.predict_values(obs), stock.predict_values(obs))
    for x, y in ((a1, a2), (v1, v2), (lp1, lp2)):
        torch.testing.assert_close(x, y, rtol=1e-6, atol=1e-6)
    actions = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (obs["mask"].shape[0], 2)), dtype=torch.float32)
    v1, lp1, e1 = ours.evaluate_actions(obs, actions)  # training pass: SB3's, with gradients
    v2, lp2, e2 = stock.evaluate_actions(obs, actions)
    assert v1.requires_grad and lp1.requires_grad
    for x, y in ((v1, v2), (lp1, lp2), (e1, e2)):
        torch.testing.assert_close(x, y)


@pytest.mark.parametrize("obs_model", ["set", "concat"])
def test_swarm_vec_normalize_matches_vec_normalize(obs_model):
    from stable_baselines3.common.vec_env import VecNormalize

    from algos.sb3_learners import MaskedVecNormalize

    def make():
        return registry.make_sb3_vec(SWARM, num_envs=2, seed=4, n_agents=4, max_steps=5, obs_model=obs_model)

    a, b = make(), make()
    if obs_model == "set":
        keys = [k for k in a.observation_space.spaces if k not in a.mask_keys]
        lean, stock = SwarmVecNormalize(a, norm_obs_keys=keys), VecNormalize(b, norm_obs_keys=keys)
    else:
        lean, stock = SwarmVecNormalize(a, a.mask_columns), MaskedVecNormalize(b, b.mask_columns)
    lean.reset(), stock.reset()
    steps = list(step_alike(lean, stock, 12, rtol=1e-5, atol=1e-5))  # past two episode ends (max_steps 5)
    o1 = steps[-1][2]
    rms1 = lean.obs_rms if obs_model == "concat" else lean.obs_rms["neighbors"]
    rms2 = stock.obs_rms if obs_model == "concat" else stock.obs_rms["neighbors"]
    np.testing.assert_allclose(rms1.mean, rms2.mean, rtol=1e-6, atol=1e-8)  # SB3 sums float32 in float32
    np.testing.assert_allclose(rms1.var, rms2.var, rtol=1e-6, atol=1e-9)
    if obs_model == "set":  # masks untouched and not copied
        raw = lean.get_original_obs()
        assert lean.normalize_obs(raw)["mask"] is raw["mask"]
    else:
        np.testing.assert_array_equal(o1[:, a.mask_columns], lean.get_original_obs()[:, a.mask_columns])


def test_lean_rollouts_find_the_same_episodes():
    from stable_baselines3 import PPO

    def model(cls):
        venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, n_agents=3, max_steps=4)
        return cls("MultiInputPolicy", venv, n_steps=10, batch_size=30, n_epochs=1, seed=0, device="cpu")

    lean = model(SwarmPPO).learn(60)  # SB3 seeds the global generators at construction: build, then learn
    stock = model(PPO).learn(60)
    assert len(lean.ep_info_buffer) == len(stock.ep_info_buffer) > 0
    assert list(lean.ep_info_buffer) == list(stock.ep_info_buffer)
    for p, q in zip(lean.policy.parameters(), stock.policy.parameters(), strict=True):
        torch.testing.assert_close(p, q)  # the same algorithm: identical updates


def test_the_learner_uses_the_lean_classes():
    learner = registry.make_learner("sb3_ppo", seed=0, num_envs=2, horizon=8, batch_size=16, n_epochs=1)
    env = registry.make_vec(SWARM, num_envs=2, seed=0, n_agents=3)
    venv, n = learner._wrap(env)
    learner._build(venv, n)
    assert isinstance(learner.model, SwarmPPO)
    assert isinstance(learner.model.policy, SwarmActorCriticPolicy)
    assert isinstance(learner.model.get_env(), SwarmVecNormalize)


def test_torchrl_step_without_the_completion_pass_equals_it():
    require_module("torchrl", "torchrl")
    fast = registry.make_torchrl(SWARM, num_envs=3, seed=1, n_agents=4, max_steps=6)
    full = registry.make_torchrl(SWARM, num_envs=3, seed=1, n_agents=4, max_steps=6)
    full.run_type_checks = True  # torchrl's completion and type checks run
    td_f, td_s = fast.reset(), full.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(8):  # past a time limit: partial resets
        action = torch.rand((3, 4, 2), generator=gen) * 2 - 1
        td_f.set(("agents", "action"), action)
        td_s.set(("agents", "action"), action.clone())
        out_f, td_f = fast.step_and_maybe_reset(td_f)
        out_s, td_s = full.step_and_maybe_reset(td_s)
        assert set(out_f.keys(True, True)) == set(out_s.keys(True, True))
        for key in out_s.keys(True, True):
            a, b = out_f.get(key), out_s.get(key)
            assert a.shape == b.shape and a.dtype == b.dtype, key
            torch.testing.assert_close(a, b, rtol=0, atol=0)


def _rollout(cls, policy, policy_kwargs=None):
    """One ``collect_rollouts`` of a PPO of class ``cls`` on a small façade with two time-limit ends."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Nop(BaseCallback):
        def _on_step(self) -> bool:
            return True

    venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, n_agents=3, max_steps=4)
    model = cls(policy, venv, n_steps=10, batch_size=30, seed=0, device="cpu", policy_kwargs=policy_kwargs)
    model._setup_learn(total_timesteps=10**6, callback=None)
    cb = Nop()
    cb.init_callback(model)
    assert model.collect_rollouts(model.env, cb, model.rollout_buffer, n_rollout_steps=10)
    return model


def test_lean_rollout_loop_fills_the_buffer_as_sb3():
    """The lean loop (one batched value pass for the time-limit bootstraps, one copy per buffer
    entry) vs SB3's loop: the same buffer, advantages and returns over two time-limit ends."""
    from stable_baselines3 import PPO

    lean, stock = _rollout(SwarmPPO, "MultiInputPolicy"), _rollout(PPO, "MultiInputPolicy")
    a, b = lean.rollout_buffer, stock.rollout_buffer
    assert a.full and b.full and lean.num_timesteps == stock.num_timesteps == 10 * 6
    starts = np.flatnonzero(b.episode_starts.all(axis=1))
    assert starts.tolist() == [0, 4, 8] and b.episode_starts.sum() == 3 * 6  # two time-limit ends inside
    for key in b.observations:
        np.testing.assert_array_equal(a.observations[key], b.observations[key], err_msg=key)
    for name in ("actions", "episode_starts", "log_probs"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("rewards", "values", "advantages", "returns"):  # the bootstraps: one batched pass
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-6, atol=1e-6, err_msg=name)


def _set_policy_kwargs(**kw):
    return dict(
        features_extractor_class=SetEmbeddingExtractor,
        features_extractor_kwargs=dict(features=16, seed=0),
        share_features_extractor=False,
        net_arch=dict(pi=[16, 16], vf=[16]),
        **kw,
    )


@pytest.mark.parametrize("activation", ["relu", "tanh"])
def test_set_actor_critic_is_the_policy_forward(activation):
    """The compiled kernel's function, run eagerly: the modules' means, values and log-probabilities
    (the same noise draw as SB3's Normal.rsample)."""
    from algos.sb3 import set_actor_critic_sample

    venv, obs = _obs()
    obs["mask"][0, :2] = 0.0
    act = torch.nn.ReLU if activation == "relu" else torch.nn.Tanh
    pol = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 1e-3,
                                 **_set_policy_kwargs(activation_fn=act))  # fmt: skip
    with torch.no_grad():
        pol.log_std.fill_(-0.3)
        for det in (False, True):
            torch.manual_seed(7)
            want = pol(obs, deterministic=det)
            torch.manual_seed(7)
            B = obs["mask"].shape[0]
            noise = torch.zeros(B, 2) if det else torch.empty(B, 2).normal_()
            got = set_actor_critic_sample(pol.log_std, noise, *pol._kernel_weights(), obs["neighbors"], obs["mask"],
                                          obs["local"])  # fmt: skip
            for g, w in zip(got, want, strict=True):
                torch.testing.assert_close(g, w, rtol=1e-5, atol=1e-6)


def test_compiled_rollout_pass_equals_the_eager_one():
    from system_deps import require_cxx

    require_cxx()
    venv, obs = _obs()
    obs["mask"][1, :3] = 0.0
    kw = _set_policy_kwargs()
    eager = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 1e-3, **kw)
    comp = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 1e-3, **kw)
    comp.load_state_dict(eager.state_dict())
    B = obs["mask"].shape[0]
    comp.compile_rollouts(B)
    with torch.inference_mode():  # as the lean rollouts run it
        for det in (False, True):
            torch.manual_seed(3)
            want = eager(obs, deterministic=det)
            torch.manual_seed(3)
            got = comp(obs, deterministic=det)
            assert comp.compiled_batch == B  # no eager fallback happened
            for g, w in zip(got, want, strict=True):
                assert g.shape == w.shape
                torch.testing.assert_close(g, w, rtol=1e-5, atol=1e-5)  # float32, other summation order
        half = {k: v[: B // 2] for k, v in obs.items()}  # another batch size: the eager pass, exactly
        torch.manual_seed(3)
        want = eager(half)
        torch.manual_seed(3)
        for g, w in zip(comp(half), want, strict=True):
            torch.testing.assert_close(g, w, rtol=0, atol=0)
    v1, lp1, _ = comp.evaluate_actions(obs, want[0].new_zeros(B, 2))  # training: SB3's autograd pass
    assert v1.requires_grad and lp1.requires_grad


def test_compile_rollouts_rejects_what_it_cannot_compute():
    venv, _ = _obs()
    lr = lambda _: 1e-3  # noqa: E731
    shared = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lr,
                                    features_extractor_class=SetEmbeddingExtractor)  # fmt: skip
    with pytest.raises(ValueError, match="share their features extractor"):
        shared.compile_rollouts(6)
    maxpool = SwarmActorCriticPolicy(
        venv.observation_space, venv.action_space, lr,
        **{**_set_policy_kwargs(), "features_extractor_kwargs": dict(features=8, pooling="max")},
    )  # fmt: skip
    with pytest.raises(ValueError, match="mean pooling"):
        maxpool.compile_rollouts(6)
    ok = SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lr, **_set_policy_kwargs())
    with pytest.raises(ValueError, match="positive int"):
        ok.compile_rollouts(0)
    with pytest.raises(ValueError, match="compile must be one of False, True"):
        registry.make_learner("sb3_ppo", seed=0, compile="yes")
    learner = registry.make_learner("sb3_ppo", seed=0, num_envs=2, horizon=8, compile=True)
    env = registry.make_vec(SWARM, num_envs=2, seed=0, n_agents=3, obs_model="concat")
    venv, n = learner._wrap(env)
    with pytest.raises(ValueError, match="compile=True needs"):
        learner._build(venv, n)


@pytest.mark.slow
def test_compiled_learner_trains_as_the_eager_one():
    """``compile=True`` through the runner's path (learn: rollouts with the compiled pass, SB3's
    autograd updates): the same rows as the eager learner up to float32 summation order."""
    from system_deps import require_cxx

    from benchmarks.runner.protocols import run_swarm_learner

    require_cxx()

    def rows(**hyper):
        out: list[dict] = []
        learner = registry.make_learner("sb3_ppo", seed=2, num_envs=2, horizon=10, batch_size=30, n_epochs=2, **hyper)
        reason = run_swarm_learner(SWARM, {"n_agents": 3, "max_steps": 10}, learner, seed=0, budget=40, eval_every=1,
                                   eval_episodes=1, log=out.append)  # fmt: skip
        assert reason == "budget"
        assert (learner.model.policy.compiled_batch == 6) is bool(hyper)  # no silent eager fallback
        return out, learner

    assert_trains_alike(rows(), rows(compile=True), tol=1e-4)
