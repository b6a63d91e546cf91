"""Throughput of the kinematic episodic tasks: ProMP episodes per second at K=1 and K=64.

Every task is measured against a reference run in the same process on the same parameter vectors
(the K=64 batch, or its first row for K=1): the same physics executed per episode and per step in
Python (the step-based twin env driven by the same ProMP and controller, one ``step`` per control
step, one episode at a time) — the architecture of fancy_gym's black-box
wrapper (fancy_gym itself: :mod:`benchmarks.perf.fancy_gym_anchor`). The target for
``pszoo/HoleReacherProMP-v0`` at K=64 is >= 5,000 episodes per CPU-second.

Run ``python -m benchmarks.perf.episodic_bench``; ``--quick`` shortens every measurement. Not a
timed test. Each call is one block; the sides run one after the other and the ratios are of
episodes per CPU-second. Writes ``benchmarks/perf/results/episodic_bench.json``
(:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable

import numpy as np

from benchmarks.perf.record import Recorder, Side, format_rows
from episodic_envs.controllers import PDController
from episodic_envs.tasks.hole_reacher import HoleReacherEnv, HoleReacherProMPEnv
from episodic_envs.tasks.multi_hole_reacher import MultiHoleReacherEnv, MultiHoleReacherProMPEnv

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
    """Every row of ``params`` as one per-step episode; returns the episodes run."""
    for p in params:
        reference_episode(env, twin, p, 0)
    return len(params)


def _batch_run(env: HoleReacherProMPEnv, params: np.ndarray) -> int:
    env.evaluate(params, seeds=0)
    return len(params)


def _time(fn: Callable[[], int], min_time: float, side: Side) -> Side:
    """Calls of ``fn`` (returns the episodes it ran) for ``min_time`` wall seconds after one warm-up,
    one block per call."""
    fn()  # warm-up
    t0 = time.perf_counter()
    while not side.work or time.perf_counter() - t0 < min_time:
        w, c = time.perf_counter(), time.process_time()
        n = fn()
        side.add(n, time.perf_counter() - w, time.process_time() - c)
    return side


def bench(min_time: float = 1.0, k: int = 64, scale: float = 0.3, rec: Recorder | None = None) -> list[dict]:
    """Every task of :data:`TASKS`: batched ``evaluate`` at K=1 and K=``k`` vs the per-step reference."""
    rec = rec or Recorder("episodic_bench", "benchmarks.perf.episodic_bench", argv=[])
    rows = []
    for name, (make, make_twin) in TASKS.items():
        env, twin = make(), make_twin()
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        batch = rng.normal(scale=scale, size=(k, env.param_dim))
        one = batch[:1]
        label = "per-step Python loop over the step-based twin env (fancy_gym's architecture)"
        ref1 = _time(functools.partial(_reference_run, env, twin, one), min_time, Side(label, "episodes"))
        refb = _time(functools.partial(_reference_run, env, twin, batch), min_time, Side(label, "episodes"))
        k1 = _time(functools.partial(_batch_run, env, one), min_time, Side("evaluate, K=1", "episodes"))
        kb = _time(functools.partial(_batch_run, env, batch), min_time, Side(f"evaluate, K={k}", "episodes"))
        collided = float(env.evaluate(batch, seeds=0)["collision"].mean())
        ew = (f"the same parameter vectors, task, ProMP and controller on both sides: episodes of "
              f"{env.model.cfg.n_steps} control steps that end where the task ends them, at a collision "
              f"({collided:.0%} of the K={k} batch collide)")
        key = name.split(" ")[0] + "_" + name.split("(")[1].rstrip(")").replace(" ", "_")
        headline = name == "HoleReacherProMP (thesis)"
        rows.append(rec.add(f"{key}_K{k}", f"{name}, batched K={k} vs a per-step Python loop", kb, refb,
                            equal_work=ew, target=">= 5000 episodes per CPU-s" if headline else "",
                            paired=False, headline=headline))
        rows.append(rec.add(f"{key}_K1", f"{name}, batched K=1 vs a per-step Python loop", k1, ref1,
                            equal_work=ew, paired=False, headline=False))  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.3 s per measurement instead of 1.5 s")
    p.add_argument("--k", type=int, default=64, help="batch size K (default 64)")
    args = p.parse_args(argv)
    rec = Recorder("episodic_bench", "benchmarks.perf.episodic_bench", argv, note="--quick" if args.quick else "")
    print(format_rows(bench(min_time=0.3 if args.quick else 1.5, k=args.k, rec=rec)))
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
