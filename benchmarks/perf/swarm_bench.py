"""Throughput of the batched swarm core (not a timed test).

Prints env-steps/s and agent-steps/s of :class:`swarm_envs.batched.BatchedSwarmEnv` for the
issue's cases, each with its ratio to a baseline measured in the same run: a straightforward
per-agent Python implementation of one rendezvous step (loops over agents and pairs, like the
original code) at the same N. Run::

    python -m benchmarks.perf.swarm_bench            # full table (about a minute)
    python -m benchmarks.perf.swarm_bench --quick    # shorter timings
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import registry

# issue targets on the 2-core reference machine (env-steps/s, or ms/step for the N=1000 case)
TARGETS = {
    ("RendezvousGlobal", 20, 32): ">= 5000 env-steps/s (original code ~256)",
    ("RendezvousGlobal", 100, 32): ">= 700 env-steps/s (original code ~66)",
    ("PursuitGlobal", 10, 32): ">= 2500 env-steps/s",
    ("RendezvousLocal", 1000, 1): "<= 50 ms per env step",
}


@dataclass
class Case:
    task: str
    n_agents: int
    num_envs: int
    kwargs: dict


CASES = [
    Case("RendezvousGlobal", 20, 1, {}),
    Case("RendezvousGlobal", 20, 32, {}),
    Case("RendezvousGlobal", 100, 1, {}),
    Case("RendezvousGlobal", 100, 32, {}),
    Case("PursuitGlobal", 10, 1, {}),
    Case("PursuitGlobal", 10, 32, {}),
    Case("PursuitMulti", 50, 1, {}),
    Case("PursuitMulti", 50, 32, {}),
    Case("RendezvousLocal", 1000, 1, {}),
]


def _time(fn: Callable[[], object], seconds: float, min_calls: int = 3, warmup: bool = True) -> tuple[float, float]:
    """Median wall-clock and CPU (process) seconds per call of ``fn``, after one warm-up call.

    The CPU time excludes time spent waiting for a core, so it stays meaningful on a loaded
    shared machine; on an idle machine both agree."""
    if warmup:
        fn()
    calls, wall, cpu = 0, [], []
    start = time.perf_counter()
    while calls < min_calls or time.perf_counter() - start < seconds:
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        calls += 1
    return float(np.median(wall)), float(np.median(cpu))


def measure_env(case: Case, seconds: float) -> tuple[float, float]:
    """Wall and CPU seconds per batched step."""
    env = registry.make_vec(f"pszoo/{case.task}-v0", num_envs=case.num_envs, seed=0, n_agents=case.n_agents)
    env.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (16, *env.task.action_shape))
    k = [0]

    def step():
        env.step(actions[k[0] % 16])
        k[0] += 1

    return _time(step, seconds)


# ------------------------------------------------------------------ baseline
def naive_rendezvous_step(state: list[list[float]], actions: np.ndarray, comm: float, size: float = 100.0):
    """One double-integrator rendezvous step, agent by agent, with observations and reward."""
    n = len(state)
    for i in range(n):
        x, y, th, v, w = state[i]
        a0, a1 = float(actions[i, 0]) * 10.0, float(actions[i, 1]) * math.pi
        for _ in range(10):
            v = min(max(v * 0.99 + 0.01 * a0, -10.0), 10.0)
            w = min(max(w * 0.99 + 0.01 * a1, -math.pi), math.pi)
            x = min(max(x + 0.01 * v * math.cos(th), 0.0), size)
            y = min(max(y + 0.01 * v * math.sin(th), 0.0), size)
            th = (th + 0.01 * w) % (2 * math.pi)
        state[i] = [x, y, th, v, w]
    obs, total = [], 0.0
    for i in range(n):
        xi, yi, ti, vi, _ = state[i]
        rows = []
        for j in range(n):
            if i == j:
                continue
            xj, yj, tj, vj, _ = state[j]
            dx, dy = xj - xi, yj - yi
            d = math.hypot(dx, dy)
            if j > i:
                total += min(d, comm)
            if d <= comm:
                b = math.atan2(dy, dx) - ti
                o = math.atan2(-dy, -dx) - tj
                rv = (vi * math.cos(ti) - vj * math.cos(tj), vi * math.sin(ti) - vj * math.sin(tj))
                rows.append([d / comm, math.cos(b), math.sin(b), math.cos(o), math.sin(o), rv[0] / 20, rv[1] / 20])
        wall = min(xi, yi, size - xi, size - yi)
        obs.append((np.array(rows, dtype=np.float32), wall))
    reward = -total / (n * (n - 1) / 2 * comm) - 1e-3 * float(np.linalg.norm(actions))
    return obs, reward


def measure_baseline(n_agents: int, seconds: float, comm: float = 100.0) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    state = [[*rng.uniform(5, 95, 2), rng.uniform(0, 2 * math.pi), 0.0, 0.0] for _ in range(n_agents)]
    actions = rng.uniform(-1, 1, (n_agents, 2))
    big = n_agents > 200  # one call takes seconds: no warm-up, a single call
    return _time(lambda: naive_rendezvous_step(state, actions, comm), seconds, 1 if big else 3, warmup=not big)


def run(seconds: float = 2.0) -> list[dict]:
    rows = []
    baselines: dict[int, tuple[float, float]] = {}
    for case in CASES:
        n = case.n_agents
        if n not in baselines:
            baselines[n] = measure_baseline(n, 0.0 if n > 200 else seconds, 40.0 if "Local" in case.task else 100.0)
        wall, cpu = measure_env(case, seconds)
        base_wall, base_cpu = baselines[n]
        rows.append(
            dict(
                case=f"{case.task} N={n} E={case.num_envs}",
                env_steps=case.num_envs / wall,
                env_steps_cpu=case.num_envs / cpu,
                agent_steps=case.num_envs * n / wall,
                ms_per_env_step=1000 * wall / case.num_envs,
                ms_per_env_step_cpu=1000 * cpu / case.num_envs,
                baseline=1.0 / base_wall,
                ratio=case.num_envs * base_wall / wall,
                target=TARGETS.get((case.task, n, case.num_envs), ""),
            )
        )
    return rows


def format_table(rows: list[dict]) -> str:
    head = (
        "| case | env-steps/s (wall) | env-steps/s (CPU) | agent-steps/s (wall) | ms/env-step (wall / CPU) "
        "| naive baseline env-steps/s | ratio (wall) | target |"
    )
    lines = [head, "|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['env_steps']:.0f} | {r['env_steps_cpu']:.0f} | {r['agent_steps']:.0f} "
            f"| {r['ms_per_env_step']:.3f} / {r['ms_per_env_step_cpu']:.3f} | {r['baseline']:.2f} "
            f"| {r['ratio']:.1f}x | {r['target']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.5 s per measurement instead of 2 s")
    p.add_argument("--seconds", type=float, default=None)
    args = p.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else (0.5 if args.quick else 2.0)
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {os.cpu_count()} CPUs, load average {load:.1f} at start")
    print(format_table(run(seconds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
