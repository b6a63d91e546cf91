"""Swarm TRPO at the thesis's settings (issue 26): env-steps per CPU-second, and the 1e7-step trial.

Not a timed test. The default learner (native TRPO kernels, value fit in a second thread) at the thesis's
settings — RendezvousGlobal N = 20, ``feature_set="extended"``, NN+ (``nn_mean``), E = 10 copies x T =
2048 steps per iteration, ``sub_agents=8`` (REFERENCE.md) — with the swarm core's native kernels
(:mod:`swarm_envs.native`: motion and wall features in C++, bitwise the numpy core) against the same
learner on the numpy core (``PSZOO_SWARM_NATIVE=0``), in the same run: ``--rounds`` rounds, each one
fresh process per side (numpy first), ``--iterations`` timed iterations after one warm-up iteration.
Env-steps per CPU-second include the updates (the process's CPU time, both threads); the target is the
issue's ~5,600 env-steps/s, i.e. 1e7 env steps in <= 30 min on the 2-core machine. ``--trial`` then runs
one real 1e7-step trial (2,442 iterations; run it at ``nice -n 10``) and records its wall and CPU time.

    python -m benchmarks.perf.trpo_trial                      # 2 rounds x 4 iterations per side
    python -m benchmarks.perf.trpo_trial --rounds 1 --iterations 2 --no-record
    nice -n 10 python -m benchmarks.perf.trpo_trial --trial   # + the 1e7-step trial (~30 min CPU)

Writes ``benchmarks/perf/results/trpo_trial.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

if __name__ == "__main__":  # single-threaded BLAS (unless set): stable timings on a shared machine
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

if __package__ in (None, ""):  # run as a plain script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks.perf.record import Recorder, Side, format_rows
from benchmarks.perf.trpo_bench import _thesis_run

E, T, SUB = 10, 2048, 8
TARGET = ">= 5600 env steps per CPU-s"
TRIAL_STEPS = 10_000_000


def _spawned(iterations: int, seed: int, swarm_native: bool) -> dict:
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(_thesis_run, (E, T, SUB, iterations, seed, {}, swarm_native))


def bench(rounds: int, iterations: int, seed: int = 0, rec: Recorder | None = None) -> dict:
    """Alternating fresh processes: numpy core, kernels; ``iterations`` timed iterations each."""
    sides = {
        "native": Side("default learner, swarm core kernels (swarm_envs.native): one iteration", "env steps"),
        "numpy": Side("default learner, numpy swarm core (PSZOO_SWARM_NATIVE=0): one iteration", "env steps"),
    }
    runs: dict[str, list[dict]] = {"native": [], "numpy": []}
    for _ in range(rounds):
        for label in ("numpy", "native"):
            r = _spawned(iterations + 1, seed, label == "native")
            if r["swarm_native"] != (label == "native"):
                raise RuntimeError(f"the {label} side ran with swarm_native={r['swarm_native']}")
            runs[label].append(r)
            for w, c in zip(r["wall"][1:], r["cpu"][1:]):
                sides[label].add(r["steps"], w, c)
    nat = sides["native"]
    extra = {
        "rounds": rounds,
        "iterations_timed_per_round": iterations,
        "env_steps_per_s_cpu": nat.rate_cpu,
        "env_steps_per_s_wall": nat.rate_wall,
        "projected_1e7_cpu_s": TRIAL_STEPS / nat.rate_cpu,
        "projected_1e7_wall_s": TRIAL_STEPS / nat.rate_wall,
        "numpy_env_steps_per_s_cpu": sides["numpy"].rate_cpu,
        "native_sample_s": [s for r in runs["native"] for s in r["sample"][1:]],
        "native_update_s": [s for r in runs["native"] for s in r["update"][1:]],
        "numpy_sample_s": [s for r in runs["numpy"] for s in r["sample"][1:]],
        "numpy_update_s": [s for r in runs["numpy"] for s in r["update"][1:]],
        "load": {lb: [[r["load_before"], r["load_after"]] for r in rs] for lb, rs in runs.items()},
    }
    out = dict(sides=sides, extra=extra)
    if rec is not None:
        out["row"] = rec.add(
            "thesis_rate",
            "swarm TRPO at the thesis's settings (RendezvousGlobal N=20, NN+, E=10 x T=2048, sub_agents=8): "
            "env steps per CPU-s incl. updates, swarm core kernels vs the numpy core",
            nat, sides["numpy"], paired=False, target=TARGET, headline=True, extra=extra,
            equal_work=f"whole iterations of {E * T:,} env steps from the same seed, bitwise the same trajectory on "
            "both sides (tests/test_swarm_native.py), each side in a fresh process after one warm-up iteration",
        )  # fmt: skip
    return out


def trial(seed: int, baseline: Side, rec: Recorder | None = None) -> dict:
    """One real 1e7-step trial of the default learner on the kernels; its wall and CPU time."""
    iterations = math.ceil(TRIAL_STEPS / (E * T))
    r = _spawned(iterations, seed, True)
    side = Side("the 1e7-step trial (default learner, swarm core kernels): whole run", "env steps")
    side.add(r["steps"] * iterations, sum(r["wall"]), sum(r["cpu"]))
    extra = {"iterations": iterations, "env_steps": r["steps"] * iterations, "wall_s": sum(r["wall"]),
             "cpu_s": sum(r["cpu"]), "load": [r["load_before"], r["load_after"]]}  # fmt: skip
    out = dict(side=side, extra=extra)
    if rec is not None:
        out["row"] = rec.add(
            "trial_1e7",
            f"one real 1e7-step trial ({iterations:,} iterations of {E * T:,} env steps) at the thesis's settings; "
            "wall and CPU seconds in extra",
            side, baseline, paired=False, target="1e7 env steps in <= 1800 s wall", headline=False, extra=extra,
            equal_work="env steps per CPU-s of the same learner and settings; the baseline is the numpy core's "
            "iterations of this run",
        )  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=2, help="rounds of (numpy core, kernels) fresh processes (2)")
    p.add_argument("--iterations", type=int, default=4, help="timed iterations per process, after a warm-up (4)")
    p.add_argument("--trial", action="store_true", help="then run one real 1e7-step trial (~30 CPU-min)")
    p.add_argument("--no-record", action="store_true", help="print only, write no record")
    args = p.parse_args(argv)
    rec = Recorder("trpo_trial", "benchmarks.perf.trpo_trial", argv)
    print(f"# {os.cpu_count()} CPUs, load average {rec.load_before[0]:.1f} at start; torch and BLAS on one thread\n")
    r = bench(args.rounds, args.iterations, rec=rec)
    x = r["extra"]
    print(format_rows([r["row"]]), flush=True)
    print(f"kernels {x['env_steps_per_s_cpu']:,.0f} env-steps per CPU-s ({x['env_steps_per_s_wall']:,.0f} per wall-s), "
          f"numpy core {x['numpy_env_steps_per_s_cpu']:,.0f}: a 1e7-step trial projects to "
          f"{x['projected_1e7_cpu_s'] / 60:.0f} CPU-min, {x['projected_1e7_wall_s'] / 60:.0f} min wall "
          f"(load {x['load']})\n", flush=True)  # fmt: skip
    if args.trial:
        t = trial(0, r["sides"]["numpy"], rec=rec)
        print(f"1e7-step trial: {t['extra']['wall_s'] / 60:.1f} min wall, {t['extra']['cpu_s'] / 60:.1f} CPU-min "
              f"(load {t['extra']['load']})", flush=True)  # fmt: skip
    if not args.no_record:
        rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
