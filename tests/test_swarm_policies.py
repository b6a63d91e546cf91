"""Swarm policies: pooling maths, mask neutrality, permutation invariance, any swarm size, bad input,
checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import registry
from algos.policies import POLICY_KINDS, SetEmbedding, make_policy, obs_to_torch
from algos.policies.checkpoint import CheckpointError, load_checkpoint, save_checkpoint

POOL = ["mean", "softmax", "max"]


def _set(seed: int, B: int, K: int, F: int, p_valid: float = 0.6):
    g = torch.Generator().manual_seed(seed)
    rows = torch.randn(B, K, F, generator=g)
    mask = (torch.rand(B, K, generator=g) < p_valid).float()
    return rows, mask


@pytest.mark.parametrize("pooling", POOL)
def test_pooling_matches_its_formula(pooling):
    emb = SetEmbedding(4, 16, pooling, alpha=1.0, generator=torch.Generator().manual_seed(0))
    rows, mask = _set(1, 32, 7, 4)
    out = emb(rows, mask)
    for b in range(rows.shape[0]):
        h = torch.relu(rows[b][mask[b] > 0] @ emb.weight + emb.bias)
        if h.shape[0] == 0:
            want = torch.zeros(16)
        elif pooling == "mean":
            want = h.mean(0)
        elif pooling == "max":
            want = h.max(0).values
        else:
            w = torch.exp(h)
            want = (w * h).sum(0) / w.sum(0)
        torch.testing.assert_close(out[b], want, rtol=1e-5, atol=1e-6)


def test_softmax_with_zero_temperature_is_the_mean():
    g = torch.Generator().manual_seed(0)
    mean = SetEmbedding(3, 8, "mean", generator=g)
    soft = SetEmbedding(3, 8, "softmax", alpha=0.0)
    soft.load_state_dict(mean.state_dict())
    rows, mask = _set(2, 16, 5, 3)
    torch.testing.assert_close(soft(rows, mask), mean(rows, mask), rtol=1e-5, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), pooling=st.sampled_from(POOL), K=st.integers(1, 9), scale=st.floats(0.1, 1e3))
def test_masked_rows_have_exactly_zero_effect(seed, pooling, K, scale):
    emb = SetEmbedding(3, 8, pooling, generator=torch.Generator().manual_seed(seed))
    rows, mask = _set(seed, 6, K, 3)
    other = rows.clone()
    junk = torch.randn(rows.shape, generator=torch.Generator().manual_seed(seed + 1)) * scale
    other[mask == 0] = junk[mask == 0]
    assert torch.equal(emb(rows, mask), emb(other, mask))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), pooling=st.sampled_from(POOL), K=st.integers(1, 12))
def test_output_is_invariant_to_permuting_neighbours(seed, pooling, K):
    emb = SetEmbedding(3, 8, pooling, generator=torch.Generator().manual_seed(seed))
    rows, mask = _set(seed, 5, K, 3)
    perm = torch.randperm(K, generator=torch.Generator().manual_seed(seed + 7))
    torch.testing.assert_close(emb(rows[:, perm], mask[:, perm]), emb(rows, mask), rtol=1e-5, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), pooling=st.sampled_from(POOL), extra=st.integers(1, 30))
def test_more_padding_rows_do_not_change_the_output(seed, pooling, extra):
    """A set padded for N' agents gives the output of the set padded for N (any swarm size)."""
    emb = SetEmbedding(3, 8, pooling, generator=torch.Generator().manual_seed(seed))
    rows, mask = _set(seed, 5, 4, 3)
    big = torch.cat([rows, torch.zeros(5, extra, 3)], dim=1)
    bmask = torch.cat([mask, torch.zeros(5, extra)], dim=1)
    torch.testing.assert_close(emb(big, bmask), emb(rows, mask), rtol=1e-6, atol=1e-7)


def test_an_agent_that_sees_nobody_gets_zeros():
    for pooling in POOL:
        emb = SetEmbedding(3, 8, pooling)
        out = emb(torch.randn(2, 4, 3), torch.zeros(2, 4))
        assert torch.equal(out, torch.zeros(2, 8))


def _venv(task="pszoo/RendezvousGlobal-v0", **kw):
    return registry.make_vec(task, num_envs=2, seed=0, **kw)


