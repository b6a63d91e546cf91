"""A rerun replaces a finished run only with a complete new result; old (version 1) stores are migrated."""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest
from runner_interrupts import snapshot
from test_runner_fakes import fake_config

from benchmarks.report.data import load_groups
from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid, summarize
from benchmarks.runner.store import SCHEMA_VERSION, Store
from benchmarks.runner.trial import execute_trial, failure

N_RUNS = 6


def _specs(tmp_path: Path) -> list:
    cfg = fake_config(tmp_path, seeds=3, budget=32)
    cfg["algorithms"]["es2"] = {"algo": "fake_es", "hyper": {"popsize": 4}}
    return expand(parse_config(cfg, "t"))


class Interrupted:
    """Executor: the first ``n`` results of ``inner``, then a KeyboardInterrupt (as Ctrl-C, or a kill, would)."""

    name = "interrupted"

    def __init__(self, inner: Any, n: int) -> None:
        self.inner, self.n = inner, n

    def run(self, fn: Any, specs: Sequence[dict]) -> Iterator[tuple[int, dict]]:
        for k, item in enumerate(self.inner.run(fn, specs)):
            if k == self.n:
                raise KeyboardInterrupt
            yield item


class Failing:
    """Executor: every trial fails (as after a code change that broke the algorithm)."""

    name = "failing"

    def run(self, fn: Any, specs: Sequence[dict]) -> Iterator[tuple[int, dict]]:
        for i in range(len(specs)):
            yield i, failure("Traceback (most recent call last):\nRuntimeError: broken by a code change")


def test_interrupted_rerun_keeps_every_finished_result(tmp_path: Path) -> None:
    specs = _specs(tmp_path)
    with Store(tmp_path / "r.sqlite") as store:
        assert run_grid(specs, store, LocalExecutor(1), progress=False).done == N_RUNS
        before = snapshot(store)
        t_rerun = time.time()
        with pytest.raises(KeyboardInterrupt):
            run_grid(specs, store, Interrupted(LocalExecutor(1), 2), progress=False, rerun=True)
        # nothing finished is lost: 6 done runs with all their rows, and the leaderboard still shows them all
        assert snapshot(store) == before
        assert sum(len(g.runs[a]) for g in load_groups(store) for a in g.runs) == N_RUNS
        ids = [s.run_id for s in specs]
        assert len(store.pending(ids)) == N_RUNS - 2  # the 4 runs not re-run yet are still claimed

        report = run_grid(specs, store, LocalExecutor(1), progress=False)  # resume: the same grid, no --rerun
        assert (report.skipped, report.done, report.failed, report.resumed_reruns) == (2, 4, [], 4)
        assert "resumed the interrupted rerun of 4 finished run(s)" in summarize(report)
        assert store.pending(ids) == set()
        assert snapshot(store) == before
        runs = store.runs()
        assert all(r["finished_at"] > t_rerun for r in runs)  # every run really was re-run once more
        assert sorted(r["attempts"] for r in runs) == [2, 2, 3, 3, 3, 3]  # the 4 were claimed twice
        assert run_grid(specs, store, LocalExecutor(1), progress=False).skipped == N_RUNS  # nothing left to do


def test_failed_rerun_keeps_the_previous_result(tmp_path: Path) -> None:
    specs = _specs(tmp_path)[:2]
    with Store(tmp_path / "r.sqlite") as store:
        run_grid(specs, store, LocalExecutor(1), progress=False)
        before, provenance = snapshot(store), [(r["git_sha"], r["claimed_at"]) for r in store.runs()]
        report = run_grid(specs, store, Failing(), progress=False, rerun=True)
        assert report.done == 0 and len(report.failed) == 2
        assert all(msg.endswith("(the previous result is kept)") for _, msg in report.failed)
        assert snapshot(store) == before  # still done, with the old rows and totals
        assert [(r["git_sha"], r["claimed_at"]) for r in store.runs()] == provenance
        assert all("broken by a code change" in r["error"] for r in store.runs())
        assert store.pending([s.run_id for s in specs]) == {s.run_id for s in specs}
        report = run_grid(specs, store, LocalExecutor(1), progress=False)  # fixed code: resume retries them
        assert report.done == 2 and not report.failed
        assert snapshot(store) == before
        assert all(r["error"] is None for r in store.runs()) and not store.pending([s.run_id for s in specs])


def test_record_swaps_a_rerun_in_atomically(tmp_path: Path) -> None:
    """A write error while swapping a rerun's result in leaves the previous result and the claim."""
    spec = _specs(tmp_path)[0]
    with Store(tmp_path / "r.sqlite") as store:
        run_grid([spec], store, LocalExecutor(1), progress=False)
        before = snapshot(store)
        store.claim(spec, "new-sha", {})
        result = execute_trial(asdict(spec))
        result["iterations"][3]["evaluations"] = None  # NOT NULL violation on the 4th row
        with pytest.raises(sqlite3.IntegrityError):
            store.record(spec.run_id, result)
        assert snapshot(store) == before and store.pending([spec.run_id]) == {spec.run_id}
        assert store.runs()[0]["git_sha"] != "new-sha"
        assert store.record(spec.run_id, execute_trial(asdict(spec))) is True
        assert store.runs()[0]["git_sha"] == "new-sha" and not store.pending([spec.run_id])


def _downgrade_to_v1(db: Path) -> None:
    """Make ``db`` a schema-1 store: version 2 only added the ``claims`` table."""
    con = sqlite3.connect(db)
    con.execute("DROP TABLE claims")
    con.execute("UPDATE meta SET value='1' WHERE key='schema_version'")
    con.commit()
    con.close()


def test_version_1_store_is_read_and_migrated(tmp_path: Path) -> None:
    db = tmp_path / "v1.sqlite"
    specs = _specs(tmp_path)
    with Store(db) as store:
        run_grid(specs, store, LocalExecutor(1), progress=False)
        before = snapshot(store)
    _downgrade_to_v1(db)
    con = sqlite3.connect(db)  # what an interrupted version-1 rerun left: a reset run without rows
    con.execute("UPDATE runs SET status='running' WHERE run_id=?", (specs[0].run_id,))
    con.execute("DELETE FROM iterations WHERE run_id=?", (specs[0].run_id,))
    con.commit()
    con.close()
    with Store(db) as store:  # what `pszoo leaderboard` does
        assert sum(len(g.runs[a]) for g in load_groups(store) for a in g.runs) == N_RUNS - 1
        version = store.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0]
        assert int(version) == SCHEMA_VERSION
        report = run_grid(specs, store, LocalExecutor(1), progress=False)
        assert (report.skipped, report.done) == (N_RUNS - 1, 1)
        assert snapshot(store) == before
        assert run_grid(specs, store, LocalExecutor(1), progress=False, rerun=True).done == N_RUNS


def test_newer_store_is_refused_untouched(tmp_path: Path) -> None:
    db = tmp_path / "v9.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("INSERT INTO meta VALUES ('schema_version', '9')")
    con.commit()
    con.close()
    with pytest.raises(RuntimeError, match="schema version 9"):
        Store(db)
    con = sqlite3.connect(db)
    assert [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")] == ["meta"]
    con.close()
