"""SIGKILL the runner subprocess mid-run, resume, and compare with an uninterrupted run of the same grid."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from runner_interrupts import query, slow_config, snapshot_of, start_bench

from benchmarks.runner.store import Store

N_RUNS = 8


def _config(tmp_path: Path) -> Path:
    return slow_config(tmp_path, "kill.yaml", budget=48, delay=0.03, popsize=6)  # ~0.3 s per run


def _bench(config: Path, db: Path, workers: int) -> subprocess.Popen:
    return start_bench(config, db, workers=workers, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _n_done(db: Path) -> int:
    rows = query(db, "SELECT COUNT(*) FROM runs WHERE status='done'")
    return rows[0][0] if rows else 0


def _kill_when(proc: subprocess.Popen, db: Path, n_done: int, extra_delay: float) -> None:
    deadline = time.monotonic() + 60
    while _n_done(db) < n_done:
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else "runner exited early"
        assert time.monotonic() < deadline, "runner made no progress"
        time.sleep(0.02)
    time.sleep(extra_delay)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.mark.slow
def test_sigkill_then_resume_matches_uninterrupted(tmp_path: Path) -> None:
    config = _config(tmp_path)
    killed, clean = tmp_path / "killed.sqlite", tmp_path / "clean.sqlite"

    proc = _bench(config, killed, workers=2)  # kill the pool runner as soon as one run is stored
    _kill_when(proc, killed, 1, 0.0)
    mid = snapshot_of(killed)
    assert 1 <= sum(v[0] == "done" for v in mid.values()) < N_RUNS
    for status, n_iterations, *_, rows in mid.values():  # a run is complete or has no iteration rows at all
        assert (status == "done") == bool(rows)
        if status == "done":
            assert len(rows) == n_iterations

    proc = _bench(config, killed, workers=1)  # resume in-process, kill again a little later
    _kill_when(proc, killed, sum(v[0] == "done" for v in mid.values()) + 2, 0.05)

    proc = _bench(config, killed, workers=1)  # resume to the end
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()
    proc = _bench(config, clean, workers=1)
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()

    a, b = snapshot_of(killed), snapshot_of(clean)
    assert len(a) == len(b) == N_RUNS
    assert {v[0] for v in a.values()} == {"done"}
    assert a == b
    with Store(killed) as store:
        attempts = [r["attempts"] for r in store.runs()]
    assert max(attempts) >= 2  # at least one run really was interrupted and re-run
