"""Swarm TRPO speed (issue 9): vs sb3-contrib's TRPO, rollout overhead, one thesis-sized iteration.

Not a timed test. Measurements (a)-(c) on RendezvousGlobal (N = 20, ``feature_set="extended"``, the
``set`` observation, policy ``nn_mean``), each against a baseline timed in the same process:

* **(a) agent transitions/s, ours vs sb3-contrib TRPO** — whole iterations (sampling + update) of
  ``algos.trpo.TRPO(num_envs=E, horizon=T, sub_agents=None)`` against the peer measured stock, as its
  users run it: sb3-contrib's ``TRPO("MlpPolicy", ...)`` (64-64 tanh, every default) on the SB3
  façade's ``concat`` observations, ``n_steps = T``, E copies (default E = 4, T = 1024: 81 920 agent
  transitions per iteration on both sides, all of them in both updates). Shown next to it, labelled:
  sb3-contrib with our ``SetEmbeddingExtractor`` (``algos.sb3.make_sb3_trpo``, ``--no-embed`` skips
  it) and, in the record only, ours at the README default ``sub_agents=8`` (the update then sees 8 of
  20 agents: not equal samples). Round-robin blocks of one iteration of each after one warm-up
  iteration each; each ratio is the median of the per-block ratios. Target: >= 5x.
* **(b) rollout overhead** — env-steps/s of our TRPO's sampling phase (``TRPO._sample``: policy
  forward pass, Gaussian noise, storing the sampled agents) vs the bare batched env stepped with
  random actions, N = 20, E = 32, alternating blocks of ``T`` steps. Target: >= 0.5.
* **(c) one thesis-sized iteration** — ``TRPO(num_envs=10, horizon=2048, sub_agents=8)``: 20,480 env
  steps, 163,840 samples in the update; sampling and update seconds of the second iteration (the
  first is a warm-up), for three variants each in a fresh process, against the first in the same
  run: one torch thread with glibc's default allocation (every large tensor its own ``mmap``), one
  thread with freed buffers kept in the heap (``heap_buffers``, the default; ``algos.allocator``)
  and, with ``--two-threads``, two threads (the machine's two cores; idle machine only). Target: <= 15 s.

* **(d) the 1e7-step trial** — the default learner (native kernels, ``algos.policies.native_set``;
  its value fit runs in a second thread beside the policy step) at the thesis's settings, 20 timed
  iterations in a fresh process, against 2 iterations of the eager torch path (``native=False``, the
  reference the kernels are tested against: ``tests/test_trpo_native.py``): env-steps/s including the
  updates and the projected wall / CPU time of 1e7 env steps (extra). Target: <= 30 min wall.
* **(e) the same speed-up per task** — default learner vs the eager path, alternating one-iteration
  blocks, on the chapter-3/4 training setups (:data:`TASKS_E`: RendezvousGlobal, PursuitGlobal and
  PursuitLocal with ``nn_mean``; Edge and Link with the ``history`` policy, which has no native path).

Successors with the swarm core's kernels (:mod:`swarm_envs.native`): :mod:`benchmarks.perf.trpo_trial`
(the thesis-settings rate and the 1e7-step trial, kernels vs the numpy core in one process) and
:mod:`benchmarks.perf.trpo_tasks` (per task vs the eager path and stock sb3-contrib, equal samples).

torch runs one thread for both learners (``TRPOConfig.torch_threads = 1``; set globally here for
SB3), and run as a script or with ``-m`` the module sets ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=
MKL_NUM_THREADS=1`` unless they are set: on a busy 2-core machine several threads on these batches
are many times slower than one. Wall and CPU (process) seconds are both reported; the CPU time
excludes waiting for a core, so it stays meaningful on a loaded shared machine. Run::

    python -m benchmarks.perf.trpo_bench --only ab  # (a) at E=4, T=1024 and (b); a few minutes
    python -m benchmarks.perf.trpo_bench --quick    # small sizes, (c) with horizon 256
    python -m benchmarks.perf.trpo_bench --only a --blocks 5 --no-embed
    python -m benchmarks.perf.trpo_bench --only abcde --blocks 5  # the committed record

Every run writes ``benchmarks/perf/results/trpo_bench.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported
    one_blas_thread()

import numpy as np

import registry
from benchmarks.perf.record import Recorder, Side, format_rows

TASK = "pszoo/RendezvousGlobal-v0"
FEATURES = dict(feature_set="extended")
TARGETS = {"a": ">= 5x", "b": ">= 0.5", "c": "<= 15 s",
           "d": "1e7 env steps in <= 1800 s wall on the 2-core machine (~5,600 env-steps/s incl. updates)",
           "e": "the rendezvous speed-up of (d)"}  # fmt: skip


def _torch_one_thread() -> None:
    import torch

    torch.set_num_threads(1)


# ----------------------------------------------------------------- (a) vs SB3
#: what both sides of (a) do per iteration, stated in the record
EQUAL_WORK_A = (
    "whole iterations (sampling + update) of E copies x T steps of {task} N={N}: E*T*N = {tr:,} agent "
    "transitions collected and all {tr:,} used in the update on both sides (ours sub_agents=None); "
    "episodes of 1024 steps (the task's time limit) on both sides, truncated, never terminated early"
)


def _stock_sb3_trpo(num_envs: int, horizon: int, seed: int) -> Any:
    """sb3-contrib's ``TRPO`` as its users run it: ``MlpPolicy`` (64-64 tanh, shared nothing) with every
    default, on the SB3 façade's flat ``concat`` observations (NN+ features, the same information)."""
    from sb3_contrib import TRPO

    from registry import make_sb3_vec

    venv = make_sb3_vec(TASK, num_envs=num_envs, seed=seed, obs_model="concat", **FEATURES)
    return TRPO("MlpPolicy", venv, n_steps=horizon, seed=seed, device="cpu", verbose=0)


