"""Evaluations to reach ``f − f_opt ≤ 1e−8`` on bbob 10-D f1, f2, f8, f10, f12: CAS-MORE vs pycma.

Not a timed test. Instance 1, 3 seeds, no restarts, budget 10 000 n; ``x0 ~ U[−4, 4]ⁿ`` (seeded),
``sigma0 = 2``. Each zoo optimizer (default ``cas_more``; any registered name) runs through
``registry.make_optimizer``; the baseline is pycma's ``CMAEvolutionStrategy`` driven directly with
the same ``x0``/``sigma0`` (pycma's global-RNG seeding is isolated). ``f_opt`` comes from cocoex (see
:mod:`benchmarks.bbob.suite`). Prints a Markdown table (``–`` = target not reached: the run stopped or the
budget ran out; the best precision reached is shown in brackets)::

    python -m benchmarks.perf.bbob_evals                       # cas_more vs pycma
    python -m benchmarks.perf.bbob_evals --algos cas_more,cma_es,xnes --functions 1,8
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

import registry
from benchmarks.bbob.suite import FUNCTIONS, optimal_value, problem_suite


def run_one(algo: str, function: int, dim: int, seed: int, budget: int, target: float = 1e-8) -> tuple[float, float]:
    """(evaluations to reach ``target`` or ``inf``, best precision) of one run without restarts."""
    import cocoex

    cocoex.log_level("warning")
    f_opt = optimal_value(function, dim, 1)
    _suite, prob = problem_suite(function, dim, 1)  # the suite owns the problem: keep it referenced
    x0 = np.random.default_rng(seed).uniform(-4, 4, dim)
    evals, best = 0, np.inf
    try:
        if algo == "pycma":
            import cma

            state = np.random.get_state()
            try:
                es = cma.CMAEvolutionStrategy(x0, 2.0, {"seed": seed + 1, "verbose": -9, "verb_log": 0, "verb_disp": 0})
                while not es.stop() and evals < budget:
                    X = es.ask()
                    f = [prob(x) for x in X]
                    for v in f:
                        evals += 1
                        best = min(best, v - f_opt)
                        if best <= target:
                            return float(evals), best
                    es.tell(X, f)
            finally:
                np.random.set_state(state)
        else:
            opt = registry.make_optimizer(algo, dim, x0=x0, sigma0=2.0, seed=seed)
            while not opt.stop() and evals < budget:
                X = opt.ask()
                f = np.array([prob(x) for x in X])
                for v in f:
                    evals += 1
                    best = min(best, v - f_opt)
                    if best <= target:
                        return float(evals), best
                opt.tell(X, -f)
    finally:
        prob.free()
    return float("inf"), best


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", default="cas_more", help="comma-separated registered names (pycma is always added)")
    p.add_argument("--functions", default="1,2,8,10,12")
    p.add_argument("--dim", type=int, default=10)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--budget-multiplier", type=int, default=10_000)
    args = p.parse_args(argv)
    algos = [a for a in args.algos.split(",") if a] + ["pycma"]
    functions = [int(f) for f in args.functions.split(",")]
    budget = args.budget_multiplier * args.dim
    print(f"Evaluations to 1e-8, bbob {args.dim}-D instance 1, seeds 0..{args.seeds - 1}, no restarts, budget {budget}")
    print()
    print(
        "| function | "
        + " | ".join(f"{a} (per seed)" for a in algos)
        + " | "
        + " | ".join(f"{a} median" for a in algos)
        + " |"
    )
    print("|---" * (1 + 2 * len(algos)) + "|")
    for fn in functions:
        per, med = [], []
        for a in algos:
            res = [run_one(a, fn, args.dim, s, budget) for s in range(args.seeds)]
            per.append(", ".join(f"{int(e)}" if np.isfinite(e) else f"– ({b:.1e})" for e, b in res))
            med.append(np.median([e for e, _ in res]))
        meds = [f"{int(m)}" if np.isfinite(m) else "–" for m in med]
        print(f"| f{fn} {FUNCTIONS.get(fn, '')} | " + " | ".join(per) + " | " + " | ".join(meds) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
