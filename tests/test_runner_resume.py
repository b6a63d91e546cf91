"""SIGKILL the runner subprocess mid-run, resume, and compare with an uninterrupted run of the same grid."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from test_runner_fakes import fake_config

from benchmarks.runner.store import ITERATION_COLUMNS, TIMING_COLUMNS, Store

ROOT = Path(__file__).resolve().parents[1]
N_RUNS = 8


def _config(tmp_path: Path) -> Path:
    cfg = fake_config(tmp_path, seeds=4, budget=48)
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": 0.03}  # ~0.3 s per run
    cfg["algorithms"]["es2"] = {"algo": "fake_es", "hyper": {"popsize": 6}}
    path = tmp_path / "kill.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _bench(config: Path, db: Path, workers: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--db", str(db), "--workers", str(workers)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    pipes = dict(stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return subprocess.Popen([*cmd, "--no-progress"], cwd=ROOT, env=env, start_new_session=True, **pipes)


def _n_done(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        con = sqlite3.connect(db, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM runs WHERE status='done'").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:  # schema not created yet
        return 0


def _kill_when(proc: subprocess.Popen, db: Path, n_done: int, extra_delay: float) -> None:
    deadline = time.monotonic() + 60
    while _n_done(db) < n_done:
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else "runner exited early"
        assert time.monotonic() < deadline, "runner made no progress"
        time.sleep(0.02)
    time.sleep(extra_delay)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def _snapshot(db: Path) -> dict[tuple[str, str, int], dict[str, Any]]:
    compare = [c for c in ITERATION_COLUMNS if c not in TIMING_COLUMNS]
    with Store(db) as store:
        runs = store.runs(status=None)
        iters = store.iterations([r["run_id"] for r in runs])
    out = {}
    for r in runs:
        key = (r["task"], r["algo"], r["seed"])
        assert key not in out, f"duplicate run {key}"
        out[key] = {
            "status": r["status"],
            "final": (r["final_mean_return"], r["final_success_rate"], r["evaluations"], r["n_iterations"]),
            "iterations": [(*(i[c] for c in compare), tuple(sorted(i["extra"].items()))) for i in iters[r["run_id"]]],
        }
    return out


@pytest.mark.slow
def test_sigkill_then_resume_matches_uninterrupted(tmp_path: Path) -> None:
    config = _config(tmp_path)
    killed, clean = tmp_path / "killed.sqlite", tmp_path / "clean.sqlite"

    proc = _bench(config, killed, workers=2)  # kill the pool runner as soon as one run is stored
    _kill_when(proc, killed, 1, 0.0)
    mid = _snapshot(killed)
    assert 1 <= sum(v["status"] == "done" for v in mid.values()) < N_RUNS
    for v in mid.values():  # a run is either complete or has no iteration rows at all
        assert (v["status"] == "done") == bool(v["iterations"])
        if v["status"] == "done":
            assert len(v["iterations"]) == v["final"][3]

    proc = _bench(config, killed, workers=1)  # resume in-process, kill again a little later
    _kill_when(proc, killed, sum(v["status"] == "done" for v in mid.values()) + 2, 0.05)

    proc = _bench(config, killed, workers=1)  # resume to the end
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()
    proc = _bench(config, clean, workers=1)
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()

    a, b = _snapshot(killed), _snapshot(clean)
    assert len(a) == len(b) == N_RUNS
    assert {v["status"] for v in a.values()} == {"done"}
    assert a == b
    with Store(killed) as store:
        attempts = [r["attempts"] for r in store.runs()]
    assert max(attempts) >= 2  # at least one run really was interrupted and re-run
