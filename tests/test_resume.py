"""Resumable swarm training (issue 26): env snapshots, TRPO's full training state, and the runner
continuing an interrupted trial from its last state — each ends bitwise equal to an uncut run."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import registry
from algos.torchrl_mappo import load_policy as load_mappo_policy
from algos.trpo import TRPO
from benchmarks.runner.cli import bench_main
from benchmarks.runner.config import parse_config
from benchmarks.runner.grid import expand
from benchmarks.runner.store import Store
from benchmarks.runner.trial import checkpoint_dir, execute_trial, state_path, trial_payload

ROOT = Path(__file__).resolve().parents[1]
#: the core's swarm tasks with snapshots (MaMuJoCo robots take other keywords: tests/test_mamujoco.py)
SNAPSHOT_TASKS = [t for t in registry.list_tasks("swarm")
                  if t not in ("pszoo/Edge-v0", "pszoo/Link-v0") and not t.startswith("pszoo/MaMuJoCo-")]  # fmt: skip
PURSUIT = dict(n_agents=5, max_steps=7, feature_set="extended")
HYPER = dict(horizon=10, sub_agents=3)


def _flat(obs: Any) -> np.ndarray:
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in obs.values()])
    return np.asarray(obs, dtype=np.float64).ravel()


@pytest.mark.parametrize("task", SNAPSHOT_TASKS)
def test_a_restored_env_steps_bitwise_as_the_original(task: str) -> None:
    env, twin = (registry.make_vec(task, num_envs=3, n_agents=6, max_steps=9) for _ in range(2))
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) for _ in range(30)]
    env.reset(seed=5)
    for a in actions[:13]:  # past an autoreset (9-step episodes)
        env.step(a)
    twin.restore(pickle.loads(pickle.dumps(env.snapshot())))  # through bytes, as a state file does
    for a in actions[13:]:
        out, got = env.step(a), twin.step(a)
        assert np.array_equal(_flat(out[0]), _flat(got[0]))
        for x, y in zip(out[1:4], got[1:4]):
            assert np.array_equal(x, y)
    # a snapshot of another task or size is refused before anything changes
    other = registry.make_vec(task, num_envs=2, n_agents=6, max_steps=9)
    with pytest.raises(ValueError, match="num_envs"):
        other.restore(env.snapshot())


@settings(max_examples=25, deadline=None)
@given(task=st.sampled_from(SNAPSHOT_TASKS), cut=st.integers(0, 20), seed=st.integers(0, 2**31 - 1),
       obs_model=st.sampled_from(["set", "rbf"]))  # fmt: skip
def test_snapshot_at_any_step_continues_bitwise(task: str, cut: int, seed: int, obs_model: str) -> None:
    """Property: wherever the env is cut (mid-episode, at an autoreset, before the first step) a
    restored copy continues as the original, observations, rewards and flags."""
    kw = dict(num_envs=2, n_agents=4, max_steps=6, obs_model=obs_model)
    env, twin = registry.make_vec(task, **kw), registry.make_vec(task, **kw)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(cut):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    twin.restore(env.snapshot())
    for _ in range(8):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        out, got = env.step(a), twin.step(a)
        assert np.array_equal(_flat(out[0]), _flat(got[0]))
        assert all(np.array_equal(x, y) for x, y in zip(out[1:4], got[1:4]))


def test_colias_physics_cannot_be_snapshot() -> None:
    env = registry.make_vec("pszoo/Edge-v0", num_envs=1, n_agents=3)
    env.reset(seed=0)
    with pytest.raises(NotImplementedError, match="colias"):
        env.snapshot()


def _pursuit(num_envs: int = 2) -> Any:
    return registry.make_vec("pszoo/PursuitGlobal-v0", num_envs=num_envs, **PURSUIT)


def _weights(learner: TRPO) -> list[torch.Tensor]:
    return list(learner.policy.state_dict().values())


def test_trpo_cut_and_resumed_ends_bitwise_as_an_uncut_run(tmp_path: Path) -> None:
    budget = 2 * 10 * 6  # 6 iterations; pursuit: captures end episodes early, 7-step time limits truncate
    uncut_rows: list[Any] = []
    uncut = TRPO(seed=4, **HYPER).learn(_pursuit(), budget, lambda i: uncut_rows.append(dict(i)))

    rows: list[Any] = []
    cut = TRPO(seed=4, **HYPER)
    path = tmp_path / "trpo.state.pt"
    cut.learn(_pursuit(), budget, lambda i: rows.append(dict(i)) or i["iteration"] < 3, state_path=path, state_every=2)
    assert cut.iteration == 3
    del cut  # the process that trained it is gone; a new one reads the file
    env = _pursuit()
    resumed = TRPO(seed=4, **HYPER)
    assert resumed.load_state(path, env) == {}
    assert resumed.iteration == 3 and resumed.env_steps == 60
    resumed.learn(env, budget - resumed.env_steps, lambda i: rows.append(dict(i)))

    keys = ("iteration", "steps", "episode_returns", "episode_lengths", "episode_successes", "kl", "value_loss")
    assert [[r[k] for k in keys] for r in rows] == [[r[k] for k in keys] for r in uncut_rows]
    assert all(torch.equal(a, b) for a, b in zip(_weights(uncut), _weights(resumed), strict=True))
    assert torch.equal(uncut._vf_opt.exp_avg_sq, resumed._vf_opt.exp_avg_sq)
    assert torch.equal(uncut._torch_gen.get_state(), resumed._torch_gen.get_state())


def test_trpo_state_refuses_another_learner_or_a_broken_file(tmp_path: Path) -> None:
    learner = TRPO(seed=1, **HYPER).learn(_pursuit(), 20)
    path = learner.save_state(tmp_path / "s.pt")
    with pytest.raises(ValueError, match="seed: saved 1"):
        TRPO(seed=2, **HYPER).load_state(path)
    with pytest.raises(ValueError, match="horizon"):
        TRPO(seed=1, horizon=12, sub_agents=3).load_state(path)
    with pytest.raises(ValueError, match="copies"):  # the env must be the one it trained on
        TRPO(seed=1, **HYPER).load_state(path, _pursuit(3))
    broken = tmp_path / "broken.pt"
    broken.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="broken.pt.*truncated or corrupt"):
        TRPO(seed=1, **HYPER).load_state(broken)
    with pytest.raises(ValueError, match="does not exist"):
        TRPO(seed=1, **HYPER).load_state(tmp_path / "missing.pt")
    with pytest.raises(RuntimeError, match="before learn"):
        TRPO(seed=1).state_dict()


def test_trpo_num_envs_is_inferred_from_the_env_and_checked_when_given() -> None:
    learner = registry.make_learner("trpo", seed=0, horizon=5)
    assert learner.num_envs == 10  # what the runner builds before it has seen an env
    learner.learn(_pursuit(3), 15)
    assert learner.num_envs == 3 and learner.env_steps == 15
    with pytest.raises(ValueError, match="set up with 3"):
        learner.learn(_pursuit(2), 10)
    with pytest.raises(ValueError, match="TRPOConfig.num_envs is 4"):
        TRPO(seed=0, num_envs=4, horizon=5).learn(_pursuit(3), 15)


# ----------------------------------------------------------------------------- the runner
#: per learner: hyper-parameters of a tiny run (2 copies x 8 steps = 16 env steps per iteration)
RUNNER_ALGOS = {
    "trpo": {"num_envs": 2, "horizon": 8, "sub_agents": 2},
    "sb3_ppo": {"num_envs": 2, "horizon": 8, "batch_size": 16, "n_epochs": 2},
    "sb3c_trpo": {"num_envs": 2, "horizon": 8, "batch_size": 16, "n_critic_updates": 2},
    # 16 frames per iteration in minibatches of 6: the sampler's leftovers carry across iterations
    "torchrl_mappo": {"num_envs": 2, "horizon": 8, "minibatch": 6, "epochs": 2},
}


def _config(budget: int = 96, algo: str = "trpo") -> dict[str, Any]:
    return {
        "name": "resume_tiny",
        "description": "tiny resumable grid (REDUCED)",
        "seeds": [0],
        "budget": budget,
        "eval": {"every": 2, "episodes": 2},
        "tasks": {"pur": {"id": "pszoo/PursuitGlobal-v0", "kwargs": {"n_agents": 4, "max_steps": 6}}},
        "algorithms": {algo: {"algo": algo, "hyper": RUNNER_ALGOS[algo]}},
    }


class _Cut(KeyboardInterrupt):
    """Ctrl-C after the k-th logged row."""


def _timeless(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for r in rows:
        r = {k: v for k, v in r.items() if k not in ("wall_time", "opt_time")}
        r["extra"] = {k: v for k, v in r["extra"].items() if not k.endswith("_time") and k != "checkpoint"}
        out.append(r)
    return out


@pytest.mark.parametrize("algo", sorted(RUNNER_ALGOS))
def test_the_runner_resumes_an_interrupted_trial_bitwise(tmp_path: Path, algo: str) -> None:
    (spec,) = expand(parse_config(_config(algo=algo), "t"))
    uncut = execute_trial(trial_payload(spec, tmp_path / "a" / "db.sqlite"))
    assert uncut["status"] == "done", uncut["error"]
    assert len(uncut["iterations"]) == 6

    db = tmp_path / "b" / "db.sqlite"
    seen: list[dict[str, Any]] = []

    def cut_after_4(row: dict[str, Any]) -> None:
        seen.append(row)
        if len(seen) == 4:
            raise _Cut

    with pytest.raises(_Cut):
        execute_trial(trial_payload(spec, db), on_row=cut_after_4)
    state = state_path(checkpoint_dir(db), spec.run_id)
    assert state.is_file()
    resumed = execute_trial(trial_payload(spec, db))
    assert resumed["status"] == "done", resumed["error"]
    assert _timeless(resumed["iterations"]) == _timeless(uncut["iterations"])
    assert "resume_discarded" not in resumed["iterations"][0]["extra"]
    # rows 1-3 come from the state (saved after each row; the cut hit while row 4 was logged), not recomputed
    assert [r["wall_time"] for r in resumed["iterations"][:3]] == [r["wall_time"] for r in seen[:3]]
    assert resumed["iterations"][3]["wall_time"] != seen[3]["wall_time"]
    ckpts = [r["iterations"][-1]["extra"].get("checkpoint") for r in (uncut, resumed)]
    if algo == "trpo":  # the zoo's checkpoint; SB3 learners save none (their rows' returns are compared above)
        a, b = (torch.load(c, weights_only=True)["state_dict"] for c in ckpts)
        assert all(torch.equal(a[k], b[k]) for k in a)
    elif algo == "torchrl_mappo":  # MAPPO's own policy file
        a, b = (load_mappo_policy(c).policy.state_dict() for c in ckpts)
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # the wall clock goes on from the cut: it never runs backwards
    walls = [r["wall_time"] for r in resumed["iterations"]]
    assert walls == sorted(walls)


def test_a_state_of_another_attempt_is_set_aside_and_the_trial_starts_over(tmp_path: Path) -> None:
    (spec,) = expand(parse_config(_config(48), "t"))
    db = tmp_path / "db.sqlite"
    state = state_path(checkpoint_dir(db), spec.run_id)
    state.parent.mkdir(parents=True)
    learner = TRPO(seed=9, num_envs=2, horizon=8, sub_agents=2)  # another learner's state under this run's name
    learner.learn(registry.make_vec("pszoo/PursuitGlobal-v0", num_envs=2, n_agents=4, max_steps=6), 16)
    learner.save_state(state, extra={"key": "someone-else", "rows": [{"evaluations": 16, "wall_time": 0.0}]})
    fresh = execute_trial(trial_payload(spec, tmp_path / "clean" / "db.sqlite"))
    result = execute_trial(trial_payload(spec, db))
    assert result["status"] == "done", result["error"]
    assert "someone-else" in result["iterations"][0]["extra"].pop("resume_discarded")
    assert _timeless(result["iterations"]) == _timeless(fresh["iterations"])
    assert state.with_name(state.name + ".discarded").is_file()


#: 20 iterations: the kill (after 3) lands well before the end even on a loaded machine
KILL_BUDGET = 16 * 20


@pytest.mark.slow
def test_a_killed_grid_resumes_and_the_state_is_deleted_once_recorded(tmp_path: Path) -> None:
    """A real interruption: ``pszoo bench`` in a subprocess gets SIGKILL once a state with 3 of 20 rows
    exists (no handler runs); the next ``bench`` resumes and records the same rows as an uncut run."""
    cfg = tmp_path / "grid.yaml"
    cfg.write_text(yaml.safe_dump(_config(KILL_BUDGET)))
    ref = tmp_path / "ref" / "db.sqlite"
    assert bench_main([str(cfg), "--db", str(ref), "--workers", "1", "--no-progress"]) == 0
    db = tmp_path / "cut" / "db.sqlite"
    (spec,) = expand(parse_config(_config(KILL_BUDGET), "t"))
    state = state_path(checkpoint_dir(db), spec.run_id)
    args = [str(cfg), "--db", str(db), "--workers", "1", "--no-progress"]
    code = f"import sys; from benchmarks.runner.cli import bench_main; sys.exit(bench_main({args!r}))"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if state.is_file():
                try:
                    saved = TRPO.read_state(state)["extra"]["rows"]
                    if len(saved) >= 3:
                        break
                except ValueError:  # being replaced: read again
                    pass
            time.sleep(0.05)
        assert proc.poll() is None, "the grid ended before it could be cut"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert state.is_file()
    # the killed runner's claim is taken over (its process is gone) and the trial resumes
    assert bench_main([str(cfg), "--db", str(db), "--workers", "1", "--no-progress"]) == 0
    with Store(ref) as a, Store(db) as b:
        (ra,), (rb,) = a.runs("resume_tiny"), b.runs("resume_tiny")
        rows_a, rows_b = a.iterations([ra["run_id"]])[ra["run_id"]], b.iterations([rb["run_id"]])[rb["run_id"]]
    assert rb["status"] == "done"
    assert [(r["evaluations"], r["sample_return"], r["mean_return"]) for r in rows_b] == [
        (r["evaluations"], r["sample_return"], r["mean_return"]) for r in rows_a
    ]
    assert [r["wall_time"] for r in rows_b[: len(saved)]] == [r["wall_time"] for r in saved]  # resumed, not rerun
    assert not state.exists()


def test_on_colias_physics_a_resume_restarts_the_episodes_reproducibly(tmp_path: Path) -> None:
    """Edge / Link: pymunk's state cannot be saved, so the state has no episodes and a resumed run
    starts new ones from a reset seeded by the learner's generator — the same for every resume."""

    def edge() -> Any:
        return registry.make_vec("pszoo/Edge-v0", num_envs=2, n_agents=3, max_steps=6)

    hyper = dict(policy="mlp", horizon=4, sub_agents=None)
    path = TRPO(seed=2, **hyper).learn(edge(), 16, state_path=tmp_path / "edge.pt").save_state(tmp_path / "edge.pt")
    assert TRPO.read_state(path)["state"]["episodes"] is None
    runs = []
    for _ in range(2):
        learner, returns = TRPO(seed=2, **hyper), []
        env = edge()
        learner.load_state(path, env)
        learner.learn(env, 16, returns.append)
        returns = [i["episode_returns"] for i in returns]
        runs.append((returns, [w.clone() for w in _weights(learner)]))
    assert runs[0][0] == runs[1][0] and all(torch.equal(a, b) for a, b in zip(runs[0][1], runs[1][1]))
    assert learner.env_steps == 32 and learner.iteration == 4


