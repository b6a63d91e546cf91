"""The native SB3 rollout path (``compile="native"``, issue 11's speed work): the C++ actor-critic
kernel (:mod:`algos.sb3_native`) and the C++ VecNormalize statistics compute what the eager modules
and :class:`~algos.sb3_learners.SwarmVecNormalize` compute, always with the current weights, and a
learner with it trains as the eager one."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from system_deps import require_cxx, require_module
from vec_steps import assert_trains_alike, step_alike

require_module("sb3_contrib", "sb3")
torch = require_module("torch", "torch")

import registry  # noqa: E402
from algos import native  # noqa: E402
from algos.sb3 import SetEmbeddingExtractor, SwarmActorCriticPolicy, SwarmPPO  # noqa: E402
from algos.sb3_learners import SwarmVecNormalize  # noqa: E402

SWARM = "pszoo/RendezvousGlobal-v0"
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module", autouse=True)
def _cxx():
    require_cxx()


def _obs(num_envs: int = 3, n_agents: int = 5, seed: int = 0, **kw) -> tuple[object, dict[str, torch.Tensor]]:
    venv = registry.make_sb3_vec(SWARM, num_envs=num_envs, seed=seed, n_agents=n_agents, **kw)
    obs = venv.reset()
    rng = np.random.default_rng(seed)
    for _ in range(3):
        obs, *_ = venv.step(rng.uniform(-1, 1, (venv.num_envs, 2)))
    out = {k: torch.as_tensor(v) for k, v in obs.items()}
    out["neighbors"] = out["neighbors"] * 2.5  # normalised-looking rows (beyond [-1, 1])
    return venv, out


def _policy_kwargs(activation=torch.nn.ReLU, pi=(16,), vf=(16,), features=16, seed=0):
    return dict(
        features_extractor_class=SetEmbeddingExtractor,
        features_extractor_kwargs=dict(features=features, seed=seed),
        share_features_extractor=False,
        net_arch=dict(pi=list(pi), vf=list(vf)),
        activation_fn=activation,
    )


def _policy(venv, activation=torch.nn.ReLU, pi=(16,), vf=(16,), features=16, seed=0):
    kw = _policy_kwargs(activation, pi, vf, features, seed)
    return SwarmActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 1e-3, **kw)


def _pair(venv, **kw):
    eager = _policy(venv, **kw)
    nat = _policy(venv, **kw)
    nat.load_state_dict(eager.state_dict())
    with torch.no_grad():
        for p in (eager, nat):
            p.log_std.copy_(torch.tensor([-0.3, 0.2]))
    nat.native_rollouts()
    return eager, nat


def _assert_same_pass(eager, nat, obs, det):
    torch.manual_seed(11)
    want = eager(obs, deterministic=det)
    torch.manual_seed(11)
    got = nat(obs, deterministic=det)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape and g.dtype == w.dtype
        torch.testing.assert_close(g, w, rtol=1e-5, atol=1e-5)  # float32, other summation order
    assert torch.randn(1).item() == pytest.approx(_after_draw(11, obs["mask"].shape[0], det))  # same stream used


def _after_draw(seed: int, batch: int, det: bool) -> float:
    torch.manual_seed(seed)
    if not det:
        torch.empty(batch, 2).normal_()
    return torch.randn(1).item()


@pytest.mark.parametrize(
    "activation, pi, vf, features, feature_set",
    [(torch.nn.ReLU, (16,), (16,), 16, "basic"), (torch.nn.Tanh, (24, 40), (8,), 20, "basic"),
     (torch.nn.ReLU, (), (33,), 9, "basic"), (torch.nn.Tanh, (16,), (16,), 16, "extended")],
)  # fmt: skip
def test_native_pass_equals_the_eager_one(activation, pi, vf, features, feature_set):
    """Actions, values and log-probabilities (sampled: the same noise draw; deterministic: the mean),
    ``predict_values`` and ``_predict``, for several batch sizes incl. odd ones and masked rows; 3 and
    7 (``extended``) pair features."""
    venv, obs = _obs(num_envs=3, n_agents=7, feature_set=feature_set)  # B = 21
    obs["mask"][1, :3] = 0.0
    obs["mask"][4] = 0.0  # no valid neighbour: the mean embedding is 0
    eager, nat = _pair(venv, activation=activation, pi=pi, vf=vf, features=features)
    with torch.inference_mode():  # as the lean rollouts run it
        for batch in (21, 13, 6, 1):
            part = {k: v[:batch] for k, v in obs.items()}
            for det in (False, True):
                _assert_same_pass(eager, nat, part, det)
            torch.testing.assert_close(nat.predict_values(part), eager.predict_values(part), rtol=1e-5, atol=1e-5)
            for det in (False, True):
                torch.manual_seed(5)
                want = eager._predict(part, deterministic=det)
                torch.manual_seed(5)
                torch.testing.assert_close(nat._predict(part, deterministic=det), want, rtol=1e-5, atol=1e-5)
    with torch.no_grad():  # no_grad (SB3's own rollouts and predict) too
        _assert_same_pass(eager, nat, obs, False)
        # a NaN input propagates to that agent's outputs as in SB3's stock policy (torch's ReLU / Tanh)
        # instead of being hidden (oneDNN's fused linear + ReLU of the eager lean pass maps NaN to 0)
        from stable_baselines3.common.policies import MultiInputActorCriticPolicy

        stock = MultiInputActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 1e-3,
                                            **_policy_kwargs(activation, pi, vf, features))  # fmt: skip
        stock.load_state_dict(eager.state_dict())
        bad = {k: v.clone() for k, v in obs.items()}
        bad["neighbors"][2, 1, 0] = float("nan")
        pi_f, vf_f = stock.extract_features(bad)
        want = (stock.action_net(stock.mlp_extractor.forward_actor(pi_f)),
                stock.value_net(stock.mlp_extractor.forward_critic(vf_f)))  # fmt: skip
        got = nat(bad, deterministic=True)[:2]
        for g, w in zip(got, want, strict=True):
            assert torch.equal(torch.isnan(g), torch.isnan(w)) and torch.isnan(g).any()
    actions = torch.zeros(21, 2)
    v1, lp1, _ = nat.evaluate_actions(obs, actions)  # training: SB3's autograd pass
    v2, lp2, _ = eager.evaluate_actions(obs, actions)
    assert v1.requires_grad and lp1.requires_grad
    torch.testing.assert_close(v1, v2, rtol=0, atol=0)


def test_native_pass_uses_the_weights_after_each_update():
    """The kernel reads the modules' weights at every call: after a PPO update (Adam's in-place
    steps), ``load_state_dict`` and sb3-contrib TRPO's ``param.data = ...`` alike."""
    venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, n_agents=4, max_steps=6)
    kw = dict(features_extractor_class=SetEmbeddingExtractor, features_extractor_kwargs=dict(features=8, seed=0),
              share_features_extractor=False, net_arch=dict(pi=[8], vf=[8]), activation_fn=torch.nn.Tanh)  # fmt: skip
    model = SwarmPPO(SwarmActorCriticPolicy, venv, n_steps=6, batch_size=24, n_epochs=2, seed=0, device="cpu",
                     policy_kwargs=kw)  # fmt: skip
    model.policy.native_rollouts()
    _, obs = _obs(num_envs=2, n_agents=4)
    eager = _policy(venv, activation=torch.nn.Tanh, pi=(8,), vf=(8,), features=8)

    def check() -> tuple[torch.Tensor, torch.Tensor]:
        eager.load_state_dict(model.policy.state_dict())
        with torch.inference_mode():
            _assert_same_pass(eager, model.policy, obs, True)
            return model.policy(obs, deterministic=True)[:2]

    before = check()
    model.learn(2 * 6 * 8)  # two rollouts (native) and two updates
    after = check()
    assert not torch.allclose(before[0], after[0]) and not torch.allclose(before[1], after[1])
    with torch.no_grad():
        for p in model.policy.parameters():
            p.data = p.data.clone() * 1.5  # a new tensor behind the same Parameter (sb3-contrib TRPO's line search)
    scaled = check()
    assert not torch.allclose(after[1], scaled[1])
    clone = pickle.loads(pickle.dumps(model.policy))  # picklable: the kernel is reloaded
    with torch.inference_mode():
        torch.testing.assert_close(clone(obs, deterministic=True)[1], scaled[1])


