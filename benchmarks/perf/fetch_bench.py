"""Throughput of the Fetch ProMP tasks: episodes/s of ``evaluate`` against gymnasium-robotics' own loop.

Both sides run the same episodes: gymnasium-robotics' ``Fetch<Task>-v4`` reset with the task's seed,
then 50 control steps whose actions track the same ProMP trajectory
(:meth:`~episodic_envs.task_space.FetchTaskSpaceModel.action`, the same code on both sides). The
baseline is what a user of gymnasium-robotics runs: ``gym.make(id)`` (its wrappers and default
settings included) and ``env.step(action)`` per control step (observations, reward, success per
step). Ours is ``evaluate(params (K, D))`` of ``pszoo/Fetch<Task>ProMP-v0``, whose states are
bit for bit those of the baseline (``tests/test_fetch_tasks.py``; checked again here before
timing). Blocks alternate ours, baseline, ...; the ratio is the median of the per-block ratios of
episodes per CPU-second.

**Physics share.** Both sides take the same 1000 ``mj_step`` of 2 ms per episode (50 calls of 20
steps) on the same model, and that bounds the ratio. In every block each side runs its episodes a
second time with a CPU timer around every ``mujoco.mj_step`` call (a separate pass, so that the
timer does not bias the timed one). The record states, per task, both sides' CPU inside and
outside ``mj_step`` per episode and per physics step, and the physics-only ceiling: the
baseline's CPU per episode over ours inside ``mj_step`` alone, i.e. the ratio ours would reach if
everything but the physics were free (per block: the episode ratio over ours' physics share in the
timer pass, so load changes between the passes cancel). Where the ceiling is below the target, the
per-episode target cannot be had with the same physics (the tasks keep theirs bit for bit: the
lead's experiments and ``tests/test_fetch_golden.py`` depend on it). The ceiling grows with the
machine's load (gymnasium-robotics' per-step Python slows more under contention than MuJoCo's C),
so the record's load averages belong with it. A row that misses the target carries
``extra.decision`` (the ceiling, the physics shares, what was and was not applied). A second row
per task, ``fetch_<task>_per_physics_step``, states the target per physics step: CPU outside
``mj_step`` per physics step, the baseline's over ours, from the timer pass (the timer's own cost,
two clock reads per call, falls into both sides' remainder, so ours is if anything overstated).

Run ``python -m benchmarks.perf.fetch_bench`` (``--reps`` blocks per side, ``--k`` episodes per
block). Writes ``benchmarks/perf/results/fetch_bench.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import registry  # noqa: E402,F401
from benchmarks.perf.record import Recorder, Side, format_rows  # noqa: E402

TASKS = ("Reach", "Push", "Slide", "PickAndPlace")
TARGET = ">= 2x"
#: what was done and not done about the per-episode target (``extra.decision`` of rows that miss it)
DECISION = (
    "Not met: {ratio:.2f}x per episode against a physics-only ceiling of {ceiling:.2f}x in this run "
    "(ratio_ceiling_physics_only: gymnasium-robotics' CPU per episode over ours inside mj_step alone; the same "
    "{steps:.0f} mj_step of the same model per episode are {share:.0%} of gymnasium-robotics' CPU and {ours_share:.0%} "
    "of ours). {gap} Ours runs no observation, reward, info, wrapper or step-callback mj_forward per step and "
    "no observation at reset (a fixed reset seed's state is copied back), and FetchReach skips island "
    "discovery (one kinematic tree); tests/test_fetch_golden.py holds every result to the bit. Not applied, "
    "because not provably bitwise neutral: island settings where the object is a second tree (results differ "
    "in the last bits), collision filtering (the robot link pairs that the broad phase passes touch in some "
    "trajectories: head-upper arm, torso-shoulder, fingers-table, gripper-table), solver and integrator "
    "options. The target is restated per physics step in the _per_physics_step row: CPU outside mj_step per "
    "physics step, gymnasium-robotics' over ours."
)
#: the gap sentence of :data:`DECISION`, by whether the ceiling itself is below the target
GAP_BELOW = "The ceiling is below 2x: 2x per episode needs cheaper physics, not cheaper code around it."
GAP_ABOVE = ("The ceiling is not below 2x at this load (gymnasium-robotics' Python slows more than MuJoCo under "
             "contention), and ours' CPU outside mj_step ({ours_other:.0%} of ours) is the rest of the gap.")
NOTE = ("2x per episode is not met; each task row states the physics-only ceiling (extra.ratio_ceiling_physics_only) "
        "and the decision (extra.decision); the fetch_*_per_physics_step rows state the ratio outside mj_step")


def baseline_episodes(env: gym.Env, model, params: np.ndarray, reset_seed: int) -> float:
    """gymnasium-robotics' step loop over ``params`` (K, D); returns the summed final distance (a checksum)."""
    inner = env.unwrapped
    total = 0.0
    for w in params:
        env.reset(seed=reset_seed)
        des = model.desired(w, inner.data.xpos[model._body].copy())
        for t in range(model.n_steps):
            obs, *_ = env.step(model.action(inner, des[t]))
        total += float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]))
    return total


