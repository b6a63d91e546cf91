"""Swarm TRPO speed (issue 9): vs sb3-contrib's TRPO, rollout overhead, one thesis-sized iteration.

Not a timed test. Three measurements on RendezvousGlobal (N = 20, ``feature_set="extended"``, the
``set`` observation, policy ``nn_mean``), each against a baseline timed in the same process:

* **(a) agent transitions/s, ours vs sb3-contrib TRPO** — whole iterations (sampling + update) of
  ``algos.trpo.TRPO(num_envs=E, horizon=T)`` and of sb3-contrib's ``TRPO`` with the same network
  (``algos.sb3.make_sb3_trpo``: the same ``SetEmbedding`` extractor, separate critic, one 64 ReLU
  layer) on the SB3 façade with ``E`` copies and ``n_steps = T``: both run ``E * T`` env steps =
  ``E * T * N`` agent transitions per iteration. Blocks alternate (one iteration of each per block,
  after one warm-up iteration each); the ratio is the median of the per-block ratios, so each one
  compares timings taken under the same machine load. Target: >= 5x.
* **(b) rollout overhead** — env-steps/s of our TRPO's sampling phase (``TRPO._sample``: policy
  forward pass, Gaussian noise, storing the sampled agents) vs the bare batched env stepped with
  random actions, N = 20, E = 32, alternating blocks of ``T`` steps. Target: >= 0.5.
* **(c) one thesis-sized iteration** — ``TRPO(num_envs=10, horizon=2048, sub_agents=8)``: 20,480 env
  steps, 163,840 samples in the update; sampling and update seconds of the second iteration (the
  first is a warm-up), for three variants each in a fresh process, against the first in the same
  run: one torch thread with glibc's default allocation (every large tensor its own ``mmap``), one
  thread with freed buffers kept in the heap (``heap_buffers``, the default; ``algos.allocator``)
  and, with ``--two-threads``, two threads (the machine's two cores; idle machine only). Target: <= 15 s.

torch runs one thread for both learners (``TRPOConfig.torch_threads = 1``; set globally here for
SB3), and run as a script or with ``-m`` the module sets ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=
MKL_NUM_THREADS=1`` unless they are set: on a busy 2-core machine several threads on these batches
are many times slower than one. Wall and CPU (process) seconds are both reported; the CPU time
excludes waiting for a core, so it stays meaningful on a loaded shared machine. Run::

    python -m benchmarks.perf.trpo_bench            # E=10, T=128 for (a); a few minutes
    python -m benchmarks.perf.trpo_bench --quick    # small sizes, (c) with horizon 256
    python benchmarks/perf/trpo_bench.py --only a --num-envs 10 --horizon 512 --blocks 3
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

if __name__ == "__main__":  # single-threaded BLAS (unless set): stable timings on a shared machine
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

if __package__ in (None, ""):  # run as a plain script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import numpy as np

import registry

TASK = "pszoo/RendezvousGlobal-v0"
FEATURES = dict(feature_set="extended")
TARGETS = {"a": ">= 5x", "b": ">= 0.5", "c": "<= 15 s"}


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall and CPU (process) seconds of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def _interleaved(first: Callable[[], object], second: Callable[[], object], blocks: int) -> np.ndarray:
    """``(blocks, 4)``: wall and CPU seconds of ``first`` then ``second``, alternating block by block."""
    return np.array([(*_timed(first), *_timed(second)) for _ in range(blocks)])


def _torch_one_thread() -> None:
    import torch

    torch.set_num_threads(1)


# ----------------------------------------------------------------- (a) vs SB3
def bench_vs_sb3(num_envs: int, horizon: int, blocks: int, seed: int = 0) -> dict:
    from algos.sb3 import make_sb3_trpo
    from registry import make_sb3_vec

    _torch_one_thread()
    E, T = num_envs, horizon
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    ours = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T)
    venv = make_sb3_vec(TASK, num_envs=E, seed=seed, **FEATURES)
    N = venv.task.n_agents
    sb3 = make_sb3_trpo(venv, horizon=T, seed=seed)
    phases: dict[str, list[float]] = {"sample": [], "update": []}

    def our_iteration() -> None:
        def cb(info):
            phases["sample"].append(info["sample_time"])
            phases["update"].append(info["update_time"])

        ours.learn(env, E * T, cb)

    def sb3_iteration() -> None:
        sb3.learn(E * T * N, reset_num_timesteps=False)

    our_iteration(), sb3_iteration()  # warm-up (and SB3's first env reset)
    phases["sample"].clear(), phases["update"].clear()
    r = _interleaved(our_iteration, sb3_iteration, blocks)
    n_tr = E * T * N
    return dict(
        E=E,
        T=T,
        N=N,
        transitions=n_tr,
        blocks=blocks,
        ours_wall=float(np.median(r[:, 0])),
        ours_cpu=float(np.median(r[:, 1])),
        sb3_wall=float(np.median(r[:, 2])),
        sb3_cpu=float(np.median(r[:, 3])),
        ratio_wall=float(np.median(r[:, 2] / r[:, 0])),
        ratio_cpu=float(np.median(r[:, 3] / r[:, 1])),
        ours_sample=float(np.median(phases["sample"])),
        ours_update=float(np.median(phases["update"])),
    )


# --------------------------------------------------------- (b) rollout overhead
def bench_rollout(num_envs: int, horizon: int, blocks: int, seed: int = 0) -> dict:
    from algos.trpo import _torch_threads

    E, T = num_envs, horizon
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    raw = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (16, *raw.task.action_shape))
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
        r = _interleaved(sample, step_raw, blocks)
    return dict(
        E=E,
        T=T,
        N=env.n_agents,
        blocks=blocks,
        sample_steps=E * T / float(np.median(r[:, 0])),
        sample_steps_cpu=E * T / float(np.median(r[:, 1])),
        raw_steps=E * T / float(np.median(r[:, 2])),
        raw_steps_cpu=E * T / float(np.median(r[:, 3])),
        ratio_wall=float(np.median(r[:, 2] / r[:, 0])),
        ratio_cpu=float(np.median(r[:, 3] / r[:, 1])),
    )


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
    return dict(E=num_envs, T=horizon, S=sub_agents, iterations=iterations, rounds=rounds, rows=rows)


# ---------------------------------------------------------------------- output
def format_a(r: dict) -> str:
    per = r["transitions"]
    return "\n".join(
        [
            f"(a) agent transitions/s, whole iterations (N={r['N']}, E={r['E']}, T={r['T']}: {per:,} agent "
            f"transitions per iteration), median of {r['blocks']} alternating blocks",
            "",
            "| learner | s/iteration (wall / CPU) | agent transitions/s (wall / CPU) | sampling / update s (wall) |",
            "|---|---:|---:|---|",
            f"| algos.trpo | {r['ours_wall']:.2f} / {r['ours_cpu']:.2f} | {per / r['ours_wall']:,.0f} / "
            f"{per / r['ours_cpu']:,.0f} | {r['ours_sample']:.2f} / {r['ours_update']:.2f} |",
            f"| sb3-contrib TRPO | {r['sb3_wall']:.2f} / {r['sb3_cpu']:.2f} | {per / r['sb3_wall']:,.0f} / "
            f"{per / r['sb3_cpu']:,.0f} | |",
            "",
            f"ratio (ours / sb3-contrib): {r['ratio_wall']:.1f}x wall, {r['ratio_cpu']:.1f}x CPU "
            f"(target {TARGETS['a']})",
        ]
    )


def format_b(r: dict) -> str:
    return "\n".join(
        [
            f"(b) rollout overhead (N={r['N']}, E={r['E']}, blocks of T={r['T']} steps, median of {r['blocks']})",
            "",
            "| phase | env-steps/s (wall) | env-steps/s (CPU) |",
            "|---|---:|---:|",
            f"| TRPO._sample | {r['sample_steps']:,.0f} | {r['sample_steps_cpu']:,.0f} |",
            f"| batched env, random actions | {r['raw_steps']:,.0f} | {r['raw_steps_cpu']:,.0f} |",
            "",
            f"ratio (sampling / raw env): {r['ratio_wall']:.2f} wall, {r['ratio_cpu']:.2f} CPU (target {TARGETS['b']})",
        ]
    )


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
    p.add_argument("--num-envs", type=int, default=None, help="(a): env copies (default 10, quick 4)")
    p.add_argument("--horizon", type=int, default=None, help="(a): steps per copy (default 128, quick 64)")
    p.add_argument("--blocks", type=int, default=None, help="alternating blocks for (a) and (b) (default 3 / 7)")
    p.add_argument("--thesis-horizon", type=int, default=None, help="(c): horizon (default 2048, quick 256)")
    p.add_argument("--two-threads", action="store_true", help="(c): also time torch_threads=2 (idle machine only)")
    p.add_argument("--rounds", type=int, default=1, help="(c): rounds over the variants (default 1)")
    p.add_argument("--iterations", type=int, default=2, help="(c): iterations per variant, first = warm-up (2)")
    args = p.parse_args(argv)
    q = args.quick
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {os.cpu_count()} CPUs, load average {load:.1f} at start; torch and BLAS on one thread\n")
    if "a" in args.only:
        E = args.num_envs or (4 if q else 10)
        T = args.horizon or (64 if q else 128)
        print(format_a(bench_vs_sb3(E, T, args.blocks or (2 if q else 3))), "\n", flush=True)
    if "b" in args.only:
        print(format_b(bench_rollout(32, 64 if q else 128, args.blocks or (3 if q else 7))), "\n", flush=True)
    if "c" in args.only:
        r = bench_thesis_iteration(
            10,
            args.thesis_horizon or (256 if q else 2048),
            iterations=args.iterations,
            rounds=args.rounds,
            two_threads=args.two_threads,
        )
        print(format_c(r), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