def bench_vs_sb3(num_envs: int, horizon: int, blocks: int, seed: int = 0, embed: bool = True,
                 rec: Recorder | None = None) -> dict:  # fmt: skip
    """Round-robin blocks of one iteration each: ours on all agents (the anchor), ours at the README
    default (``sub_agents=8``), stock sb3-contrib, and (``embed``) sb3-contrib with our
    ``SetEmbeddingExtractor`` (``algos.sb3.make_sb3_trpo``)."""
    from algos.sb3 import make_sb3_trpo
    from registry import make_sb3_vec

    _torch_one_thread()
    E, T = num_envs, horizon
    N = registry.make_vec(TASK, num_envs=1, **FEATURES).n_agents
    n_tr = E * T * N

    def ours(sub_agents: int | None) -> Callable[[], None]:
        env = registry.make_vec(TASK, num_envs=E, **FEATURES)
        learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T,
                                        sub_agents=sub_agents)  # fmt: skip
        return lambda: learner.learn(env, E * T)

    def sb3(model: Any) -> Callable[[], None]:
        return lambda: model.learn(n_tr, reset_num_timesteps=False)

    sides: dict[str, tuple[Side, Callable[[], None]]] = {
        "ours_all": (Side("algos.trpo, nn_mean on set observations, sub_agents=None", "agent transitions"), ours(None)),
        "ours_default": (Side("algos.trpo, README default sub_agents=8 (update on 8 of 20 agents)",
                              "agent transitions"), ours(8)),  # fmt: skip
        "stock": (Side("stock sb3-contrib TRPO, MlpPolicy 64-64 on concat observations", "agent transitions"),
                  sb3(_stock_sb3_trpo(E, T, seed))),  # fmt: skip
    }
    if embed:
        venv = make_sb3_vec(TASK, num_envs=E, seed=seed, **FEATURES)
        sides["embed"] = (Side("sb3-contrib TRPO with our SetEmbeddingExtractor (algos.sb3.make_sb3_trpo)",
                               "agent transitions"), sb3(make_sb3_trpo(venv, horizon=T, seed=seed)))  # fmt: skip
    for _, fn in sides.values():  # warm-up (and SB3's first env reset)
        fn()
    for _ in range(blocks):
        for side, fn in sides.values():
            side.time(fn, n_tr)
    rec = rec or Recorder("trpo_bench", "benchmarks.perf.trpo_bench", argv=[])
    cfg = f"RendezvousGlobal N={N}, E={E}, T={T}"
    ew = EQUAL_WORK_A.format(task="RendezvousGlobal", N=N, tr=n_tr)
    stock, ours_all = sides["stock"][0], sides["ours_all"][0]
    rows = [
        rec.add("vs_sb3_stock", f"swarm TRPO vs stock sb3-contrib TRPO, {cfg}, equal samples", ours_all, stock,
                equal_work=ew, target=TARGETS["a"]),
        rec.add("vs_sb3_stock_default", f"swarm TRPO at sub_agents=8 vs stock sb3-contrib TRPO, {cfg}", sides[
            "ours_default"][0], stock, equal_work=ew.split(":")[0] + " collected on both sides; ours updates on "
            f"8 of {N} agents' transitions, sb3-contrib on all {N}: NOT equal samples in the update",
            target="", headline=False),
    ]  # fmt: skip
    if embed:
        rows.append(rec.add("vs_sb3_embed", f"swarm TRPO vs sb3-contrib TRPO with our SetEmbeddingExtractor "
                            f"(a variant, not the stock peer), {cfg}, equal samples", ours_all, sides["embed"][0],
                            equal_work=ew, target=""))  # fmt: skip
    return dict(E=E, T=T, N=N, transitions=n_tr, blocks=blocks, rows=rows)


