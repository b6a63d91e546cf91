"""The BBOB track: configs, target bookkeeping, a cocoex smoke run producing summary.csv, cocopp."""

from __future__ import annotations

import csv
import math
import re

import numpy as np
import pytest
from system_deps import require_module

from benchmarks import bbob
from benchmarks.bbob import CSV_COLUMNS, TARGETS, AlgoEntry, BBOBConfig, TargetTracker


@pytest.fixture
def coco() -> None:
    """The COCO packages (extra ``[bbo]``) for the tests that run the suite; the rest are pure Python."""
    require_module("cocoex", "bbo")
    require_module("cocopp", "bbo")


def tiny(algos=("cma_es", "pycma"), **kw) -> BBOBConfig:
    base = dict(
        algorithms=tuple(AlgoEntry(a) for a in algos), functions=(1, 8), dimensions=(2,), instances=(1, 2),
        budget_multiplier=150, postprocess=False,
    )  # fmt: skip
    return BBOBConfig(**{**base, **kw})


def test_targets_are_the_51_bbob_precisions():
    assert len(TARGETS) == 51
    assert TARGETS[0] == pytest.approx(1e2) and TARGETS[-1] == pytest.approx(1e-8)
    np.testing.assert_allclose(np.diff(np.log10(TARGETS)), -0.2)


def test_tracker_records_first_hits():
    t = TargetTracker(f_opt=10.0, budget=5, final_target=1e-8)
    for v in (10.0 + 200, 10.0 + 50, 10.0 + 60, 10.0 + 1e-3):
        t.add(v)
    assert t.hit[0] == 2  # 1e2 first reached by the 2nd evaluation (precision 50)
    k_1e_3 = int(np.argmin(np.abs(TARGETS - 1e-3)))
    assert t.hit[k_1e_3] == 4 and math.isinf(t.hit[k_1e_3 + 1])
    assert not t.done
    t.add(10.0)
    assert t.done and all(h <= 5 for h in t.hit)


def test_config_validation_and_shipped_configs():
    smoke, full = bbob.load_config("smoke"), bbob.load_config("full")
    assert set(smoke.dimensions) <= {2, 5} and len(smoke.instances) == 2
    assert full.budget_multiplier == 10_000 and full.target == 1e-8 and len(full.functions) == 24
    assert full.dimensions == (2, 3, 5, 10, 20, 40)
    with pytest.raises(ValueError, match="unknown key"):
        BBOBConfig.from_dict({"algorithms": ["cma_es"], "budget": 3})
    with pytest.raises(ValueError, match="restarts"):
        BBOBConfig.from_dict({"algorithms": ["cma_es"], "restarts": "sometimes"})
    with pytest.raises(ValueError, match="functions"):
        BBOBConfig.from_dict({"algorithms": ["cma_es"], "functions": [0, 25]})
    with pytest.raises(FileNotFoundError, match="shipped"):
        bbob.load_config("no_such_config")


@pytest.mark.usefixtures("coco")
def test_f_opt_matches_the_observer_header(tmp_path):
    import cocoex

    with bbob.working_directory(tmp_path):
        f_opt = bbob.suite.optimal_value(8, 2, 1)
        suite = cocoex.Suite("bbob", "", "function_indices:8 dimensions:2 instance_indices:1")
        obs = cocoex.Observer("bbob", "result_folder:chk")
        p = next(iter(suite))
        p.observe_with(obs)
        p(np.zeros(2))
        p.free()
    dat = next((tmp_path / "exdata" / "chk").rglob("*.dat")).read_text()
    assert float(re.search(r"Fopt \(([^)]*)\)", dat)[1]) == pytest.approx(f_opt, abs=1e-9)
    assert not (tmp_path / bbob.suite._BEST_PARAMETER_FILE).exists()


def read_rows(path):
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        assert tuple(next(r)) == CSV_COLUMNS
        return list(r)


