"""IQM and stratified bootstrap CIs against rliable on fixed arrays; curve grids; BBOB ECDFs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rliable import library as rly
from rliable import metrics

from benchmarks.bbob.summary import read_frame
from benchmarks.report.data import curve_matrix, row_value
from benchmarks.report.ecdf import ecdfs
from benchmarks.report.stats import Estimate, iqm_ci, iqm_curve, iqm_per_frame, trimmed_iqm

FIXED = np.array([3.0, -1.0, 7.5, 0.25, 2.0, 10.0, -4.0, 1.5, 6.0, 0.0, 8.0, 2.5])


def test_iqm_matches_hand_computation_and_rliable() -> None:
    # 12 runs: IQM = mean of the middle 6 sorted values
    middle = np.sort(FIXED)[3:9]
    est = iqm_ci({"a": FIXED}, reps=1000, seed=3)["a"]
    assert est.value == pytest.approx(middle.mean()) and est.n == 12
    # rliable itself draws its bootstrap indices from the global RNG: seed it the same way, then restore it
    saved = np.random.get_state()
    try:
        np.random.seed(3)
        point, interval = rly.get_interval_estimates(
            {"a": FIXED[:, None]}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=1000
        )
    finally:
        np.random.set_state(saved)
    assert est.value == pytest.approx(point["a"][0])
    assert (est.low, est.high) == pytest.approx((interval["a"][0, 0], interval["a"][1, 0]))
    assert est.low < est.value < est.high
    assert iqm_ci({"a": FIXED}, reps=1000, seed=4)["a"].low != est.low  # the seed matters


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=40))
def test_trimmed_iqm_equals_rliable_aggregate_iqm(values: list[float]) -> None:
    arr = np.array(values)
    assert trimmed_iqm(arr[:, None])[0] == pytest.approx(metrics.aggregate_iqm(arr), rel=1e-12, abs=1e-9)


def test_iqm_drops_nan_and_empty_and_negates() -> None:
    out = iqm_ci({"a": np.array([1.0, np.nan, 3.0, 5.0]), "b": np.array([np.nan])}, reps=200)
    assert set(out) == {"a"} and out["a"].n == 3
    e = Estimate(1.0, 0.5, 2.0, 4)
    assert e.negated() == Estimate(-1.0, -2.0, -0.5, 4)


def test_curve_iqm_per_frame_matches_rliable_metric() -> None:
    rng = np.random.default_rng(0)
    scores = rng.normal(size=(9, 1, 7))
    expected = [metrics.aggregate_iqm(scores[..., f]) for f in range(7)]
    np.testing.assert_allclose(iqm_per_frame(scores), expected)
    mid, lo, hi = iqm_curve({"a": scores[:, 0, :]}, reps=300, seed=1)["a"]
    np.testing.assert_allclose(mid, expected)
    assert np.all(lo <= mid + 1e-12) and np.all(mid <= hi + 1e-12) and np.any(hi > lo)


def test_curve_matrix_step_semantics() -> None:
    run_a = [{"evaluations": e, "m": v} for e, v in [(10, 1.0), (20, None), (30, 3.0)]]
    run_b = [{"evaluations": e, "m": v} for e, v in [(5, 0.0), (15, 2.0)]]
    grid, values = curve_matrix([run_a, run_b, [{"evaluations": 1, "m": None}]], "m", n_points=5)
    np.testing.assert_allclose(grid, [10, 15, 20, 25, 30])
    np.testing.assert_allclose(values, [[1, 1, 1, 1, 3], [0, 2, 2, 2, 2]])  # b holds its final value
    assert curve_matrix([], "m")[1].size == 0
    # task metrics logged in "extra" are addressed as "extra.<name>"
    run_c = [{"evaluations": 4, "extra": {"depth": 0.5}}, {"evaluations": 8, "extra": {}}]
    assert row_value(run_c[0], "extra.depth") == 0.5 and row_value(run_c[1], "extra.depth") is None
    grid, values = curve_matrix([run_c], "extra.depth", n_points=3)
    np.testing.assert_allclose(grid, [4.0])
    np.testing.assert_allclose(values, [[0.5]])


def test_ecdf_from_summary(tmp_path: Path) -> None:
    targets = 10.0 ** (2 - 0.2 * np.arange(51))
    lines = ["algo,function,dim,instance,target,evals"]
    for inst in (1, 2):
        for k, t in enumerate(targets):
            lines.append(f"A,1,5,{inst},{t},{(k + 1) * 10 if k < 40 else 'inf'}")
            lines.append(f"B,1,5,{inst},{t},{'inf' if k else 50}")
    p = tmp_path / "summary.csv"
    p.write_text("\n".join(lines) + "\n")
    df = read_frame(p)
    e = ecdfs(df, 5)
    assert e["A"].total == 102 and e["A"].runs == 2 and e["A"].final == pytest.approx(80 / 102)
    assert e["B"].final == pytest.approx(2 / 102) and e["B"].x.tolist() == [10.0, 10.0]
    assert e["A"].x[0] == 2.0 and np.all(np.diff(e["A"].x) >= 0)
    assert e["A"].fraction()[-1] == pytest.approx(e["A"].final)
    bad = tmp_path / "bad.csv"
    bad.write_text("algo,function\nA,1\n")
    with pytest.raises(ValueError, match=r"missing column\(s\) \['dim', 'instance', 'target', 'evals'\]"):
        read_frame(bad)
