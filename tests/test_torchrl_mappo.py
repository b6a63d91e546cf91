"""torchrl MAPPO / IPPO as a resumable runner learner (algos/torchrl_mappo.py, issue 27): a cut and
resumed run ends bitwise as an uncut one (directly and through the runner), the trained actor's
weights-only checkpoint loads for evaluation, and bad states / checkpoints raise naming the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from system_deps import require_module

require_module("torchrl", "torchrl")

import registry  # noqa: E402
from algos.policies.checkpoint import CheckpointError  # noqa: E402
from algos.torchrl_mappo import MAPPOTrainer, TorchRLMAPPO, load_policy  # noqa: E402

PURSUIT_ID, PURSUIT = "pszoo/PursuitGlobal-v0", dict(n_agents=4, max_steps=6)
#: 2 copies x 8 steps = 16 env steps per iteration; 16 frames in minibatches of 6: the sampler's
#: permutation carries leftovers across epochs and iterations, so the buffer state matters
HYPER = dict(num_envs=2, horizon=8, minibatch=6, epochs=2)
BUDGET = 16 * 5


def _env(task_id: str = PURSUIT_ID, **kw: Any) -> Any:
    env = registry.make_vec(task_id, num_envs=2, **(kw or PURSUIT))
    env.reset(seed=11)
    return env


def _cut_and_resume(tmp_path: Path, make_env: Any, cut: int, algo: str = "mappo") -> tuple[Any, Any, list, list]:
    """(uncut learner, resumed learner, uncut rows, cut + resumed rows)."""
    uncut_rows: list[dict[str, Any]] = []
    uncut = TorchRLMAPPO(seed=3, algo=algo, **HYPER).learn(make_env(), BUDGET, lambda r: uncut_rows.append(dict(r)))
    rows: list[dict[str, Any]] = []
    path = tmp_path / "mappo.state.pt"
    first = TorchRLMAPPO(seed=3, algo=algo, **HYPER)
    first.learn(make_env(), BUDGET, lambda r: rows.append(dict(r)) or r["iteration"] < cut, state_path=path)
    assert first.iteration == cut
    del first  # the process that trained it is gone; a new one reads the file
    env = make_env()
    resumed = TorchRLMAPPO(seed=3, algo=algo, **HYPER)
    assert resumed.load_state(path, env) == {}
    assert resumed.iteration == cut and resumed.env_steps == 16 * cut
    resumed.learn(env, BUDGET - resumed.env_steps, lambda r: rows.append(dict(r)))
    return uncut, resumed, uncut_rows, rows


def _same_state(a: TorchRLMAPPO, b: TorchRLMAPPO) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    la, lb = sa["trainer"]["loss"], sb["trainer"]["loss"]
    oa, ob = sa["trainer"]["optim"]["state"], sb["trainer"]["optim"]["state"]
    return (
        la.keys() == lb.keys()
        and all(torch.equal(la[k], lb[k]) for k in la)  # actor and critic
        and all(torch.equal(oa[i][k], ob[i][k]) for i in oa for k in oa[i])  # Adam's moments and steps
        and torch.equal(sa["torch_rng"], sb["torch_rng"])
        and all(torch.equal(x, y) for x, y in zip(a.actor.state_dict().values(), b.actor.state_dict().values()))
    )


@pytest.mark.parametrize(("algo", "cut"), [("mappo", 2), ("ippo", 3)])
def test_a_cut_and_resumed_run_ends_bitwise_as_an_uncut_one(tmp_path: Path, algo: str, cut: int) -> None:
    """Pursuit's captures end episodes mid-batch, 6-step limits truncate: the episodes left running
    at the cut (env snapshot + the collector's carrier + running returns) go on bitwise."""
    uncut, resumed, uncut_rows, rows = _cut_and_resume(tmp_path, _env, cut, algo)
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5]
    assert rows == uncut_rows  # returns, lengths and losses of every iteration
    assert any(r["episode_returns"] for r in rows)
    assert _same_state(uncut, resumed)