def _policy_for(venv, kind, seed=0):
    local = venv.task.obs_model.local.size if venv.task.obs_model.model != "set" else None
    return make_policy(kind, venv.single_observation_space, venv.single_action_space, local_dim=local, seed=seed)


@pytest.mark.parametrize(
    "kind,task,kw",
    [
        ("nn_mean", "pszoo/RendezvousGlobal-v0", {"feature_set": "extended"}),
        ("nn_softmax", "pszoo/RendezvousGlobal-v0", {}),
        ("nn_max", "pszoo/PursuitGlobal-v0", {"feature_set": "extended"}),
        ("nn_mean_2x", "pszoo/PursuitMulti-v0", {"feature_set": "extended", "n_agents": 8}),
        ("mlp", "pszoo/RendezvousGlobal-v0", {"obs_model": "hist2d"}),
        ("mlp", "pszoo/RendezvousGlobal-v0", {"obs_model": "rbf"}),
        ("mlp", "pszoo/PursuitGlobal-v0", {"obs_model": "concat", "feature_set": "extended"}),
        ("mlp", "pszoo/RendezvousGlobal-v0", {"obs_model": "moments", "feature_set": "extended"}),
    ],
)
def test_every_kind_acts_on_its_observation_model(kind, task, kw):
    venv = _venv(task, **kw)
    obs, _ = venv.reset(seed=0)
    pol = _policy_for(venv, kind)
    a = pol.act(obs)
    assert a.shape == (2, venv.n_agents, 2) and np.isfinite(a).all()
    x, _ = obs_to_torch(obs, pol.layout)
    assert pol.value(x).shape == (2 * venv.n_agents,)
    # actor and critic are separate copies: no shared parameters
    assert not {id(p) for p in pol.actor.parameters()} & {id(p) for p in pol.critic.parameters()}


def test_embedding_policy_built_for_n_agents_runs_for_any_swarm_size():
    pol = _policy_for(_venv(feature_set="extended"), "nn_mean")
    for n in (3, 20, 57):
        venv = _venv(feature_set="extended", n_agents=n)
        obs, _ = venv.reset(seed=1)
        assert pol.act(obs).shape == (2, n, 2)


def test_two_set_policy_reads_the_evader_set():
    venv = _venv("pszoo/PursuitMulti-v0", feature_set="extended", n_agents=8)
    obs, _ = venv.reset(seed=0)
    pol = _policy_for(venv, "nn_mean_2x")
    obs2 = {k: v.copy() for k, v in obs.items()}
    obs2["evaders"] = obs2["evaders"][..., ::-1, :].copy()  # permuting evaders changes nothing
    obs2["evader_mask"] = obs2["evader_mask"][..., ::-1].copy()
    np.testing.assert_allclose(pol.act(obs2), pol.act(obs), atol=1e-6)
    obs3 = {k: v.copy() for k, v in obs.items()}
    obs3["evaders"][..., 0] = 0.0  # moving the evaders does change the value
    x, _ = obs_to_torch(obs, pol.layout)
    x3, _ = obs_to_torch(obs3, pol.layout)
    assert not torch.allclose(pol.value(x), pol.value(x3))


@pytest.mark.parametrize(
    "kind,kw,match",
    [
        ("nn_mean", {"obs_model": "hist2d"}, "reads the 'set' observation model"),
        ("mlp", {}, "reads a flat Box"),
        ("nn_mean_2x", {}, "needs an evader set"),
        ("bogus", {}, "unknown policy kind 'bogus'"),
    ],
)
def test_a_policy_that_cannot_read_the_observation_raises(kind, kw, match):
    venv = _venv(**kw)
    with pytest.raises(ValueError, match=match):
        make_policy(kind, venv.single_observation_space, venv.single_action_space, local_dim=3)


def test_single_embedding_on_the_two_set_task_raises():
    venv = _venv("pszoo/PursuitMulti-v0", n_agents=8)
    with pytest.raises(ValueError, match="use 'nn_mean_2x'"):
        make_policy("nn_mean", venv.single_observation_space, venv.single_action_space)