@pytest.mark.usefixtures("coco")
def test_smoke_run_writes_exdata_and_summary(tmp_path):
    np.random.seed(5)
    before = np.random.get_state()[1].copy()
    path = bbob.run(tiny(), tmp_path)
    assert np.array_equal(np.random.get_state()[1], before)  # pycma's global seeding isolated
    assert path == tmp_path / "summary.csv"
    for algo in ("cma_es", "pycma"):
        infos = sorted(p.name for p in (tmp_path / "exdata" / algo).glob("*.info"))
        assert infos == ["bbobexp_f1.info", "bbobexp_f8.info"]
    rows = bbob.read_summary(path)
    assert len(rows) == 2 * 2 * 2 * 51  # algos x functions x instances x targets
    runs: dict[tuple, list] = {}
    for r in rows:
        runs.setdefault((r["algo"], r["function"], r["dim"], r["instance"]), []).append(r)
    for key, rr in runs.items():
        targets = [r["target"] for r in rr]
        evals = [r["evals"] for r in rr]
        np.testing.assert_allclose(targets, TARGETS, rtol=1e-9)
        assert all(a <= b for a, b in zip(evals, evals[1:])), key  # harder targets take at least as long
        assert all(e <= 150 * 2 or math.isinf(e) for e in evals), key
    # sphere 2-D: both reach 1e-8 well within 300 evaluations; the first target is hit at once
    for algo in ("cma_es", "pycma"):
        assert runs[(algo, 1, 2, 1)][-1]["evals"] < 300
        assert runs[(algo, 1, 2, 1)][0]["evals"] <= 10


@pytest.mark.usefixtures("coco")
def test_rerun_replaces_only_its_algorithm(tmp_path):
    bbob.run(tiny(), tmp_path)
    bbob.run(tiny(algos=("xnes",), functions=(1,)), tmp_path)
    rows = read_rows(tmp_path / "summary.csv")
    algos = {r[0] for r in rows}
    assert algos == {"cma_es", "pycma", "xnes"}
    assert sum(r[0] == "xnes" for r in rows) == 2 * 51
    bbob.run(tiny(algos=("xnes",), functions=(1,)), tmp_path)  # again: no duplicate rows, no exdata-001
    assert sum(r[0] == "xnes" for r in read_rows(tmp_path / "summary.csv")) == 2 * 51
    assert sorted(p.name for p in (tmp_path / "exdata").iterdir()) == ["cma_es", "pycma", "xnes"]


@pytest.mark.usefixtures("coco")
def test_runs_are_deterministic(tmp_path):
    a = bbob.run(tiny(algos=("xnes", "pycma_bipop"), functions=(8,)), tmp_path / "a")
    b = bbob.run(tiny(algos=("xnes", "pycma_bipop"), functions=(8,)), tmp_path / "b")
    assert read_rows(a) == read_rows(b)


@pytest.mark.usefixtures("coco")
def test_no_restart_protocol_uses_single_run(tmp_path):
    cfg = tiny(algos=("cma_es",), functions=(15,), restarts="none", budget_multiplier=5000)
    rows = bbob.read_summary(bbob.run(cfg, tmp_path))
    assert rows and all(r["algo"] == "cma_es" for r in rows)


@pytest.mark.usefixtures("coco")
def test_unknown_algorithm_fails_or_is_skipped(tmp_path, capsys):
    with pytest.raises(KeyError, match="unknown algorithm"):
        bbob.run(tiny(algos=("cma_ess",)), tmp_path)
    bbob.run(tiny(algos=("cma_ess", "cma_es"), functions=(1,), skip_unavailable=True), tmp_path)
    assert "skipping 'cma_ess'" in capsys.readouterr().err
    assert {r["algo"] for r in bbob.read_summary(tmp_path / "summary.csv")} == {"cma_es"}