def test_a_resumed_mamujoco_run_ends_bitwise_as_an_uncut_one(tmp_path: Path) -> None:
    """The MuJoCo robot's state (qpos, qvel, the per-copy generators) is in the task snapshot."""
    require_module("gymnasium_robotics", "robotics")
    uncut, resumed, uncut_rows, rows = _cut_and_resume(
        tmp_path, lambda: _env("pszoo/MaMuJoCo-ManySegmentSwimmer-v0", max_steps=10, obs_model="set"), 2
    )
    assert rows == uncut_rows
    assert _same_state(uncut, resumed)


def _drop_carrier(self: MAPPOTrainer, state: Any) -> None:
    _load(self, {**state, "collector": {**state["collector"], "carrier": self.collector._carrier}})


def _drop_buffer(self: MAPPOTrainer, state: Any) -> None:
    buffer = self.buffer.state_dict()
    _load(self, state)
    self.buffer.load_state_dict(buffer)


def _drop_returns(self: MAPPOTrainer, state: Any) -> None:
    _load(self, {**state, "ep_return": torch.zeros_like(state["ep_return"])})


_load = MAPPOTrainer.load_state_dict


@pytest.mark.parametrize("broken", [_drop_carrier, _drop_buffer, _drop_returns])
def test_the_comparison_fails_when_a_part_of_the_state_is_not_restored(tmp_path, monkeypatch, broken) -> None:
    """The check above is sensitive: leaving out the collector's carrier (the observations the
    next step starts from), the buffer's sampler state or the running returns breaks it."""
    monkeypatch.setattr(MAPPOTrainer, "load_state_dict", broken)
    uncut, resumed, uncut_rows, rows = _cut_and_resume(tmp_path, _env, 2)
    assert rows != uncut_rows or not _same_state(uncut, resumed)


def test_the_state_refuses_another_learner_or_a_broken_file(tmp_path: Path) -> None:
    learner = TorchRLMAPPO(seed=1, **HYPER).learn(_env(), 16)
    path = learner.save_state(tmp_path / "s.pt", extra={"rows": [1]})
    assert TorchRLMAPPO.read_state(path)["extra"] == {"rows": [1]}
    with pytest.raises(ValueError, match="seed: saved 1"):
        TorchRLMAPPO(seed=2, **HYPER).load_state(path)
    with pytest.raises(ValueError, match="horizon: saved 8, this learner 9"):
        TorchRLMAPPO(seed=1, **{**HYPER, "horizon": 9}).load_state(path)
    with pytest.raises(ValueError, match="restore: the snapshot is of another task"):  # n_agents differs
        TorchRLMAPPO(seed=1, **HYPER).load_state(path, registry.make_vec(PURSUIT_ID, num_envs=2, n_agents=5))
    with pytest.raises(ValueError, match="copies"):
        TorchRLMAPPO(seed=1, **HYPER).load_state(path, registry.make_vec(PURSUIT_ID, num_envs=3, **PURSUIT))
    with pytest.raises(ValueError, match="not a torchrl_mappo training state"):
        TorchRLMAPPO(seed=1, **HYPER).load_state_dict({"format": "pszoo-trpo-state"})
    trpo = registry.make_learner("trpo", seed=1, horizon=8)
    trpo.learn(_env(), 16)
    with pytest.raises(ValueError, match="not a torchrl_mappo training state"):
        TorchRLMAPPO(seed=1, **HYPER).load_state(trpo.save_state(tmp_path / "trpo.pt"))
    broken = tmp_path / "broken.pt"
    broken.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="broken.pt.*truncated or corrupt"):
        TorchRLMAPPO(seed=1, **HYPER).load_state(broken)
    with pytest.raises(ValueError, match="does not exist"):
        TorchRLMAPPO(seed=1, **HYPER).load_state(tmp_path / "missing.pt")
    with pytest.raises(RuntimeError, match="before learn"):
        TorchRLMAPPO(seed=1).state_dict()
    with pytest.raises(RuntimeError, match="after learn"):
        learner.load_state(path)
    with pytest.raises(RuntimeError, match="already called"):
        learner.learn(_env(), 16)