# --------------------------------------------------------- (b) rollout overhead
def bench_rollout(num_envs: int, horizon: int, blocks: int, seed: int = 0, rec: Recorder | None = None) -> dict:
    """Alternating blocks of ``T`` steps: ``TRPO._sample`` and the bare env with random actions."""
    from algos.trpo import _torch_threads

    E, T = num_envs, horizon
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    raw = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (16, *raw.task.action_shape))
    ours = Side("TRPO._sample (policy pass, Gaussian noise, storing the sampled agents)", "env steps")
    base = Side("bare batched env, uniform random actions", "env steps")
    with _torch_threads(learner.config.torch_threads):
        learner._setup(env)
        state = {"obs": env.reset(seed=seed)[0]}
        ep_ret, ep_len = np.zeros(E), np.zeros(E, dtype=np.int64)
        raw.reset(seed=seed)

        def sample() -> None:
            _, state["obs"], _ = learner._sample(env, state["obs"], ep_ret, ep_len)

        def step_raw() -> None:
            for t in range(T):
                raw.step(actions[t % 16])

        sample(), step_raw()  # warm-up
        for _ in range(blocks):
            ours.time(sample, E * T)
            base.time(step_raw, E * T)
    rec = rec or Recorder("trpo_bench", "benchmarks.perf.trpo_bench", argv=[])
    label = f"swarm TRPO sampling vs the bare batched env, RendezvousGlobal N={env.n_agents}, E={E}, blocks of T={T}"
    row = rec.add("rollout_overhead", label, ours, base, equal_work=f"{E * T:,} env steps per block on both sides "
                  "(episodes of 1024 steps, auto-reset on both)", target=TARGETS["b"])  # fmt: skip
    return dict(E=E, T=T, N=env.n_agents, blocks=blocks, rows=[row])


# ------------------------------------------------------- (c) thesis iteration
#: (label, TRPO hyper-parameters) of the variants timed in (c); the first is the reference
VARIANTS_C: tuple[tuple[str, dict], ...] = (
    ("1 thread, mmap'd buffers", dict(torch_threads=1, heap_buffers=False)),
    ("1 thread, heap buffers (default)", dict(torch_threads=1, heap_buffers=True)),
)
#: added with ``--two-threads`` (both cores; only meaningful on an idle machine)
TWO_THREADS = ("2 threads, heap buffers", dict(torch_threads=2, heap_buffers=True))


def _thesis_iteration(num_envs: int, horizon: int, sub_agents: int, iterations: int, seed: int, hyper: dict) -> dict:
    """Run in a fresh (spawned) process: ``iterations`` iterations; the first is a warm-up."""
    E, T = num_envs, horizon
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner(
        "trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T, sub_agents=sub_agents, **hyper
    )
    infos: list[dict] = []
    cpu: list[float] = []

    def cb(info: dict) -> None:
        infos.append(info)
        cpu.append(time.process_time())

    c0 = time.process_time()
    learner.learn(env, E * T * iterations, cb)
    cpu = list(np.diff([c0, *cpu]))
    it = [i["sample_time"] + i["update_time"] for i in infos]
    k = 1 if iterations > 1 else 0
    return dict(
        samples=infos[-1]["samples"],
        wall=float(np.median(it[k:])),
        cpu=float(np.median(cpu[k:])),
        sample_time=float(np.median([i["sample_time"] for i in infos[k:]])),
        update_time=float(np.median([i["update_time"] for i in infos[k:]])),
        line_search_steps=infos[-1]["line_search_steps"],
    )


