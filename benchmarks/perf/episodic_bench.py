"""Throughput of the kinematic episodic tasks: ProMP episodes per second at K=1 and K=64.

Every task is measured against a reference run in the same process: the same physics executed
per episode and per step in Python (the step-based twin env driven by the same ProMP and
controller, one ``step`` per control step, K=1) — the architecture of fancy_gym's black-box
wrapper. fancy_gym itself does ~5.4 HoleReacher ProMP episodes/s on this machine (REFERENCE.md);
the target for ``pszoo/HoleReacherProMP-v0`` at K=64 is >= 5,000 episodes/s.

Run ``python -m benchmarks.perf.episodic_bench`` (or ``python benchmarks/perf/episodic_bench.py``);
``--quick`` shortens every measurement. Not a timed test. Rates use the median time per call,
which is robust to bursts of other load on the shared machine; the mean wall-clock and the
CPU-time rate are printed as well.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a plain script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from episodic_envs.controllers import PDController  # noqa: E402
from episodic_envs.tasks.hole_reacher import HoleReacherEnv, HoleReacherProMPEnv  # noqa: E402
from episodic_envs.tasks.multi_hole_reacher import MultiHoleReacherEnv, MultiHoleReacherProMPEnv  # noqa: E402

TASKS: dict[str, tuple[Callable[[], HoleReacherProMPEnv], Callable[[], HoleReacherEnv]]] = {
    "HoleReacherProMP (thesis)": (lambda: HoleReacherProMPEnv(), lambda: HoleReacherEnv()),
    "HoleReacherProMP (fancy)": (lambda: HoleReacherProMPEnv(config="fancy"), lambda: HoleReacherEnv(config="fancy")),
    "MultiHoleReacherProMP (4 arms)": (
        lambda: MultiHoleReacherProMPEnv(n_arms=4),
        lambda: MultiHoleReacherEnv(n_arms=4),
    ),
    "MultiHoleReacherProMP (8 arms)": (
        lambda: MultiHoleReacherProMPEnv(n_arms=8),
        lambda: MultiHoleReacherEnv(n_arms=8),
    ),
}


def reference_episode(promp_env: HoleReacherProMPEnv, twin: HoleReacherEnv, params: np.ndarray, seed: int) -> float:
    """One episode, step by step in Python: plan the ProMP, then control and step the twin env."""
    model = promp_env.model
    twin.reset(seed=seed)
    ep = twin.episode
    des_pos, des_vel = model.promp.trajectory(params[None], ep.q)
    ctrl = model.controller
    total = 0.0
    for t in range(model.cfg.n_steps):
        u = ctrl(ep.q, ep.qd, des_pos[:, t], des_vel[:, t]) if isinstance(ctrl, PDController) else des_vel[:, t]
        _, r, terminated, truncated, _ = twin.step(np.clip(u[0], -model.cfg.max_action, model.cfg.max_action))
        total += r
        if terminated or truncated:
            break
    return total


def _reference_run(env: HoleReacherProMPEnv, twin: HoleReacherEnv, params: np.ndarray) -> int:
    reference_episode(env, twin, params, 0)
    return 1


def _batch_run(env: HoleReacherProMPEnv, params: np.ndarray) -> int:
    env.evaluate(params, seeds=0)
    return len(params)


def _rate(fn: Callable[[], int], min_time: float) -> tuple[float, float, float]:
    """Episodes/s of ``fn`` (returns the episodes it ran), called repeatedly for ``min_time`` s.

    Returns (mean wall-clock rate, median-call wall-clock rate, CPU-time rate). The machine is
    shared: the median call is robust to bursts of other load, the CPU-time rate is what one
    uncontended core would do.
    """
    fn()  # warm-up
    n, calls, wall0, cpu0 = 0, [], time.perf_counter(), time.process_time()
    while True:
        t = time.perf_counter()
        n_call = fn()
        calls.append((time.perf_counter() - t) / n_call)
        n += n_call
        wall = time.perf_counter() - wall0
        if wall >= min_time:
            return n / wall, 1.0 / float(np.median(calls)), n / max(time.process_time() - cpu0, 1e-9)


def bench(min_time: float = 1.0, k: int = 64, scale: float = 0.3) -> list[dict[str, float | str]]:
    rows: list[dict[str, float | str]] = []
    for name, (make, make_twin) in TASKS.items():
        env, twin = make(), make_twin()
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        batch = rng.normal(scale=scale, size=(k, env.param_dim))
        one = batch[:1]
        ref, ref_med, ref_cpu = _rate(functools.partial(_reference_run, env, twin, one[0]), min_time)
        k1, k1_med, k1_cpu = _rate(functools.partial(_batch_run, env, one), min_time)
        kb, kb_med, kb_cpu = _rate(functools.partial(_batch_run, env, batch), min_time)
        collided = float(env.evaluate(batch, seeds=0)["collision"].mean())
        rows.append(
            dict(task=name, D=env.param_dim, reference=ref_med, k1=k1_med, kbatch=kb_med, kbatch_mean=kb,
                 kbatch_cpu=kb_cpu, ratio1=k1_med / ref_med, ratio=kb_med / ref_med, collided=collided)
        )  # fmt: skip
    return rows


def table(rows: list[dict[str, float | str]], k: int) -> str:
    head = (
        f"| task | D | reference loop (eps/s) | K=1 (eps/s) | K={k} (eps/s) | K={k} mean wall (eps/s) |"
        f" K={k} (eps/CPU-s) | K=1 / ref | K={k} / ref | collided |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [
        f"| {r['task']} | {r['D']} | {r['reference']:.1f} | {r['k1']:.0f} | {r['kbatch']:.0f} | "
        f"{r['kbatch_mean']:.0f} | {r['kbatch_cpu']:.0f} | {r['ratio1']:.1f}x | {r['ratio']:.0f}x | "
        f"{r['collided']:.0%} |"
        for r in rows
    ]
    return "\n".join([head, *lines])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.3 s per measurement instead of 1.5 s")
    p.add_argument("--k", type=int, default=64, help="batch size K (default 64)")
    args = p.parse_args(argv)
    rows = bench(min_time=0.3 if args.quick else 1.5, k=args.k)
    print(table(rows, args.k))
    hr = rows[0]
    verdict = "meets" if hr["kbatch"] >= 5000 else "misses"
    print(
        f"\nHoleReacherProMP K={args.k}: {hr['kbatch']:.0f} episodes/s (median call; {verdict} the 5,000/s target), "
        f"{hr['kbatch_mean']:.0f}/s mean wall-clock, {hr['kbatch_cpu']:.0f} per CPU-second; fancy_gym ~5.4/s.\n"
        "Rates and ratios use the median call time (robust to other load on the shared machine)."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