def test_native_rollouts_fill_the_buffer_as_the_eager_ones():
    """One lean rollout with the native pass vs with the eager one over two time-limit ends (the
    bootstraps' value passes native too): the same buffer up to float32 summation order."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Nop(BaseCallback):
        def _on_step(self) -> bool:
            return True

    def rollout(native_pass: bool):
        venv = registry.make_sb3_vec(SWARM, num_envs=2, seed=0, n_agents=3, max_steps=4)
        kw = dict(features_extractor_class=SetEmbeddingExtractor, features_extractor_kwargs=dict(features=8, seed=0),
                  share_features_extractor=False, net_arch=dict(pi=[8], vf=[8]))  # fmt: skip
        model = SwarmPPO(SwarmActorCriticPolicy, venv, n_steps=10, batch_size=30, seed=0, device="cpu",
                         policy_kwargs=kw)  # fmt: skip
        if native_pass:
            model.policy.native_rollouts()
        model._setup_learn(total_timesteps=10**6, callback=None)
        cb = Nop()
        cb.init_callback(model)
        assert model.collect_rollouts(model.env, cb, model.rollout_buffer, n_rollout_steps=10)
        return model.rollout_buffer

    a, b = rollout(True), rollout(False)
    assert b.episode_starts.sum() == 3 * 6  # two time-limit ends inside
    for key in b.observations:
        np.testing.assert_allclose(a.observations[key], b.observations[key], rtol=1e-5, atol=1e-5, err_msg=key)
    for name in ("actions", "log_probs", "rewards", "values", "advantages", "returns"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-5, atol=1e-5, err_msg=name)
    np.testing.assert_array_equal(a.episode_starts, b.episode_starts)


@pytest.mark.parametrize("obs_model", ["set", "concat"])
def test_native_vec_normalize_keeps_the_statistics(obs_model):
    """Native statistics and normalisation vs SwarmVecNormalize's numpy ones over two episode ends
    (statistics to float64 rounding, observations to one float32 ulp, rewards equal), vs SB3's
    VecNormalize as the numpy path is tested; mask columns / keys untouched; save and load work."""
    from stable_baselines3.common.vec_env import VecNormalize

    def make():
        return registry.make_sb3_vec(SWARM, num_envs=2, seed=4, n_agents=4, max_steps=5, obs_model=obs_model)

    envs = [make() for _ in range(3)]
    if obs_model == "set":
        keys = [k for k in envs[0].observation_space.spaces if k not in envs[0].mask_keys]
        nat, ref = (SwarmVecNormalize(e, norm_obs_keys=keys) for e in envs[:2])
        stock = VecNormalize(envs[2], norm_obs_keys=keys)
    else:
        nat, ref = (SwarmVecNormalize(e, e.mask_columns) for e in envs[:2])
        stock = None
    nat.use_native()
    nat.reset(), ref.reset()
    if stock is not None:
        stock.reset()
    for t, act, o1 in step_alike(nat, ref, 12, rtol=2e-7, atol=1e-6):
        if stock is not None:
            o3 = stock.step(act)[0]
            for k in o3:
                np.testing.assert_allclose(o1[k], o3[k], rtol=1e-5, atol=1e-5, err_msg=f"step {t} key {k}")
    rms_pairs = [(nat.ret_rms, ref.ret_rms)]
    if obs_model == "set":
        rms_pairs += [(nat.obs_rms[k], ref.obs_rms[k]) for k in keys]
    else:
        rms_pairs.append((nat.obs_rms, ref.obs_rms))
    for x, y in rms_pairs:
        assert x.count == y.count and np.shape(x.mean) == np.shape(y.mean)
        np.testing.assert_allclose(x.mean, y.mean, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(x.var, y.var, rtol=1e-12, atol=1e-14)
    if obs_model == "set":
        raw = nat.get_original_obs()
        assert nat.normalize_obs(raw)["mask"] is raw["mask"]
    else:
        np.testing.assert_array_equal(o1[:, envs[0].mask_columns], nat.get_original_obs()[:, envs[0].mask_columns])
    restored = pickle.loads(pickle.dumps(nat))  # what VecNormalize.save pickles: no kernel, numpy afterwards
    assert restored.native is None
    np.testing.assert_array_equal(restored.ret_rms.mean, nat.ret_rms.mean)


@pytest.mark.parametrize("name", ["sb3_ppo", "sb3c_trpo"])
def test_native_learner_trains_as_the_eager_one(name):
    """``compile="native"`` through the runner's path (native rollouts, and VecNormalize for PPO;
    SB3's autograd updates, TRPO's line search): the same rows as the eager learner (returns within
    1e-4) and parameters within 1e-4 after 4 updates (float32 summation order only)."""
    from benchmarks.runner.protocols import run_swarm_learner

    def rows(**hyper):
        out: list[dict] = []
        kw = dict(batch_size=30, n_epochs=2) if name == "sb3_ppo" else {}
        learner = registry.make_learner(name, seed=2, num_envs=2, horizon=10, **kw, **hyper)
        reason = run_swarm_learner(SWARM, {"n_agents": 3, "max_steps": 10}, learner, seed=0, budget=40, eval_every=1,
                                   eval_episodes=1, log=out.append)  # fmt: skip
        assert reason == "budget"
        assert (learner.model.policy.native is not None) is bool(hyper)
        if learner.vec_norm is not None:
            assert (learner.vec_norm.native is not None) is bool(hyper)
        return out, learner

    assert_trains_alike(rows(), rows(compile="native"), tol=1e-4)


def test_bad_values_and_unsupported_policies_are_named(monkeypatch, tmp_path):
    for bad in ("fast", 1, "Native"):
        with pytest.raises(ValueError, match=rf"compile must be one of False, True, 'inductor', 'native'.*got {bad!r}"):
            registry.make_learner("sb3_ppo", seed=0, compile=bad)
    learner = registry.make_learner("sb3_ppo", seed=0, num_envs=2, horizon=8, compile="native")
    env = registry.make_vec(SWARM, num_envs=2, seed=0, n_agents=3, obs_model="concat")
    venv, n = learner._wrap(env)
    with pytest.raises(ValueError, match="compile='native' needs an on-policy learner"):
        learner._build(venv, n)
    venv, _ = _obs()
    maxpool = _policy(venv, features=8)
    maxpool.pi_features_extractor.embed.pooling = "max"
    with pytest.raises(ValueError, match="no native rollout pass for this policy: .*mean pooling"):
        maxpool.native_rollouts()
    double = _policy(venv).double()
    with pytest.raises(ValueError, match="not float32"):
        double.native_rollouts()
    # without a C++ compiler: a clear error naming what is missing (no silent fallback)
    monkeypatch.setattr(native, "_LOADED", {})
    monkeypatch.setenv("PSZOO_NATIVE_CACHE", str(tmp_path))
    monkeypatch.delenv("CXX", raising=False)
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    learner = registry.make_learner("sb3_ppo", seed=0, num_envs=2, horizon=8, compile="native")
    venv, n = learner._wrap(registry.make_vec(SWARM, num_envs=2, seed=0, n_agents=3))
    with pytest.raises(native.NativeBuildError, match=r"no C\+\+ compiler found on PATH \(tried g\+\+"):
        learner._build(venv, n)


def test_shared_headers_are_on_the_include_path_and_in_the_build_key(monkeypatch, tmp_path):
    """Both native layers include algos/native/vec8.h: a source using it builds, and an edited header changes
    the build key (a stale library is never loaded after a header change)."""
    require_cxx()
    src = tmp_path / "src"
    src.mkdir()
    (src / "inc.h").write_text("inline int answer() { return 41; }\n")
    (src / "uses.cpp").write_text('#include "inc.h"\n#include "vec8.h"\nextern "C" int f() '
                                  "{ return answer() + pszoo_vec8::LANES / 8; }\n")  # fmt: skip
    monkeypatch.setattr(native, "SOURCE_DIR", src)
    monkeypatch.setattr(native, "_LOADED", {})
    monkeypatch.setenv("PSZOO_NATIVE_CACHE", str(tmp_path / "cache"))
    with pytest.raises(native.NativeBuildError, match="vec8.h"):  # the include path is SOURCE_DIR
        native.load("uses")
    (src / "vec8.h").write_text((Path(native.__file__).resolve().parent / "vec8.h").read_text())
    assert native.load("uses").f() == 42
    cxx = native.compiler()
    key = native._build_key(b"x", cxx)
    (src / "inc.h").write_text("inline int answer() { return 40; }\n")
    assert native._build_key(b"x", cxx) != key