def bench_thesis_iteration(
    num_envs: int,
    horizon: int,
    sub_agents: int = 8,
    iterations: int = 2,
    rounds: int = 1,
    seed: int = 0,
    two_threads: bool = False,
    rec: Recorder | None = None,
) -> dict:
    """Every variant of :data:`VARIANTS_C` in its own fresh process (the allocator setting is process
    wide), variants alternating round by round; medians over rounds of the per-iteration medians."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    variants = (*VARIANTS_C, TWO_THREADS) if two_threads else VARIANTS_C
    runs: dict[str, list[dict]] = {label: [] for label, _ in variants}
    for _ in range(rounds):
        for label, hyper in variants:
            with ctx.Pool(1) as pool:
                runs[label].append(
                    pool.apply(_thesis_iteration, (num_envs, horizon, sub_agents, iterations, seed, hyper))
                )
    rows = []
    for label, rs in runs.items():
        rows.append({"label": label, **{k: float(np.median([r[k] for r in rs])) for k in rs[0]}})
    out = dict(E=num_envs, T=horizon, S=sub_agents, iterations=iterations, rounds=rounds, rows=rows)
    if rec is not None:
        sides = {}
        for label, rs in runs.items():
            side = sides[label] = Side(f"one iteration, {label}", "samples")
            for r in rs:
                side.add(r["samples"], r["wall"], r["cpu"])
        ref = VARIANTS_C[0][0]
        for label, side in sides.items():
            if label == ref:
                continue
            rec.add(f"thesis_iteration[{label}]", f"one swarm TRPO iteration, E={num_envs} x T={horizon}, "
                    f"sub_agents={sub_agents}: {label} vs {ref}", side, sides[ref],
                    equal_work=f"the same iteration ({int(rows[0]['samples']):,} samples in the update, iteration "
                    f"{2 if iterations > 1 else 1} of a fresh process) on both sides", target=TARGETS["c"] +
                    " per iteration at T=2048 (s/iteration in extra)", headline=False,
                    extra={"s_per_iteration_cpu": side.cpu_s, "sample_s": [r["sample_time"] for r in runs[label]],
                           "update_s": [r["update_time"] for r in runs[label]]})  # fmt: skip
    return out


# ------------------------------------------------- (d) the 1e7-step trial
def _thesis_run(num_envs: int, horizon: int, sub_agents: int, iterations: int, seed: int, hyper: dict) -> dict:
    """Run in a fresh (spawned) process: ``iterations`` iterations at the thesis's settings, timed one by
    one (CPU seconds of the process, both threads; wall seconds), with the load averages around them."""
    import torch

    torch.set_num_threads(1)
    E, T = num_envs, horizon
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T,
                                    sub_agents=sub_agents, **hyper)  # fmt: skip
    rows: list[dict] = []
    marks = [(time.perf_counter(), time.process_time())]

    def cb(info: dict) -> None:
        marks.append((time.perf_counter(), time.process_time()))
        rows.append({k: info[k] for k in ("sample_time", "update_time", "steps")})

    load_before = list(os.getloadavg())
    learner.learn(env, E * T * iterations, cb)
    load_after = list(os.getloadavg())
    wall = [b[0] - a[0] for a, b in zip(marks, marks[1:])]
    cpu = [b[1] - a[1] for a, b in zip(marks, marks[1:])]
    return dict(steps=E * T, wall=wall, cpu=cpu, sample=[r["sample_time"] for r in rows],
                update=[r["update_time"] for r in rows], native=learner.uses_native, load_before=load_before,
                load_after=load_after)  # fmt: skip


def bench_trial(iterations: int = 20, eager_iterations: int = 2, seed: int = 0, rec: Recorder | None = None) -> dict:
    """(d): ``iterations`` iterations of the default (native) learner at the thesis's settings (E = 10 x
    T = 2048, sub_agents = 8) and ``eager_iterations`` of the eager reference (``native=False``), each in
    a fresh process; the first iteration of each is a warm-up. Env-steps/s including the updates and the
    projected wall and CPU time of a 1e7-step trial."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    runs = {}
    for label, its, hyper in (("eager", eager_iterations, dict(native=False)), ("native", iterations, {})):
        with ctx.Pool(1) as pool:
            runs[label] = pool.apply(_thesis_run, (10, 2048, 8, its + 1, seed, hyper))
    sides = {}
    for label, r in runs.items():
        name = ("default learner (native kernels, value fit beside the policy step)" if label == "native"
                else "eager torch path (TRPOConfig(native=False), the reference)")  # fmt: skip
        side = sides[label] = Side(f"{name}: one iteration", "env steps")
        for w, c in zip(r["wall"][1:], r["cpu"][1:]):
            side.add(r["steps"], w, c)
    nat = runs["native"]
    wall, cpu = sum(nat["wall"][1:]), sum(nat["cpu"][1:])
    steps = nat["steps"] * iterations
    extra = {
        "iterations_timed": iterations,
        "env_steps_per_s_wall": steps / wall,
        "env_steps_per_s_cpu": steps / cpu,
        "projected_1e7_wall_s": 1e7 / (steps / wall),
        "projected_1e7_cpu_s": 1e7 / (steps / cpu),
        "native_sample_s": nat["sample"][1:],
        "native_update_s": nat["update"][1:],
        "eager_sample_s": runs["eager"]["sample"][1:],
        "eager_update_s": runs["eager"]["update"][1:],
        "load_native_run": [nat["load_before"], nat["load_after"]],
        "load_eager_run": [runs["eager"]["load_before"], runs["eager"]["load_after"]],
        "uses_native": nat["native"],
    }
    out = dict(iterations=iterations, **extra)
    if rec is not None:
        out["row"] = rec.add(
            "trial_1e7_projection",
            "swarm TRPO at the thesis's settings (RendezvousGlobal N=20, NN+, E=10 x T=2048, sub_agents=8, CG 10, "
            "FVP on every 5th sample, value fit 5 epochs x 640): the default learner vs the eager torch path, "
            "per iteration incl. updates; the projected 1e7-step trial in extra",
            sides["native"], sides["eager"], paired=False, target=TARGETS["d"], headline=False, extra=extra,
            equal_work="whole iterations of 20,480 env steps (163,840 samples in the update) on both sides, from "
            "the same seed, each side in a fresh process after one warm-up iteration",
        )  # fmt: skip
    return out