@pytest.mark.usefixtures("coco")
def test_cli(tmp_path, capsys):
    from benchmarks.cli import main

    rc = main(["bbob", "smoke", "--out", str(tmp_path), "--algos", "cma_es", "--functions", "1",
               "--dimensions", "2", "--budget-multiplier", "50", "--no-postprocess", "-q"])  # fmt: skip
    assert rc == 0 and "summary.csv" in capsys.readouterr().out
    assert len(read_rows(tmp_path / "summary.csv")) == 2 * 51


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning")  # cocopp: "less than 15 instances", "not consistent"
@pytest.mark.usefixtures("coco")
def test_cocopp_postprocessing_makes_ert_and_ecdf_figures(tmp_path):
    bbob.run(tiny(functions=(1,), postprocess=True), tmp_path)
    figs = [p.name for p in (tmp_path / "ppdata").rglob("*") if p.suffix in (".svg", ".png")]
    assert any(n.startswith("pprldmany") for n in figs), figs  # ECDF
    assert any(n.startswith("ppfigs") for n in figs), figs  # ERT vs dimension


@pytest.mark.usefixtures("coco")
def test_bbob_evals_benchmark_script_runs(capsys):
    from benchmarks.perf import bbob_evals

    evals, best = bbob_evals.run_one("cma_es", 1, 2, seed=0, budget=2000)
    assert evals < 2000 and best <= 1e-8
    assert bbob_evals.main(["--algos", "xnes", "--functions", "1", "--dim", "2", "--seeds", "1"]) == 0
    out = capsys.readouterr().out
    assert "| f1 sphere |" in out and "pycma" in out


@pytest.mark.usefixtures("coco")
def test_a_crashing_optimizer_ends_only_its_run(tmp_path, capsys, monkeypatch):
    from algos.xnes import XNES

    calls = {"n": 0}
    orig = XNES._tell

    def flaky(self, X, f):
        calls["n"] += 1
        if calls["n"] == 3:
            raise FloatingPointError("boom")
        return orig(self, X, f)

    monkeypatch.setattr(XNES, "_tell", flaky)
    rows = bbob.read_summary(bbob.run(tiny(algos=("xnes",), functions=(1,)), tmp_path))
    assert "failed after" in capsys.readouterr().err
    assert len(rows) == 2 * 51  # both instances still have their rows
    first = [r for r in rows if r["instance"] == 1]
    assert first[0]["evals"] < math.inf and first[-1]["evals"] == math.inf  # early hits kept, then stopped


@pytest.mark.usefixtures("coco")
def test_the_track_runs_through_the_runner_into_the_store(tmp_path):
    """Every problem of every algorithm is one runner run (protocol "coco") in the store; summary.csv
    is derived from the stored first hits; a rerun of an algorithm replaces its runs, others stay."""
    import json

    from benchmarks.runner.store import Store

    db = tmp_path / "shared.sqlite"
    bbob.run(tiny(), tmp_path / "out", db=db)
    assert (tmp_path / "exdata" / "cma_es").is_dir()  # the observer data lies beside the store
    with Store(db) as store:
        runs = store.runs("bbob")
        assert sorted({r["algo"] for r in runs}) == ["cma_es", "pycma"] and len(runs) == 2 * 2 * 2
        assert {r["task_id"] for r in runs} == {"bbob/f1-d2-i1", "bbob/f1-d2-i2", "bbob/f8-d2-i1", "bbob/f8-d2-i2"}
        assert all(json.loads(r["config_json"])["protocol"] == "coco" and r["budget"] == 300 for r in runs)
        frame = bbob.store_frame(store)
    csv_rows = read_rows(tmp_path / "out" / "summary.csv")
    assert len(csv_rows) == len(frame) == 2 * 2 * 2 * 51
    bbob.run(tiny(algos=("cma_es",), functions=(1,)), tmp_path / "out", db=db)
    with Store(db) as store:
        runs = store.runs("bbob")
    assert sum(r["algo"] == "cma_es" for r in runs) == 2 and sum(r["algo"] == "pycma" for r in runs) == 4


def test_the_default_protocol_keeps_the_run_hashes():
    """The trial protocol field enters a run's settings only when it is not the default."""
    from dataclasses import replace

    specs = bbob.trial_specs(AlgoEntry("cma_es"), tiny(functions=(1,), instances=(1,)))
    assert specs[0].protocol == "coco" and specs[0].settings()["protocol"] == "coco"
    plain = replace(specs[0], protocol="")
    assert "protocol" not in plain.settings() and plain.config_hash != specs[0].config_hash