def test_mlp_needs_the_local_size_and_concat_is_size_specific():
    venv = _venv(obs_model="concat")
    with pytest.raises(ValueError, match="needs local_dim"):
        make_policy("mlp", venv.single_observation_space, venv.single_action_space)
    pol = _policy_for(venv, "mlp")
    other = _venv(obs_model="concat", n_agents=5)
    obs, _ = other.reset(seed=0)
    with pytest.raises(ValueError, match="depends on the swarm size"):
        pol.act(obs)


def test_policy_kinds_table_is_complete():
    assert set(POLICY_KINDS) == {"nn_mean", "nn_softmax", "nn_max", "nn_mean_2x", "mlp", "history"}


def test_same_seed_same_weights_and_small_initial_actions():
    venv = _venv(feature_set="extended")
    a, b = _policy_for(venv, "nn_mean", seed=3), _policy_for(venv, "nn_mean", seed=3)
    for (ka, va), (_, vb) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(va, vb), ka
    obs, _ = venv.reset(seed=0)
    assert np.abs(a.act(obs)).max() < 0.1  # action-mean layer initialised with gain 0.01
    assert torch.equal(a.log_std, torch.zeros(2))


# ------------------------------------------------------------------ checkpoints
def test_checkpoint_round_trip_gives_identical_actions(tmp_path):
    venv = _venv(feature_set="extended")
    pol = _policy_for(venv, "nn_softmax", seed=5)
    path = save_checkpoint(tmp_path / "p.pt", pol, task_id="pszoo/RendezvousGlobal-v0",
                           obs_settings=_settings(venv))
    obs, _ = venv.reset(seed=4)
    loaded = registry.load_policy(path, venv)
    assert loaded.kind == "nn_softmax"
    assert np.array_equal(loaded.act(obs), pol.act(obs))


def _settings(venv):
    from algos.policies.checkpoint import observation_settings

    return observation_settings(venv.task)


def test_checkpoint_for_another_observation_setting_or_task_raises(tmp_path):
    venv = _venv(feature_set="extended")
    path = save_checkpoint(tmp_path / "p.pt", _policy_for(venv, "nn_mean"), task_id="pszoo/RendezvousGlobal-v0",
                           obs_settings=_settings(venv))
    with pytest.raises(CheckpointError, match="feature_set: trained 'extended', got 'basic'"):
        registry.load_policy(path, "pszoo/RendezvousGlobal-v0")
    with pytest.raises(CheckpointError, match="task_class"):
        registry.load_policy(path, _venv("pszoo/PursuitGlobal-v0", feature_set="extended"))


def test_corrupt_or_foreign_checkpoint_raises(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(bad)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(CheckpointError, match="not a pszoo-swarm-policy checkpoint"):
        load_checkpoint(foreign)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    venv = _venv()
    good = save_checkpoint(tmp_path / "g.pt", _policy_for(venv, "nn_mean"))
    truncated = tmp_path / "trunc.pt"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(truncated)


@pytest.mark.parametrize("pooling", POOL)
def test_inference_path_equals_the_differentiable_path(pooling):
    emb = SetEmbedding(4, 16, pooling, generator=torch.Generator().manual_seed(0))
    rows, mask = _set(3, 40, 9, 4)
    with torch.no_grad():
        fast = emb(rows, mask)
    torch.testing.assert_close(fast, emb(rows, mask), rtol=1e-5, atol=1e-6)


def test_first_order_mean_embedding_has_the_autograd_gradient_and_refuses_a_second():
    g = torch.Generator().manual_seed(1)
    plain = SetEmbedding(5, 8, "mean", generator=g).double()
    fused = SetEmbedding(5, 8, "mean", first_order=True).double()
    fused.load_state_dict(plain.state_dict())
    rows, mask = _set(4, 30, 7, 5)
    rows = rows.double()
    target = torch.randn(30, 8, generator=g, dtype=torch.float64)
    grads = []
    for emb in (plain, fused):
        out = emb(rows, mask)
        loss = ((out - target) ** 2).sum()
        grads.append(torch.autograd.grad(loss, [emb.weight, emb.bias]))
        torch.testing.assert_close(out, plain(rows, mask), rtol=1e-12, atol=1e-12)
    for a, b in zip(*grads):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
    out = fused(rows, mask).sum()
    (gw,) = torch.autograd.grad(out, [fused.weight], create_graph=True)
    with pytest.raises(RuntimeError):
        torch.autograd.grad(gw.sum(), [fused.weight])
