"""Results store: WAL mode, one row per run, atomic writes, skip done / rerun unfinished and failed runs."""

from __future__ import annotations

import sqlite3
from dataclasses import asdict, replace
from pathlib import Path

import pytest
from test_runner_fakes import fake_config

from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid
from benchmarks.runner.store import Store
from benchmarks.runner.trial import execute_trial


def _specs(tmp_path: Path, **over: object) -> list:
    return expand(parse_config(fake_config(tmp_path, **over), "t"))


def test_schema_wal_and_provenance(tmp_path: Path) -> None:
    db = tmp_path / "sub" / "r.sqlite"
    with Store(db) as store:
        report = run_grid(_specs(tmp_path), store, LocalExecutor(1), progress=False)
        assert report.done == 2 and not report.failed
        runs = store.runs()
    assert sqlite3.connect(db).execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert len(runs) == 2
    r = runs[0]
    assert r["status"] == "done" and r["attempts"] == 1 and r["n_iterations"] == 8 and r["evaluations"] == 64
    assert r["config_hash"] and r["algo"] == "es" and r["task"] == "quad" and r["budget_unit"] == "evaluations"
    assert '"mujoco"' in r["versions_json"] and '"numpy"' in r["versions_json"]
    assert r["wall_time"] > 0 and r["finished_at"] >= r["started_at"] and r["has_collision"] == 1
    with Store(db) as store:
        its = store.iterations([r["run_id"]])[r["run_id"]]
    assert [i["iteration"] for i in its] == list(range(8))
    assert [i["evaluations"] for i in its] == [8 * (k + 1) for k in range(8)]
    # eval schedule every 2 iterations, plus always the last one
    assert [i["mean_return"] is not None for i in its] == [True, False] * 3 + [True, True]
    assert its[-1]["mean_return"] == pytest.approx(r["final_mean_return"])
    assert "sample_distance" in its[0]["extra"] and "mean_distance" in its[0]["extra"]


def test_rerun_skips_done_and_reruns_failed_and_unfinished(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    specs = _specs(tmp_path, seeds=3)
    with Store(db) as store:
        run_grid(specs[:1], store, LocalExecutor(1), progress=False)
        store.claim(specs[1], None, {})  # an interrupted run: claimed, never recorded
        broken = replace(specs[2], hyper={"popsize": -3})  # raises inside the optimizer
        store.claim(specs[2], None, {})
        store.record(specs[2].run_id, execute_trial(asdict(broken)))
        statuses = store.statuses([s.run_id for s in specs])
        assert list(statuses.values()) == ["done", "running", "failed"]
        assert "Traceback" in store.runs(status="failed")[0]["error"]
        report = run_grid(specs, store, LocalExecutor(1), progress=False)
        assert (report.skipped, report.done, report.failed) == (1, 2, [])
        runs = store.runs(status=None)
    assert len(runs) == 3 and {r["status"] for r in runs} == {"done"}
    assert sorted(r["attempts"] for r in runs) == [1, 2, 2]


def test_failed_trial_is_reported(tmp_path: Path) -> None:
    specs = [replace(s, hyper={"popsize": -3}) for s in _specs(tmp_path)]
    with Store(tmp_path / "r.sqlite") as store:
        report = run_grid(specs, store, LocalExecutor(1), progress=False)
        failed = store.runs(status="failed")
    assert report.done == 0 and len(report.failed) == 2 and len(failed) == 2
    assert failed[0]["error"].startswith("Traceback")


def test_record_is_atomic(tmp_path: Path) -> None:
    """An error in the middle of writing a result leaves the previous state untouched."""
    spec = _specs(tmp_path)[0]
    result = execute_trial(asdict(spec))
    result["iterations"][3]["evaluations"] = None  # NOT NULL violation on the 4th row
    with Store(tmp_path / "r.sqlite") as store:
        store.claim(spec, None, {})
        with pytest.raises(sqlite3.IntegrityError):
            store.record(spec.run_id, result)
        assert store.statuses([spec.run_id]) == {spec.run_id: "running"}
        assert store.iterations([spec.run_id]) == {spec.run_id: []}
    with pytest.raises(KeyError, match="not claimed"), Store(tmp_path / "r2.sqlite") as store:
        store.record(spec.run_id, execute_trial(asdict(spec)))


def test_duplicate_trials_rejected(tmp_path: Path) -> None:
    specs = _specs(tmp_path)
    with Store(tmp_path / "r.sqlite") as store, pytest.raises(ValueError, match="duplicate"):
        run_grid(specs + specs[:1], store, LocalExecutor(1), progress=False)
