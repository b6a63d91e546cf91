"""The history policy of thesis 3.3.3 (algos.policies.history) on the chapter-3 tasks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import registry
from algos.policies import make_policy
from algos.policies.checkpoint import observation_settings, save_checkpoint
from algos.policies.history import RECORD_HIDDEN, HistoryPolicy


def _policy(venv, seed=0):
    return make_policy(
        "history", venv.single_observation_space, venv.single_action_space,
        local_dim=venv.task.obs_model.local.size, seed=seed,
    )  # fmt: skip


@pytest.mark.parametrize("eta", [2, 4, 8])
def test_history_policy_layers_follow_the_thesis(eta):
    venv = registry.make_vec("pszoo/Edge-v0", num_envs=2, history=eta, obs_model="1D")
    pol = _policy(venv)
    assert isinstance(pol, HistoryPolicy) and pol.actor.eta == eta
    record = venv.task.obs_model.local.size
    assert pol.actor.l1.weight.shape == (RECORD_HIDDEN[0], record)
    assert pol.actor.l2.weight.shape == (RECORD_HIDDEN[1], RECORD_HIDDEN[0])
    assert pol.actor.out.weight.shape == (2, RECORD_HIDDEN[1] * eta)
    obs, _ = venv.reset(seed=0)
    assert pol.act(obs).shape == (2, 10, 2)


def test_records_share_weights_and_keep_their_order():
    venv = registry.make_vec("pszoo/Edge-v0", num_envs=1, history=2)
    pol = _policy(venv, seed=1)
    with torch.no_grad():
        pol.actor.out.weight.normal_()  # the zero-ish output init would hide differences
    obs, _ = venv.reset(seed=0)
    x = torch.as_tensor(obs.reshape(10, -1))
    r = x.shape[1] // 2
    h = torch.relu(pol.actor.l2(torch.relu(pol.actor.l1(x.reshape(10, 2, r)))))
    np.testing.assert_allclose(pol.mean(x).detach(), pol.actor.out(h.reshape(10, -1)).detach(), rtol=1e-6)
    swapped = torch.cat([x[:, r:], x[:, :r]], dim=1)
    assert not torch.allclose(pol.mean(x), pol.mean(swapped))  # the newest record is not the oldest


def test_history_checkpoint_round_trip(tmp_path):
    venv = registry.make_vec("pszoo/Link-v0", num_envs=2)
    pol = _policy(venv, seed=3)
    settings = observation_settings(venv.task)
    path = save_checkpoint(tmp_path / "h.pt", pol, task_id="pszoo/Link-v0", obs_settings=settings)
    obs, _ = venv.reset(seed=1)
    loaded = registry.load_policy(path, venv)
    assert loaded.kind == "history"
    np.testing.assert_array_equal(loaded.act(obs), pol.act(obs))


def test_history_policy_rejects_layouts_it_cannot_split():
    venv = registry.make_vec("pszoo/Edge-v0", num_envs=1)
    with pytest.raises(ValueError, match="eta records"):
        make_policy("history", venv.single_observation_space, venv.single_action_space, local_dim=5)


def test_trpo_runs_with_the_history_policy():
    from algos.trpo import TRPO

    venv = registry.make_vec("pszoo/Edge-v0", num_envs=2, n_agents=4, max_steps=20)
    rows = []
    TRPO(seed=0, policy="history", num_envs=2, horizon=20, sub_agents=None).learn(venv, 2 * 20 * 2, rows.append)
    assert len(rows) == 2 and all(np.isfinite(r["episode_returns"]).all() for r in rows)


@pytest.mark.parametrize("name", ["fig3_4a_edge_history", "fig3_4b_edge_obs", "fig3_4c_link"])
def test_fig3_4_configs_build_and_run_shrunk(name, tmp_path):
    from dataclasses import replace
    from pathlib import Path

    from benchmarks.runner.config import check_buildable, load_config
    from benchmarks.runner.grid import expand
    from benchmarks.runner.trial import execute_trial, trial_payload

    exp = load_config(Path(__file__).resolve().parents[1] / "benchmarks" / "configs" / f"{name}.yaml")
    check_buildable(exp)
    specs = expand(exp)
    assert "REDUCED" in exp.description and all(s.hyper["policy"] == "history" for s in specs)
    spec = next(s for s in specs if s.seed == 0)  # one representation, shrunk: 4 robots, 8-step episodes
    small = replace(
        spec, budget=16, eval_episodes=2, task_kwargs={**spec.task_kwargs, "n_agents": 4, "max_steps": 8},
        hyper={**spec.hyper, "num_envs": 2, "horizon": 8},
    )  # fmt: skip
    result = execute_trial(trial_payload(small, tmp_path / "db.sqlite"))
    assert result["status"] == "done", result["error"]
    assert result["iterations"][-1]["mean_return"] is not None