# ------------------------------------------------ (e) speed-up per task
#: name -> (task id, task kwargs, TRPO hyper-parameters): the chapter-3/4 training setups (trpo_profile's)
TASKS_E: dict[str, tuple[str, dict, dict]] = {
    "rendezvous_global": ("pszoo/RendezvousGlobal-v0", dict(obs_model="set", feature_set="extended"),
                          dict(policy="nn_mean", num_envs=4, horizon=1024)),
    "pursuit_global": ("pszoo/PursuitGlobal-v0", dict(obs_model="set", feature_set="extended"),
                       dict(policy="nn_mean", num_envs=4, horizon=1024)),
    "pursuit_local": ("pszoo/PursuitLocal-v0", dict(obs_model="set", feature_set="extended"),
                      dict(policy="nn_mean", num_envs=4, horizon=1024)),
    "edge": ("pszoo/Edge-v0", dict(obs_model="2D", history=2),
             dict(policy="history", num_envs=4, horizon=500, sub_agents=None)),
    "link": ("pszoo/Link-v0", dict(obs_model="2DSP", history=2),
             dict(policy="history", num_envs=4, horizon=500, sub_agents=None)),
}  # fmt: skip


def bench_tasks(blocks: int, names: list[str] | None = None, seed: int = 0, rec: Recorder | None = None) -> dict:
    """(e): per task, alternating blocks of one iteration of the default learner and of the eager
    reference (``native=False``), after one warm-up iteration each."""
    out = {}
    for name in names or list(TASKS_E):
        task_id, kwargs, hyper = TASKS_E[name]
        sides, fns = {}, {}
        for label, native in (("ours", True), ("eager", False)):
            env = registry.make_vec(task_id, num_envs=hyper["num_envs"], **kwargs)
            learner = registry.make_learner("trpo", seed=seed, native=native, **hyper)
            steps = hyper["num_envs"] * hyper["horizon"]
            fns[label] = (lambda lr=learner, ev=env, n=steps: lr.learn(ev, n))
            fns[label]()  # warm-up
            used = learner.uses_native
            what = ("default learner (native kernels)" if used else "default learner (eager: the policy has no "
                    "native path)") if native else "eager torch path (native=False)"  # fmt: skip
            sides[label] = Side(what, "env steps")
        for _ in range(blocks):
            for label in ("ours", "eager"):
                sides[label].time(fns[label], steps)
        E, T = hyper["num_envs"], hyper["horizon"]
        if rec is not None:
            out[name] = rec.add(
                f"speedup[{name}]",
                f"swarm TRPO on {task_id} {kwargs}, policy {hyper['policy']}, E={E} x T={T}: default learner vs "
                "the eager torch path", sides["ours"], sides["eager"], target=TARGETS["e"], headline=False,
                equal_work=f"whole iterations of {E * T:,} env steps from the same seed on both sides",
            )  # fmt: skip
    return out