@pytest.mark.parametrize("name", ["sb3_ppo", "sb3c_trpo"])
def test_an_sb3_learner_cut_and_resumed_ends_bitwise_as_an_uncut_run(tmp_path: Path, name: str) -> None:
    def env() -> Any:
        return registry.make_vec("pszoo/PursuitGlobal-v0", num_envs=2, n_agents=4, max_steps=7, obs_model="set")

    hyper, budget = RUNNER_ALGOS[name], 16 * 6
    uncut_rows: list[Any] = []
    uncut = registry.make_learner(name, seed=4, **hyper)
    uncut.learn(env(), budget, lambda i: uncut_rows.append(i["episode_returns"]) or True)
    rows: list[Any] = []
    cut, path = registry.make_learner(name, seed=4, **hyper), tmp_path / "sb3.state.pt"

    def save_and_stop_after_3(info: Any) -> bool:  # as the runner does: the state after each reported update
        rows.append(info["episode_returns"])
        cut.save_state(path)
        return len(rows) < 3

    cut.learn(env(), budget, save_and_stop_after_3)
    resumed, env2 = registry.make_learner(name, seed=4, **hyper), env()
    resumed.load_state(path, env2)
    assert resumed.env_steps == 48
    resumed.learn(env2, budget - resumed.env_steps, lambda i: rows.append(i["episode_returns"]) or True)
    assert rows == uncut_rows and len(rows) == 6
    a, b = uncut.model.policy.state_dict(), resumed.model.policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="seed: saved 4"):
        registry.make_learner(name, seed=5, **hyper).load_state(path)


def test_which_sb3_learners_are_resumable() -> None:
    """Off-policy learners (the replay buffer is not saved) and the native kernel (VecNormalize's statistics
    in C++) are not: the runner runs their interrupted trials again from the start."""
    assert registry.make_learner("sb3_ppo", seed=0).resumable and registry.make_learner("sb3c_trpo", seed=0).resumable
    assert not registry.make_learner("sb3_sac", seed=0).resumable
    assert not registry.make_learner("sb3_td3", seed=0).resumable
    assert not registry.make_learner("sb3_ppo", seed=0, compile="native").resumable
