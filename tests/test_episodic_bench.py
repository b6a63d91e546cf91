"""Smoke test of the episodic perf benchmark (tiny measurement windows; not a timing test)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from benchmarks.perf import episodic_bench
from episodic_envs.tasks.hole_reacher import HoleReacherEnv, HoleReacherProMPEnv

ROOT = Path(__file__).resolve().parents[1]


def test_reference_loop_is_the_same_physics() -> None:
    for kwargs in (dict(), dict(config="fancy"), dict(control="torque")):
        env, twin = HoleReacherProMPEnv(**kwargs), HoleReacherEnv(**kwargs)
        params = np.random.default_rng(0).normal(scale=0.4, size=env.param_dim)
        fast = env.evaluate(params[None], seeds=[3])["return"][0]
        assert abs(episodic_bench.reference_episode(env, twin, params, 3) - fast) < 1e-4 * (1 + abs(fast))


def test_bench_rows_and_table() -> None:
    rows = episodic_bench.bench(min_time=0.0, k=4)
    assert [r["task"] for r in rows] == list(episodic_bench.TASKS)
    assert all(r["kbatch"] > 0 and r["reference"] > 0 for r in rows)
    text = episodic_bench.table(rows, 4)
    assert text.count("\n") == len(rows) + 1 and "K=4" in text


def test_runs_as_plain_script() -> None:
    script = ROOT / "benchmarks" / "perf" / "episodic_bench.py"
    res = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0 and "--quick" in res.stdout
