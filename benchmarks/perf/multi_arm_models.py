"""Thesis Table 6.1 beside the measured time per iteration: surrogate sizes for n arms x 15 parameters.

For n = 4, 8, 16 arms (60, 120, 240 parameters) the number of surrogate coefficients of each model
kind (linear, diagonal, block-diagonal with one 15-block per arm, full; thesis Table 6.1), and the
measured optimizer time per iteration (ask + tell, no episodes) of factorized CAS-MORE (block
model) and CAS-MORE (full model) with 64 samples per iteration and their default reward buffers
(1.5 x the model's coefficients), on a random quadratic objective once each buffer is full enough
for its richest model. One BLAS thread. Both timings come from the same run (compare them, not
numbers from other runs); where both run, ``benchmarks/perf/results/multi_arm_models.json`` records
them (:mod:`benchmarks.perf.record`)::

    python -m benchmarks.perf.multi_arm_models [--arms 4 8] [--iters 3] [--skip-full 8 16]
"""

from __future__ import annotations

import argparse
import time

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported (the timings are of one BLAS thread)
    one_blas_thread()

import numpy as np

import registry
from algos.more.surrogate import n_parameters
from benchmarks.perf.record import Recorder, Side, format_rows

BLOCK = 15  # ProMP parameters per arm (3 basis x 5 joints)
POPSIZE = 64


def table_6_1(n_arms: int) -> dict[str, int]:
    """Coefficients of each surrogate kind for ``n_arms`` blocks of 15 (Table 6.1's columns)."""
    dim = BLOCK * n_arms
    blocks = [BLOCK] * n_arms
    return {
        "dim": dim,
        "linear": n_parameters(dim, "linear"),
        "diag": n_parameters(dim, "diag"),
        "block": n_parameters(dim, "block", blocks),
        "full": n_parameters(dim, "full"),
    }


def time_iterations(name: str, n_arms: int, iters: int, seed: int = 0) -> tuple[Side, str]:
    """``iters`` timed ask+tell iterations (one block each, objective excluded) once the buffer holds
    the richest model's data; returns the side and the model kind in use."""
    dim = BLOCK * n_arms
    hyper = {"preset": "episodic", "popsize": POPSIZE}
    if name == "factorized_more":
        hyper["blocks"] = [BLOCK] * n_arms
    opt = registry.make_optimizer(name, dim, x0=np.zeros(dim), sigma0=1.0, seed=seed, **hyper)
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(dim, dim)) / dim
    h = a @ a.T + np.eye(dim)

    def f(x: np.ndarray) -> np.ndarray:
        return -np.einsum("ki,ij,kj->k", x - 1.0, h, x - 1.0)

    buffer = int(getattr(opt.hp, "buffer_size", POPSIZE))
    warm = -(-buffer // POPSIZE)  # iterations until the buffer is full
    side = Side(f"{name} ask + tell, {n_arms} arms ({dim}-D)", "iterations")
    for i in range(warm + iters):
        t0, c0 = time.perf_counter(), time.process_time()
        x = opt.ask()
        t1, c1 = time.perf_counter(), time.process_time()
        fx = f(x)
        t2, c2 = time.perf_counter(), time.process_time()
        opt.tell(x, fx)
        t3, c3 = time.perf_counter(), time.process_time()
        if i >= warm:
            side.add(1, (t1 - t0) + (t3 - t2), (c1 - c0) + (c3 - c2))
    return side, str(getattr(opt, "last_model_kind", "") or "")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", type=int, nargs="+", default=[4, 8, 16])
    p.add_argument("--iters", type=int, default=3, help="timed iterations after the buffer is full")
    p.add_argument("--skip-full", type=int, nargs="*", default=[8, 16], help="arm counts without the full-model timing")
    p.add_argument("--skip-block", type=int, nargs="*", default=[16], help="arm counts without the block timing")
    args = p.parse_args(argv)
    rec = Recorder("multi_arm_models", "benchmarks.perf.multi_arm_models", argv)
    print("| arms | dim(μ) | lin | diag | block | full | factorized CAS-MORE ms/iter (CPU) | CAS-MORE (full) ms/iter |")
    print("|---|---|---|---|---|---|---|---|")
    for n in args.arms:
        sizes = table_6_1(n)
        kinds: dict[str, str] = {}
        block = full = None
        if n not in args.skip_block:
            block, kinds["factorized_more"] = time_iterations("factorized_more", n, args.iters)
        if n not in args.skip_full:
            full, kinds["cas_more"] = time_iterations("cas_more", n, args.iters)
        cells = ["not run" if s is None else f"{1e3 * sum(s.cpu_s) / len(s.cpu_s):.1f}" for s in (block, full)]
        print(f"| {n} | {sizes['dim']} | {sizes['linear']} | {sizes['diag']} | {sizes['block']} | {sizes['full']} "
              f"| {cells[0]} | {cells[1]} |", flush=True)  # fmt: skip
        if block is not None and full is not None:
            rec.add(f"block_vs_full_{n}_arms", f"thesis Table 6.1: factorized (block) vs full-model CAS-MORE, {n} arms "
                    f"= {sizes['dim']}-D, {POPSIZE} samples", block, full, paired=False, headline=False,
                    equal_work=f"one ask + tell per unit on both sides ({POPSIZE} samples, objective excluded), "
                    f"buffers full; models of {sizes['block']} vs {sizes['full']} coefficients",
                    extra={"table_6_1": sizes, "model_kind_in_use": kinds})  # fmt: skip
    if rec.rows:
        print(format_rows(rec.rows))
        rec.write()


if __name__ == "__main__":
    main()