# ----------------------------------------------------------------------------- policy checkpoint
def test_the_saved_actor_loads_and_acts_as_the_trained_one(tmp_path: Path) -> None:
    env = _env()
    learner = TorchRLMAPPO(seed=5, **HYPER).learn(env, 32)
    path = learner.save(tmp_path / "ckpt" / "mappo.pt")
    loaded = registry.load_policy(path, PURSUIT_ID)  # the registry's reader picks MAPPO's format
    assert loaded.kind == "torchrl_mappo" and loaded.task_id == PURSUIT_ID
    assert loaded.meta["env_steps"] == 32 and loaded.meta["hyper"]["horizon"] == 8
    obs, _ = env.reset(seed=4)
    np.testing.assert_array_equal(loaded.act(obs), learner.act(obs))
    a = loaded.act(obs)
    assert a.shape == (2, 4, 2) and np.all(np.abs(a) <= 1.0)
    ev = [registry.evaluate_policy(p, PURSUIT_ID, episodes=3, seed=2, **PURSUIT) for p in (str(path), learner)]
    assert ev[0]["mean_return"] == ev[1]["mean_return"]
    with pytest.raises(CheckpointError, match="trained with 4 agents"):  # torchrl's MultiAgentMLP is per N
        loaded.act(registry.make_vec(PURSUIT_ID, num_envs=1, n_agents=6, max_steps=6).reset(seed=0)[0])
    with pytest.raises(CheckpointError, match="trained on 'pszoo/PursuitGlobal-v0', not on"):
        registry.load_policy(path, "pszoo/RendezvousGlobal-v0")
    with pytest.raises(RuntimeError, match="before learn"):
        TorchRLMAPPO(seed=0).save(tmp_path / "x.pt")


def test_bad_policy_checkpoints_raise_naming_the_file(tmp_path: Path) -> None:
    learner = TorchRLMAPPO(seed=5, **HYPER).learn(_env(), 16)
    good = learner.save(tmp_path / "good.pt")
    payload = torch.load(good, weights_only=True)

    def write(name: str, **change: Any) -> Path:
        p = tmp_path / name
        torch.save({**payload, **change}, p)
        return p

    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:-50])
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    nan_state = {k: (v.clone().fill_(float("nan")) if "weight" in k else v) for k, v in payload["state_dict"].items()}
    short = dict(payload["state_dict"])
    short.pop(next(k for k in short if "weight" in k))
    cases = {
        truncated: "truncated or corrupt",
        empty: r"is empty \(0 bytes\)",
        tmp_path / "missing.pt": "does not exist",
        write("version.pt", version=99): "version 99, expected 1",
        write("kind.pt", policy={**payload["policy"], "kind": "nn_mean"}): "policy kind 'nn_mean'",
        write("nan.pt", state_dict=nan_state): "non-finite",
        write("short.pt", state_dict=short): "cannot rebuild the policy",
    }
    for path, message in cases.items():
        with pytest.raises(CheckpointError, match=message) as info:
            load_policy(path)
        assert path.name in str(info.value)
    with pytest.raises(CheckpointError, match="is not a pszoo-torchrl-mappo-policy checkpoint"):
        load_policy(write("foreign.pt", format="pszoo-swarm-policy"))
    # a file of neither format goes to the swarm policies' reader, which names it
    with pytest.raises(CheckpointError, match="is not a pszoo-swarm-policy checkpoint"):
        registry.load_policy(write("other.pt", format="something-else"))


# ----------------------------------------------------------------------------- the runner
