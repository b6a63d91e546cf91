"""Executors: in-process, the local process pool and Ray store identical results for the same grid."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from system_deps import require_module
from test_runner_fakes import fake_config

from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor, RayExecutor, make_executor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid
from benchmarks.runner.store import ITERATION_COLUMNS, TIMING_COLUMNS, Store


def _grid(tmp_path: Path) -> list:
    cfg = fake_config(tmp_path, seeds=2, budget=32)
    cfg["tasks"]["f1"] = {"id": "bbob/f1-d2-i1"}
    return expand(parse_config(cfg, "t"))


def _results(db: Path) -> dict[tuple[str, str, int], Any]:
    cols = [c for c in ITERATION_COLUMNS if c not in TIMING_COLUMNS]
    with Store(db) as store:
        runs = store.runs()
        its = store.iterations([r["run_id"] for r in runs])
    return {
        (r["task"], r["algo"], r["seed"]): (
            r["run_id"],
            r["config_hash"],
            r["final_mean_return"],
            [tuple(i[c] for c in cols) for i in its[r["run_id"]]],
        )
        for r in runs
    }


def _run(tmp_path: Path, name: str, executor: Any) -> dict:
    db = tmp_path / f"{name}.sqlite"
    with Store(db) as store:
        report = run_grid(_grid(tmp_path), store, executor, progress=False)
    assert report.done == 4 and not report.failed, report.failed
    return _results(db)


def test_process_pool_matches_in_process(tmp_path: Path) -> None:
    assert _run(tmp_path, "pool", LocalExecutor(2)) == _run(tmp_path, "inline", LocalExecutor(1))


def test_dying_worker_is_recorded_as_failed(tmp_path: Path) -> None:
    cfg = fake_config(tmp_path, seeds=2, budget=32)
    cfg["tasks"]["quad"]["kwargs"] = {"crash": True}
    specs = expand(parse_config(cfg, "t"))
    with Store(tmp_path / "crash.sqlite") as store:
        report = run_grid(specs, store, LocalExecutor(2), progress=False)
        failed = store.runs(status="failed")
    assert report.done == 0 and len(report.failed) == 2 and len(failed) == 2
    assert all("worker failed" in r["error"] for r in failed)


def test_make_executor_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="allowed: 'local', 'ray'"):
        make_executor("dask")
    with pytest.raises(ValueError, match="only meaningful with --executor ray"):
        make_executor("local", 1, "auto")
    with pytest.raises(ValueError, match="workers"):
        LocalExecutor(0)


@pytest.mark.ray
@pytest.mark.slow
def test_ray_matches_local(tmp_path: Path) -> None:
    require_module("ray", "dist")
    local = _run(tmp_path, "local", LocalExecutor(1))
    ray_results = _run(tmp_path, "ray", RayExecutor(workers=2))
    assert ray_results == local
