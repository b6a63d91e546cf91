"""Swarm TRPO at the thesis's settings (issue 26): env-steps per CPU-second, and the 1e7-step trial.

Not a timed test. The default learner (native TRPO kernels, value fit in a second thread) at the thesis's
settings — RendezvousGlobal N = 20, ``feature_set="extended"``, NN+ (``nn_mean``), E = 10 copies x T =
2048 steps per iteration, ``sub_agents=8`` (REFERENCE.md) — with the swarm core's native kernels
(:mod:`swarm_envs.native`: motion, complete-graph pair quantities and wall features in C++) against the same
learner on the numpy core (``PSZOO_SWARM_NATIVE=0``), in the same run and the same (fresh, spawned)
process: after one warm-up iteration the iterations alternate kernels, numpy, kernels, ... The kernels
compute the numpy core's numbers bit for bit (``tests/test_swarm_native.py``), so switching between
iterations leaves the trajectory the same, and each pair of neighbouring iterations is timed under the
same load; the ratio is the median of the per-pair ratios. Env-steps per CPU-second include the updates
(the process's CPU time, both threads); the target is the issue's ~5,600 env-steps/s (1e7 env steps in
<= 30 min on the 2-core machine). ``--trial`` then runs one real 1e7-step trial (489 iterations of 20,480
env steps on the kernels; run it at ``nice -n 10``) and records its wall and CPU time.

    python -m benchmarks.perf.trpo_trial                      # 6 iterations per side
    python -m benchmarks.perf.trpo_trial --pairs 2 --no-record
    nice -n 10 python -m benchmarks.perf.trpo_trial --trial   # + the 1e7-step trial (~30 CPU-min)

Writes ``benchmarks/perf/results/trpo_trial.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import math
import os

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported
    one_blas_thread()

import numpy as np

from benchmarks.perf.record import Recorder, Side, format_rows
from benchmarks.perf.trpo_bench import FEATURES, TASK

E, T, SUB = 10, 2048, 8
TARGET = ">= 5600 env steps per CPU-s"
TRIAL_STEPS = 10_000_000


def _alternating_run(pairs: int, seed: int) -> dict:
    """In a fresh process: one warm-up iteration, then ``pairs`` x (kernels, numpy core), each timed."""
    import time

    import torch

    import registry
    from swarm_envs.native import core_kernels

    torch.set_num_threads(1)
    os.environ["PSZOO_SWARM_NATIVE"] = "1"
    if not core_kernels.available():
        raise RuntimeError("the swarm core kernels do not build on this host")
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T, sub_agents=SUB)
    rows: list[dict] = []
    marks = [(time.perf_counter(), time.process_time())]

    def cb(info: dict) -> None:
        marks.append((time.perf_counter(), time.process_time()))
        rows.append({"side": os.environ["PSZOO_SWARM_NATIVE"], "sample": info["sample_time"],
                     "update": info["update_time"]})  # fmt: skip
        # iteration 1 is the warm-up; then kernels on odd, numpy on even iterations
        os.environ["PSZOO_SWARM_NATIVE"] = "1" if len(rows) % 2 == 1 else "0"

    load_before = list(os.getloadavg())
    learner.learn(env, E * T * (1 + 2 * pairs), cb)
    load_after = list(os.getloadavg())
    wall = [b[0] - a[0] for a, b in zip(marks, marks[1:])]
    cpu = [b[1] - a[1] for a, b in zip(marks, marks[1:])]
    return dict(steps=E * T, rows=rows, wall=wall, cpu=cpu, native=learner.uses_native, load_before=load_before,
                load_after=load_after)  # fmt: skip


def _spawned(fn, *args) -> dict:
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(fn, args)


def bench(pairs: int, seed: int = 0, rec: Recorder | None = None) -> dict:
    """``pairs`` alternating pairs of iterations (kernels, numpy core) after a warm-up, one process."""
    r = _spawned(_alternating_run, pairs, seed)
    sides = {
        "1": Side("default learner, swarm core kernels (swarm_envs.native): one iteration", "env steps"),
        "0": Side("default learner, numpy swarm core (PSZOO_SWARM_NATIVE=0): one iteration", "env steps"),
    }
    timed = list(zip(r["rows"], r["wall"], r["cpu"]))[1:]
    if [row["side"] for row, _, _ in timed] != ["1", "0"] * pairs:
        raise RuntimeError(f"the iterations did not alternate: {[row['side'] for row in r['rows']]}")
    for row, w, c in timed:
        sides[row["side"]].add(r["steps"], w, c)
    nat = sides["1"]
    extra = {
        "pairs": pairs,
        "env_steps_per_s_cpu": nat.rate_cpu,
        "env_steps_per_s_wall": nat.rate_wall,
        "projected_1e7_cpu_s": TRIAL_STEPS / nat.rate_cpu,
        "projected_1e7_wall_s": TRIAL_STEPS / nat.rate_wall,
        "numpy_env_steps_per_s_cpu": sides["0"].rate_cpu,
        "sample_s": {k: [row["sample"] for row, _, _ in timed if row["side"] == k] for k in ("1", "0")},
        "update_s": {k: [row["update"] for row, _, _ in timed if row["side"] == k] for k in ("1", "0")},
        "load": [r["load_before"], r["load_after"]],
        "uses_native_trpo": r["native"],
    }
    out = dict(sides=sides, extra=extra)
    if rec is not None:
        out["row"] = rec.add(
            "thesis_rate",
            "swarm TRPO at the thesis's settings (RendezvousGlobal N=20, NN+, E=10 x T=2048, sub_agents=8, default "
            "learner): env steps per CPU-s incl. updates, swarm core kernels vs the numpy core",
            nat, sides["0"], paired=True, target=TARGET, headline=True, extra=extra,
            equal_work=f"alternating whole iterations of {E * T:,} env steps in one process after a warm-up; the "
            "kernels are bitwise the numpy core (tests/test_swarm_native.py), so both sides continue one trajectory",
        )  # fmt: skip
    return out


def _trial_run(iterations: int, seed: int) -> dict:
    import time

    import torch

    import registry

    torch.set_num_threads(1)
    os.environ["PSZOO_SWARM_NATIVE"] = "1"
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T, sub_agents=SUB)
    returns: list[float] = []  # mean return of the episodes that ended in each iteration
    load_before = list(os.getloadavg())
    w, c = time.perf_counter(), time.process_time()
    def cb(info: dict) -> None:
        if info.get("episode_returns"):
            returns.append(float(np.mean(info["episode_returns"])))

    learner.learn(env, E * T * iterations, cb)
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    return dict(steps=learner.env_steps, wall=wall, cpu=cpu, returns=returns, load_before=load_before,
                load_after=list(os.getloadavg()))  # fmt: skip


def trial(seed: int, baseline: Side, rec: Recorder | None = None) -> dict:
    """One real 1e7-step trial of the default learner on the kernels, in a fresh process; its wall and CPU time."""
    iterations = math.ceil(TRIAL_STEPS / (E * T))
    r = _spawned(_trial_run, iterations, seed)
    side = Side("the 1e7-step trial (default learner, swarm core kernels): the whole run", "env steps")
    side.add(r["steps"], r["wall"], r["cpu"])
    every = max(len(r["returns"]) // 50, 1)
    extra = {"iterations": iterations, "env_steps": r["steps"], "wall_s": r["wall"], "cpu_s": r["cpu"],
             "load": [r["load_before"], r["load_after"]], "returns_every": every,
             "mean_episode_returns": r["returns"][::every]}  # fmt: skip
    out = dict(side=side, extra=extra)
    if rec is not None:
        out["row"] = rec.add(
            "trial_1e7",
            f"one real 1e7-step trial ({iterations:,} iterations of {E * T:,} env steps) at the thesis's settings; "
            "wall and CPU seconds in extra",
            side, baseline, paired=False, target="<= 1800 s wall", headline=True, extra=extra,
            equal_work="env steps per CPU-s of the same learner and settings; the baseline is this run's numpy-core "
            "iterations",
        )  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pairs", type=int, default=6, help="alternating (kernels, numpy core) iteration pairs (6)")
    p.add_argument("--trial", action="store_true", help="then run one real 1e7-step trial (~30 CPU-min)")
    p.add_argument("--no-record", action="store_true", help="print only, write no record")
    args = p.parse_args(argv)
    rec = Recorder("trpo_trial", "benchmarks.perf.trpo_trial", argv)
    print(f"# {os.cpu_count()} CPUs, load average {rec.load_before[0]:.1f} at start; torch and BLAS on one thread\n")
    r = bench(args.pairs, rec=rec)
    x = r["extra"]
    print(format_rows([r["row"]]), flush=True)
    print(f"kernels {x['env_steps_per_s_cpu']:,.0f} env-steps per CPU-s ({x['env_steps_per_s_wall']:,.0f} per wall-s), "
          f"numpy core {x['numpy_env_steps_per_s_cpu']:,.0f}: a 1e7-step trial projects to "
          f"{x['projected_1e7_cpu_s'] / 60:.0f} CPU-min, {x['projected_1e7_wall_s'] / 60:.0f} min wall "
          f"(load {x['load']})\n", flush=True)  # fmt: skip
    if args.trial:
        t = trial(0, r["sides"]["0"], rec=rec)
        print(f"1e7-step trial: {t['extra']['wall_s'] / 60:.1f} min wall, {t['extra']['cpu_s'] / 60:.1f} CPU-min "
              f"(load {t['extra']['load']})", flush=True)  # fmt: skip
    if not args.no_record:
        rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