@contextmanager
def mj_step_timer() -> Iterator[list[float]]:
    """Patch ``mujoco.mj_step`` with a CPU-timed call; yields ``[cpu_s, physics_steps]`` summed inside."""
    original = mujoco.mj_step
    acc = [0.0, 0.0]
    clock = time.process_time

    def timed_step(m: mujoco.MjModel, d: mujoco.MjData, nstep: int = 1) -> None:
        t = clock()
        original(m, d, nstep=nstep)
        acc[0] += clock() - t
        acc[1] += nstep

    mujoco.mj_step = timed_step
    try:
        yield acc
    finally:
        mujoco.mj_step = original


def physics_pass(fn: Callable[[], object]) -> tuple[float, float, float, float]:
    """``(wall_s, cpu_s, mj_step cpu_s, physics steps)`` of one call of ``fn`` with :func:`mj_step_timer`."""
    with mj_step_timer() as acc:
        w, c = time.perf_counter(), time.process_time()
        fn()
        c, w = time.process_time() - c, time.perf_counter() - w
    return w, c, acc[0], acc[1]


def bench(task: str, k: int, reps: int, rec: Recorder) -> list[dict[str, Any]]:
    ours_env = gym.make(f"pszoo/Fetch{task}ProMP-v0")
    u = ours_env.unwrapped
    model = u.model
    base_env = gym.make(model.env_id)
    params = np.random.default_rng(0).normal(size=(k, u.param_dim))
    clipped = u._check_params(params, batched=True)
    out = u.evaluate(params, seeds=0)  # warm-up, and the checksum both sides must reproduce
    check = baseline_episodes(base_env, model, clipped, model.reset_seed)
    if not np.isclose(check, float(out["final_distance"].sum()), rtol=0, atol=1e-12):
        total = out["final_distance"].sum()
        raise RuntimeError(f"{task}: the baseline's episodes differ from ours ({check} vs {total})")
    run_ours = lambda: u.evaluate(params, seeds=0)  # noqa: E731
    run_base = lambda: baseline_episodes(base_env, model, clipped, model.reset_seed)  # noqa: E731
    ours = Side(f"pszoo/Fetch{task}ProMP-v0 evaluate (K={k})", "episodes")
    base = Side(f"gymnasium-robotics {model.env_id}: gym.make + env.step loop", "episodes")
    ours_o = Side(f"pszoo/Fetch{task}ProMP-v0 evaluate (K={k}), CPU outside its mj_step calls", "physics steps")
    base_o = Side(f"gymnasium-robotics {model.env_id} step loop, CPU outside its mj_step calls", "physics steps")
    phys: dict[str, list[tuple[float, float, float, float]]] = {"ours": [], "base": []}
    for _ in range(reps):
        ours.time(run_ours, k)
        base.time(run_base, k)
        for side, fn, other in (("ours", run_ours, ours_o), ("base", run_base, base_o)):
            w, c, p, n = physics_pass(fn)
            phys[side].append((w, c, p, n))
            other.add(n, max(w - p, 1e-9), max(c - p, 1e-9))
    steps = {s: phys[s][0][3] / k for s in phys}
    if steps["ours"] != steps["base"]:
        raise RuntimeError(f"{task}: physics steps per episode differ (ours {steps['ours']}, base {steps['base']})")
    n_steps = steps["ours"]
    med = {s: {q: statistics.median(r[i] for r in phys[s]) / k for i, q in ((1, "cpu"), (2, "physics"))}
           for s in phys}  # per episode, timer pass  # fmt: skip
    base_cpu_ep = statistics.median(base.cpu_s) / k  # the untimed pass
    # per block: the episode ratio over ours' physics share (CPU inside mj_step over ours' CPU, timer pass)
    ceiling = statistics.median((b / o) * (p[1] / p[2]) for o, b, p in zip(ours.cpu_s, base.cpu_s, phys["ours"]))
    extra = {
        "physics_steps_per_episode": n_steps,
        "physics_cpu_ms_per_episode": {"ours": 1e3 * med["ours"]["physics"],
                                       "gymnasium_robotics": 1e3 * med["base"]["physics"]},
        "other_cpu_ms_per_episode": {"ours": 1e3 * (med["ours"]["cpu"] - med["ours"]["physics"]),
                                     "gymnasium_robotics": 1e3 * (med["base"]["cpu"] - med["base"]["physics"])},
        "physics_cpu_us_per_step": {"ours": 1e6 * med["ours"]["physics"] / n_steps,
                                    "gymnasium_robotics": 1e6 * med["base"]["physics"] / n_steps},
        "other_cpu_us_per_step": {"ours": 1e6 * (med["ours"]["cpu"] - med["ours"]["physics"]) / n_steps,
                                  "gymnasium_robotics": 1e6 * (med["base"]["cpu"] - med["base"]["physics"]) / n_steps},
        "physics_share_of_baseline": med["base"]["physics"] / med["base"]["cpu"],
        "ratio_ceiling_physics_only": ceiling,
        "ratio_ceiling_method": ("median over blocks of the block's episode ratio divided by ours' physics share "
                                 "(ours' CPU inside mj_step over ours' CPU, both from the block's timer pass): "
                                 "gymnasium-robotics' CPU per episode over ours inside mj_step alone"),
    }  # fmt: skip
    ratio = statistics.median(b / o for o, b in zip(ours.cpu_s, base.cpu_s))
    if ratio < 2.0:
        ours_share = med["ours"]["physics"] / med["ours"]["cpu"]
        gap = GAP_BELOW if ceiling < 2.0 else GAP_ABOVE.format(ours_other=1 - ours_share)
        extra["decision"] = DECISION.format(ratio=ratio, ceiling=ceiling, steps=n_steps, gap=gap,
                                            share=extra["physics_share_of_baseline"], ours_share=ours_share)
    row = rec.add(
        f"fetch_{task.lower()}", f"Fetch{task}: episodes/s, evaluate vs gymnasium-robotics' step loop",
        ours, base, target=TARGET, paired=True, headline=task == "Push", extra=extra,
        equal_work=("the same episodes (reset seed, ProMP targets, tracking actions); bit-identical states, "
                    "final distances checked equal before timing"),
    )  # fmt: skip
    rows = [row, rec.add(
            f"fetch_{task.lower()}_per_physics_step",
            f"Fetch{task}: CPU outside MuJoCo's mj_step per physics step, evaluate vs gymnasium-robotics' step loop",
            ours_o, base_o, target=TARGET, paired=True, headline=task == "Push", extra=extra,
            equal_work=(f"per MuJoCo physics step ({n_steps:.0f} per episode on both sides, the same episodes as "
                        f"the fetch_{task.lower()} row), everything an episode costs besides mj_step itself (reset, "
                        "control, observations, reward, wrappers, Python); each side's CPU minus its mj_step calls, "
                        "those timed one by one in a second pass of the same block"),
    )]  # fmt: skip
    print(f"{task}: CPU ms/episode ours {1e3 * statistics.median(ours.cpu_s) / k:.2f} "
          f"(mj_step {extra['physics_cpu_ms_per_episode']['ours']:.2f}), gymnasium-robotics {1e3 * base_cpu_ep:.2f} "
          f"(mj_step {extra['physics_cpu_ms_per_episode']['gymnasium_robotics']:.2f}); physics-only ceiling "
          f"{ceiling:.2f}x; outside mj_step us/physics step: ours {extra['other_cpu_us_per_step']['ours']:.2f}, "
          f"gymnasium-robotics {extra['other_cpu_us_per_step']['gymnasium_robotics']:.2f}", flush=True)  # fmt: skip
    base_env.close()
    ours_env.close()
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=8, help="episodes per block")
    ap.add_argument("--reps", type=int, default=11, help="blocks per side (alternating)")
    ap.add_argument("--tasks", nargs="*", default=list(TASKS), choices=TASKS)
    a = ap.parse_args(argv)
    notes = ["reduced repeats: a plumbing check, not the record run"] if a.reps < 5 or a.k < 8 else []
    rec = Recorder("fetch_bench", "benchmarks.perf.fetch_bench", argv)
    rows = [r for t in a.tasks for r in bench(t, a.k, a.reps, rec)]
    if any("decision" in r["extra"] for r in rows):
        notes.append(NOTE)
    rec.note = "; ".join(notes)
    print(format_rows(rows))
    print("wrote", rec.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
