"""Time per iteration (ask + tell, cheap objective) of every registered black-box optimizer vs pycma.

Not a timed test. Each optimizer runs on the sphere (negated: the zoo maximises) at n = 10 and
n = 40; the baseline, measured in the same process, is pycma's ``CMAEvolutionStrategy`` driven
directly (ask, evaluate, tell, with its logging off). Warm-up iterations (up to ``--warmup`` or
1/3 of the time budget) fill the sample buffers of the model-based optimizers first; then
``--blocks`` alternating blocks of pycma and the optimizer are timed (``--seconds`` in all) and
the table reports the medians and the median of the per-block ratios, so that each ratio compares
timings taken under the same machine load. Both are restarted from scratch when they stop. Run, it
sets ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1`` unless they are set
(:func:`benchmarks.perf.one_blas_thread`: on a busy 2-core machine multi-threaded BLAS on small
matrices stalls for milliseconds). Prints a Markdown table::

    python -m benchmarks.perf.optim_bench                 # every registered optimizer, n = 10, 40
    python -m benchmarks.perf.optim_bench --algos cas_more,cma_es --dims 10 --seconds 2
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported: stable timings on a shared machine
    one_blas_thread()

import numpy as np

import registry
from benchmarks.perf.record import Recorder, Side, format_rows

#: optimizers whose rows go into README's table (the others are in the record)
HEADLINE = ("cas_more",)


def _sphere(X: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", X, X)


def _warm_up(step: Callable[[], None], seconds: float, warmup: int) -> None:
    t_end = time.perf_counter() + seconds
    for _ in range(warmup):
        step()
        if time.perf_counter() > t_end:
            break


def _time_block(step: Callable[[], None], seconds: float, min_iters: int) -> tuple[float, float, int]:
    """(wall s, CPU s, steps) of at least ``min_iters`` calls of ``step`` and ``seconds`` of wall time."""
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while n < min_iters or time.perf_counter() - t0 < seconds:
        step()
        n += 1
    return time.perf_counter() - t0, time.process_time() - c0, n


def _restarting(fresh: Callable[[], Any], tell: Callable[[Any, Any], None]) -> Callable[[], None]:
    """One ask/evaluate/tell per call of the optimizer made by ``fresh``, remade when it stops."""
    holder = [fresh()]

    def step() -> None:
        opt = holder[0]
        if opt.stop():
            holder[0] = opt = fresh()
        tell(opt, opt.ask())

    return step


def pycma_stepper(dim: int, seed: int = 0) -> Callable[[], None]:
    """The baseline: one ask/evaluate/tell of pycma itself, minimising the sphere (restarted if it stops)."""
    import cma

    opts = {"seed": seed + 1, "verbose": -9, "verb_log": 0, "verb_disp": 0, "tolfun": 0, "tolx": 0}

    def fresh():
        state = np.random.get_state()  # pycma seeds the global RNG; keep the process state as it was
        try:
            return cma.CMAEvolutionStrategy(np.ones(dim), 0.5, opts)
        finally:
            np.random.set_state(state)

    return _restarting(fresh, lambda es, X: es.tell(X, list(_sphere(np.asarray(X)))))


def _hyper(name: str, dim: int) -> dict[str, Any]:
    """Settings the benchmark needs beyond the defaults (factorized MORE: two blocks)."""
    return {"blocks": [dim // 2, dim - dim // 2]} if name == "factorized_more" else {}


def zoo_stepper(name: str, dim: int, seed: int = 0) -> Callable[[], None]:
    """One ask/evaluate/tell of a registered optimizer (restarted from scratch if it stops)."""
    return _restarting(
        lambda: registry.make_optimizer(name, dim, x0=np.ones(dim), sigma0=0.5, seed=seed, **_hyper(name, dim)),
        lambda opt, X: opt.tell(X, -_sphere(X)),
    )


def compare(name: str, dim: int, seconds: float, min_iters: int, warmup: int, blocks: int) -> tuple[Side, Side]:
    """Interleaved timing of ``name`` and pycma: ``blocks`` alternating blocks of each after warm-up.

    Returns the (optimizer, pycma) sides, iterations as the work. Interleaving makes each per-block
    ratio compare timings under the same load.
    """
    pycma, zoo = pycma_stepper(dim), zoo_stepper(name, dim)
    _warm_up(pycma, seconds / 3, warmup)
    _warm_up(zoo, seconds / 3, warmup)
    per = seconds / blocks
    ours, base = Side(f"{name} ask + tell", "iterations"), Side("pycma CMAEvolutionStrategy ask + tell", "iterations")
    for _ in range(blocks):
        w, c, n = _time_block(pycma, per / 2, min_iters)
        base.add(n, w, c)
        w, c, n = _time_block(zoo, per, min_iters)
        ours.add(n, w, c)
    return ours, base


def surrogate_floor(dim: int, seconds: float = 1.0, seed: int = 0) -> tuple[float, int, int, int]:
    """Milliseconds of the two products every exact update of CAS-MORE's full quadratic model needs.

    With ``p = 1 + n(n+3)/2`` model parameters, the Table B.1 buffer ``Q = 1.5 p`` and population ``K``,
    replacing ``K`` of the buffer's rows changes the normal equations by rank ``2K``; keeping their
    inverse exact costs at least ``M⁻¹Zᵀ`` (``p × p`` by ``p × 2K``) and the rank-``2K`` correction
    of ``M⁻¹`` (what :class:`algos.more.surrogate.IncrementalSurrogate` does). Timed here on random
    data of those sizes. Returns (ms, p, Q, K).
    """
    from scipy.linalg.blas import dgemm

    from algos.more.params import CASMOREParams

    hp = CASMOREParams.create(dim)
    p, q, k = 1 + dim * (dim + 3) // 2, int(hp.buffer_size), int(hp.popsize)
    rng = np.random.default_rng(seed)
    minv = np.asfortranarray(np.linalg.inv(np.cov(rng.standard_normal((p, q))) + np.eye(p)))
    Z = rng.standard_normal((2 * k, p))
    S = np.eye(2 * k) * 1e-9

    def step() -> None:
        Y = minv @ Z.T
        dgemm(-1.0, Y, S @ Y.T, beta=1.0, c=minv, overwrite_c=1)

    step()
    w, _, n = _time_block(step, seconds, 3)
    return 1e3 * w / n, p, q, k


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", default=None, help="comma-separated registered names (default: all black-box)")
    p.add_argument("--dims", default="10,40")
    p.add_argument("--seconds", type=float, default=3.0, help="timed wall-clock per optimizer and dimension")
    p.add_argument("--blocks", type=int, default=7, help="interleaved blocks (optimizer, pycma) per measurement")
    p.add_argument("--min-iters", type=int, default=3)
    p.add_argument("--warmup", type=int, default=100, help="at most this many warm-up iterations")
    p.add_argument(
        "--floor", action="store_true", help="also time the exact full-model update alone (see surrogate_floor)"
    )
    args = p.parse_args(argv)
    names = args.algos.split(",") if args.algos else registry.list_algos("blackbox")
    dims = [int(d) for d in args.dims.split(",")]
    rec = Recorder("optim_bench", "benchmarks.perf.optim_bench", argv)
    for dim in dims:
        for name in names:
            try:
                ours, base = compare(name, dim, args.seconds, args.min_iters, args.warmup, args.blocks)
            except Exception as exc:  # a broken or missing optimizer must not hide the others
                print(f"{name} n={dim}: failed: {type(exc).__name__}: {exc}", flush=True)
                continue
            pop = registry.make_optimizer(name, dim, **_hyper(name, dim)).popsize
            lam = 4 + int(3 * np.log(dim))  # pycma's default population
            rec.add(f"{name}_n{dim}", f"{name} vs pycma, time per iteration, sphere n={dim}", ours, base,
                    equal_work=f"one iteration (ask, evaluate, tell) per unit on both sides, each at its default "
                    f"population (ours {pop}, pycma {lam}): per iteration, as thesis Table 5.1 compares",
                    target=">= 1x", headline=name in HEADLINE)  # fmt: skip
            print(format_rows(rec.rows[-1:]).splitlines()[-1], flush=True)
    if args.floor:
        print("\n| n | model parameters p | buffer Q | K | M⁻¹Zᵀ + rank-2K update, ms | pycma ms / iteration |")
        print("|---|---|---|---|---|---|")
        for dim in dims:
            ms, p_, q, k = surrogate_floor(dim, args.seconds / 2)
            w, _, n = _time_block(pycma_stepper(dim), args.seconds / 2, args.min_iters)
            print(f"| {dim} | {p_} | {q} | {k} | {ms:.3f} | {1e3 * w / n:.3f} |", flush=True)
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
