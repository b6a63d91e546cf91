"""Time per iteration (ask + tell, cheap objective) of every registered black-box optimizer vs pycma.

Not a timed test. Each optimizer runs on the sphere (negated: the zoo maximises) at n = 10 and
n = 40; the baseline, measured in the same process, is pycma's ``CMAEvolutionStrategy`` driven
directly (ask, evaluate, tell, with its logging off), re-measured right before each optimizer so
that each ratio compares timings taken under the same machine load. Warm-up iterations (up to
``--warmup`` or 1/3 of the time budget) fill the sample buffers of the model-based optimizers
first; then at least ``--min-iters`` iterations or ``--seconds`` of wall-clock time are timed. Run as a script or with
``-m`` it sets ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1`` unless they are set (on a
busy 2-core machine multi-threaded BLAS on small matrices stalls for milliseconds). Prints a
Markdown table::

    python -m benchmarks.perf.optim_bench                 # every registered optimizer, n = 10, 40
    python -m benchmarks.perf.optim_bench --algos cas_more,cma_es --dims 10 --seconds 2
    python benchmarks/perf/optim_bench.py ...             # the same, as a plain script
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

if __name__ == "__main__":  # single-threaded BLAS (unless set): stable timings on a shared machine
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

if __package__ in (None, ""):  # run as a plain script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import numpy as np

import registry


def _sphere(X: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", X, X)


def _time_loop(step: Callable[[], None], seconds: float, min_iters: int, warmup: int) -> tuple[float, int]:
    """Mean seconds per ``step`` after warm-up; returns (seconds per iteration, timed iterations)."""
    t_end = time.perf_counter() + seconds / 3
    for _ in range(warmup):
        step()
        if time.perf_counter() > t_end:
            break
    n, t0 = 0, time.perf_counter()
    while n < min_iters or time.perf_counter() - t0 < seconds:
        step()
        n += 1
    return (time.perf_counter() - t0) / n, n


def time_pycma(dim: int, seconds: float, min_iters: int, warmup: int, seed: int = 0) -> tuple[float, int]:
    """The baseline: pycma itself, minimising the sphere."""
    import cma

    es = cma.CMAEvolutionStrategy(
        np.ones(dim), 0.5, {"seed": seed + 1, "verbose": -9, "verb_log": 0, "verb_disp": 0, "tolfun": 0, "tolx": 0}
    )
    state = np.random.get_state()  # pycma seeds the global RNG; keep the process state as it was

    def step() -> None:
        X = es.ask()
        es.tell(X, list(_sphere(np.asarray(X))))

    try:
        return _time_loop(step, seconds, min_iters, warmup)
    finally:
        np.random.set_state(state)


def time_zoo(name: str, dim: int, seconds: float, min_iters: int, warmup: int, seed: int = 0) -> tuple[float, int]:
    """One registered optimizer (restarted from scratch if it stops, which the sphere can cause)."""
    hyper = {"blocks": [dim // 2, dim - dim // 2]} if name == "factorized_more" else {}

    def fresh():
        return registry.make_optimizer(name, dim, x0=np.ones(dim), sigma0=0.5, seed=seed, **hyper)

    holder = [fresh()]

    def step() -> None:
        opt = holder[0]
        if opt.stop():
            holder[0] = opt = fresh()
        X = opt.ask()
        opt.tell(X, -_sphere(X))

    return _time_loop(step, seconds, min_iters, warmup)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", default=None, help="comma-separated registered names (default: all black-box)")
    p.add_argument("--dims", default="10,40")
    p.add_argument("--seconds", type=float, default=1.5, help="timed wall-clock per optimizer and dimension")
    p.add_argument("--min-iters", type=int, default=3)
    p.add_argument("--warmup", type=int, default=100, help="at most this many warm-up iterations")
    args = p.parse_args(argv)
    names = args.algos.split(",") if args.algos else registry.list_algos("blackbox")
    dims = [int(d) for d in args.dims.split(",")]
    print(
        "| optimizer | n | popsize | ms / iteration | pycma ms / iteration (just before) | × pycma | timed iterations |"
    )
    print("|---|---|---|---|---|---|---|")
    for dim in dims:
        base, nb = time_pycma(dim, args.seconds, args.min_iters, args.warmup)
        pop = 4 + int(3 * np.log(dim))
        print(f"| pycma (baseline) | {dim} | {pop} | {1e3 * base:.3f} | {1e3 * base:.3f} | 1.00 | {nb} |", flush=True)
        for name in names:
            try:
                base, _ = time_pycma(dim, args.seconds / 2, args.min_iters, args.warmup)
                sec, n = time_zoo(name, dim, args.seconds, args.min_iters, args.warmup)
                pop = registry.make_optimizer(
                    name, dim, **({"blocks": [dim // 2, dim - dim // 2]} if name == "factorized_more" else {})
                ).popsize
                row = f"| {name} | {dim} | {pop} | {1e3 * sec:.3f} | {1e3 * base:.3f} | {sec / base:.2f} | {n} |"
                print(row, flush=True)
            except Exception as exc:  # a broken or missing optimizer must not hide the others
                print(f"| {name} | {dim} | – | failed: {type(exc).__name__}: {exc} | – | – | – |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