# ---------------------------------------------------------------------- output
def format_c(r: dict) -> str:
    ref = r["rows"][0]
    lines = [
        f"(c) one iteration, num_envs={r['E']}, horizon={r['T']}, sub_agents={r['S']} "
        f"({int(ref['samples']):,} samples), each variant in a fresh process; median of {r['rounds']} round(s) of "
        f"iteration {'2' if r['iterations'] > 1 else '1'}..{r['iterations']} (target {TARGETS['c']} at horizon 2048)",
        "",
        "| variant | s/iteration (wall / CPU) | sampling / update s (wall) | speed-up vs first (wall / CPU) |",
        "|---|---:|---:|---:|",
    ]
    for row in r["rows"]:
        lines.append(
            f"| {row['label']} | {row['wall']:.1f} / {row['cpu']:.1f} | {row['sample_time']:.1f} / "
            f"{row['update_time']:.1f} | {ref['wall'] / row['wall']:.2f} / {ref['cpu'] / row['cpu']:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes: (a) E=4, T=64; (b) T=64; (c) horizon 256")
    p.add_argument("--only", default="abc", help="which measurements, e.g. 'a' or 'bc' (default: abc)")
    p.add_argument("--num-envs", type=int, default=None, help="(a): env copies (default 4)")
    p.add_argument("--horizon", type=int, default=None, help="(a): steps per copy (default 1024, quick 64)")
    p.add_argument("--no-embed", action="store_true", help="(a): skip sb3-contrib with our SetEmbeddingExtractor")
    p.add_argument("--blocks", type=int, default=None, help="alternating blocks for (a) and (b) (default 3 / 7)")
    p.add_argument("--thesis-horizon", type=int, default=None, help="(c): horizon (default 2048, quick 256)")
    p.add_argument("--two-threads", action="store_true", help="(c): also time torch_threads=2 (idle machine only)")
    p.add_argument("--rounds", type=int, default=1, help="(c): rounds over the variants (default 1)")
    p.add_argument("--iterations", type=int, default=2, help="(c): iterations per variant, first = warm-up (2)")
    p.add_argument("--trial-iterations", type=int, default=20, help="(d): timed native iterations (20)")
    p.add_argument("--tasks", default=",".join(TASKS_E), help=f"(e): comma-separated, of {sorted(TASKS_E)}")
    args = p.parse_args(argv)
    q = args.quick
    rec = Recorder("trpo_bench", "benchmarks.perf.trpo_bench", argv, note="--quick: reduced sizes" if q else "")
    print(f"# {os.cpu_count()} CPUs, load average {rec.load_before[0]:.1f} at start; torch and BLAS on one thread\n")
    if "a" in args.only:
        E = args.num_envs or (4 if q else 4)
        T = args.horizon or (64 if q else 1024)
        r = bench_vs_sb3(E, T, args.blocks or (2 if q else 3), embed=not args.no_embed, rec=rec)
        print(format_rows(r["rows"]), "\n", flush=True)
    if "b" in args.only:
        r = bench_rollout(32, 64 if q else 128, args.blocks or (3 if q else 7), rec=rec)
        print(format_rows(r["rows"]), "\n", flush=True)
    if "c" in args.only:
        r = bench_thesis_iteration(
            10,
            args.thesis_horizon or (256 if q else 2048),
            iterations=args.iterations,
            rounds=args.rounds,
            two_threads=args.two_threads,
            rec=rec,
        )
        print(format_c(r), flush=True)
    if "d" in args.only:
        r = bench_trial(2 if q else args.trial_iterations, 1 if q else 2, rec=rec)
        print(format_rows([r["row"]]), flush=True)
        print(f"(d) {r['env_steps_per_s_wall']:,.0f} env-steps/s wall, {r['env_steps_per_s_cpu']:,.0f} per CPU-s: a "
              f"1e7-step trial takes {r['projected_1e7_wall_s'] / 60:.0f} min wall, "
              f"{r['projected_1e7_cpu_s'] / 60:.0f} CPU-min (load {r['load_native_run']})\n", flush=True)
    if "e" in args.only:
        rows = bench_tasks(1 if q else (args.blocks or 3), args.tasks.split(","), rec=rec)
        print(format_rows(list(rows.values())), "\n", flush=True)
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
