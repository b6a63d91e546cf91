"""Shared set-up of the runner's interruption tests (a helper, imported explicitly; holds no tests).

:func:`slow_config` is the small grid those tests run (two fake optimizers, a fake task that sleeps
per evaluation, so a run lasts long enough to be killed inside); :func:`start_bench` starts
``pszoo bench`` on it in its own session (so the test can SIGKILL the runner and its workers);
:func:`snapshot` / :func:`snapshot_of` are what must survive an interruption, timings left out;
:func:`query` reads a store that a runner may be writing (or not have created yet).
Used by ``tests/test_runner_atomic.py``, ``test_runner_resume.py`` and ``test_runner_atomic_sigkill.py``.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml
from test_runner_fakes import fake_config

from benchmarks.runner.store import ITERATION_COLUMNS, TIMING_COLUMNS, Store

ROOT = Path(__file__).resolve().parents[1]

#: a run's key in :func:`snapshot`
RunKey = tuple[str, str, int]


def slow_config(tmp_path: Path, name: str, *, budget: int, delay: float, popsize: int) -> Path:
    """A config file ``tmp_path/name`` of 2 fake optimizers × 4 seeds on the fake quadratic, which
    sleeps ``delay`` s per evaluation; the second optimizer (``es2``) asks ``popsize`` points."""
    cfg = fake_config(tmp_path, seeds=4, budget=budget)
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": delay}
    cfg["algorithms"]["es2"] = {"algo": "fake_es", "hyper": {"popsize": popsize}}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


def start_bench(config: Path, db: Path, *, workers: int, rerun: bool = False, **pipes: Any) -> subprocess.Popen:
    """``python -m benchmarks.cli bench config --db db --workers N --no-progress [--rerun]`` from the
    repository root, in a new session; ``pipes``: ``stdout`` / ``stderr`` of :class:`subprocess.Popen`."""
    cmd = [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--db", str(db)]
    cmd += ["--workers", str(workers), "--no-progress", *(["--rerun"] if rerun else [])]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True, **pipes)


def snapshot(store: Store) -> dict[RunKey, tuple[Any, ...]]:
    """Every run's ``(status, n_iterations, evaluations, final_mean_return, final_sample_return,
    final_success_rate, iteration rows)``, timings left out (they differ between attempts); a run
    key seen twice fails."""
    compare = [c for c in ITERATION_COLUMNS if c not in TIMING_COLUMNS]
    runs = store.runs(status=None)
    iters = store.iterations([r["run_id"] for r in runs])
    out = {}
    for r in runs:
        key = (r["task"], r["algo"], r["seed"])
        assert key not in out, f"duplicate run {key}"
        rows = iters[r["run_id"]]
        out[key] = (
            r["status"],
            r["n_iterations"],
            r["evaluations"],
            r["final_mean_return"],
            r["final_sample_return"],
            r["final_success_rate"],
            [(*(i[c] for c in compare), tuple(sorted(i["extra"].items()))) for i in rows],
        )
    return out


def snapshot_of(db: Path) -> dict[RunKey, tuple[Any, ...]]:
    """:func:`snapshot` of the store file ``db`` (``{}`` before the runner created it)."""
    if not db.exists():
        return {}
    with Store(db) as store:
        return snapshot(store)


def query(db: Path, sql: str) -> list[tuple]:
    """The rows of ``sql`` on the store file ``db``; ``[]`` while the file or its tables do not exist
    yet (the file is not created here)."""
    if not db.exists():
        return []
    con = sqlite3.connect(db, timeout=10)
    try:
        return con.execute(sql).fetchall()
    except sqlite3.OperationalError:  # schema not created yet
        return []
    finally:
        con.close()
