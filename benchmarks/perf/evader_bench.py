"""Voronoi evader and comm-protocol throughput: batched numpy vs per-env scipy, measured in the same run.

Run either way (from the repository root)::

    python -m benchmarks.perf.evader_bench [--seconds 0.3]
    python benchmarks/perf/evader_bench.py [--seconds 0.3]

The evader baseline is the per-env Qhull oracle of ``tests/test_evader_oracle.py`` (``scipy.spatial.Voronoi``
of the mirrored point set, one call per env copy; the original code additionally used shapely, ≈2–2.7 ms per
call). The protocol baseline runs one ``scipy.sparse.csgraph.dijkstra`` per env copy. Prints a Markdown table.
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

ROOT = Path(__file__).resolve().parents[2]
if __package__ in (None, ""):  # plain-script use: make the repository importable
    sys.path.insert(0, str(ROOT))

from swarm_envs.communication import evader_path_lengths  # noqa: E402
from swarm_envs.evader import voronoi_direction  # noqa: E402

WORLD = 100.0


def _load_oracle() -> Callable[..., np.ndarray]:
    path = ROOT / "tests" / "test_evader_oracle.py"
    if not path.exists():
        raise SystemExit(f"baseline oracle not found at {path}; run from a source checkout")
    spec = importlib.util.spec_from_file_location("_evader_oracle", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.oracle_direction


def _ms_per_call(fn: Callable[[], object], seconds: float, repeats: int = 5) -> float:
    """Best of ``repeats`` blocks of ``seconds / repeats`` each (robust to load from other processes)."""
    fn()  # warm-up
    best = np.inf
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= seconds / repeats:
                break
        best = min(best, 1e3 * elapsed / calls)
    return best


def bench_evader(seconds: float, oracle: Callable[..., np.ndarray]) -> list[str]:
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
                t_ours, t_base = _ms_per_call(ours, seconds), _ms_per_call(base, seconds)
                rows.append(
                    f"| evader ({label}) | {n} | {n_env} | {t_ours:.3f} | {1e3 * t_ours / n_env:.1f} "
                    f"| {t_base:.3f} | {t_base / t_ours:.1f}× |"
                )
    return rows


def bench_protocols(seconds: float) -> list[str]:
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

        t_ours, t_base = _ms_per_call(ours, seconds), _ms_per_call(base, seconds)
        rows.append(
            f"| shortest path (d_c=40, d_o=20) | {n} | {n_env} | {t_ours:.3f} | {1e3 * t_ours / n_env:.1f} "
            f"| {t_base:.3f} | {t_base / t_ours:.1f}× |"
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.3, help="timing budget per measurement")
    args = parser.parse_args(argv)
    oracle = _load_oracle()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{os.cpu_count()} CPUs, 1-min load average {load:.1f} at start (shared machines inflate both columns)\n")
    print("| call | N | E | batched ms/call | µs/env | per-env scipy ms/call | speed-up |")
    print("|---|---|---|---|---|---|---|")
    for row in bench_evader(args.seconds, oracle) + bench_protocols(args.seconds):
        print(row)


if __name__ == "__main__":
    main()
