"""Voronoi evader and comm-protocol throughput: batched numpy vs per-env scipy, measured in the same run.

Run from the repository root::

    python -m benchmarks.perf.evader_bench [--seconds 0.3]

The evader baseline is the per-env Qhull oracle of ``tests/test_evader_oracle.py`` (``scipy.spatial.Voronoi``
of the mirrored point set, one call per env copy; the original code additionally used shapely per
call). The protocol baseline runs the same function once per env copy. Alternating blocks, CPU time;
writes ``benchmarks/perf/results/evader_bench.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from benchmarks.perf.record import Recorder, Side, format_rows
from swarm_envs.communication import evader_path_lengths
from swarm_envs.evader import voronoi_direction

ROOT = Path(__file__).resolve().parents[2]

WORLD = 100.0


def _load_oracle() -> Callable[..., np.ndarray]:
    path = ROOT / "tests" / "test_evader_oracle.py"
    if not path.exists():
        raise SystemExit(f"baseline oracle not found at {path}; run from a source checkout")
    if str(path.parent) not in sys.path:  # the oracle imports the tests' golden_data helper
        sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location("_evader_oracle", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.oracle_direction


def _block(fn: Callable[[], object], seconds: float, side: Side, work: float) -> None:
    """Calls of ``fn`` for ``seconds`` of wall time as one block (``work`` units per call)."""
    calls, w0, c0 = 0, time.perf_counter(), time.process_time()
    while calls == 0 or time.perf_counter() - w0 < seconds:
        fn()
        calls += 1
    side.add(calls * work, time.perf_counter() - w0, time.process_time() - c0)


def _compare(rec: Recorder, key: str, label: str, ours: Callable[[], object], base: Callable[[], object],
             n_env: int, seconds: float, base_label: str, blocks: int = 5) -> dict:  # fmt: skip
    """Alternating blocks of ``ours`` and ``base`` after one warm-up call each; one record row."""
    ours(), base()
    o, b = Side(f"batched numpy, {label}", "env copies"), Side(base_label, "env copies")
    for _ in range(blocks):
        _block(ours, seconds / blocks, o, n_env)
        _block(base, seconds / blocks, b, n_env)
    return rec.add(key, f"{label}: batched vs per-env", o, b, headline=key in HEADLINE,
                   equal_work=f"the same {n_env} env copies' inputs per call on both sides, the same answers "
                   "(asserted to 1e-9 before timing)")  # fmt: skip


#: rows shown in README's table
HEADLINE = ("evader_torus_global_N10_E32",)


def bench_evader(seconds: float, oracle: Callable[..., np.ndarray], rec: Recorder) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    for torus, radius, label in ((True, 100 * np.sqrt(2), "torus, global"), (True, 20.0, "torus, d_o=20")):
        for n in (10, 20):
            for n_env in (1, 32):
                e = rng.uniform(0, WORLD, (n_env, 2))
                p = rng.uniform(0, WORLD, (n_env, n, 2))

                def ours(e=e, p=p, torus=torus, radius=radius) -> np.ndarray:
                    return voronoi_direction(e, p, obs_radius=radius, world_size=WORLD, torus=torus)

                def base(e=e, p=p, torus=torus, radius=radius) -> list:
                    return [oracle(e[i], p[i], radius, torus=torus) for i in range(len(e))]

                np.testing.assert_allclose(ours(), np.array(base()), atol=1e-9)  # same answers
                key = f"evader_{label.replace(', ', '_').replace('=', '')}_N{n}_E{n_env}"
                rows.append(_compare(rec, key, f"Voronoi evader ({label}), N={n}, E={n_env}", ours, base, n_env,
                                     seconds, "per-env scipy Qhull oracle (tests/test_evader_oracle.py)"))
    return rows


def bench_protocols(seconds: float, rec: Recorder) -> list[dict]:
    rows = []
    rng = np.random.default_rng(1)
    n = 20
    for n_env in (1, 32):
        pos = rng.uniform(0, WORLD, (n_env, n, 2))
        ev = rng.uniform(0, WORLD, (n_env, 2))
        dist = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
        de = np.linalg.norm(pos - ev[:, None], axis=-1)
        adj = (dist < 40) & ~np.eye(n, dtype=bool)
        obs = de < 20

        def ours(dist=dist, adj=adj, de=de, obs=obs) -> np.ndarray:
            return evader_path_lengths(dist, adj, de, obs)

        def base(dist=dist, adj=adj, de=de, obs=obs) -> list:
            return [
                evader_path_lengths(dist[i : i + 1], adj[i : i + 1], de[i : i + 1], obs[i : i + 1])
                for i in range(len(dist))
            ]

        np.testing.assert_allclose(ours(), np.concatenate(base()), atol=1e-9)
        rows.append(_compare(rec, f"shortest_path_N{n}_E{n_env}", f"evader shortest path (d_c=40, d_o=20), "
                             f"N={n}, E={n_env}", ours, base, n_env, seconds, "one call per env copy"))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.3, help="timing budget per measurement")
    args = parser.parse_args(argv)
    oracle = _load_oracle()
    rec = Recorder("evader_bench", "benchmarks.perf.evader_bench", argv)
    print(f"{os.cpu_count()} CPUs, 1-min load average {rec.load_before[0]:.1f} at start\n")
    print(format_rows(bench_evader(args.seconds, oracle, rec) + bench_protocols(args.seconds, rec)))
    rec.write()


if __name__ == "__main__":
    main()
