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


def _time(fn: Callable[[], object], seconds: float, min_calls: int = 3) -> float:
    """Seconds per call of ``fn`` (median of batches, after one warm-up call)."""
    fn()
    calls, times = 0, []
    start = time.perf_counter()
    while calls < min_calls or time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        calls += 1
    return float(np.median(times))


def measure_env(case: Case, seconds: float) -> float:
    """Seconds per batched step."""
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


def measure_baseline(n_agents: int, seconds: float) -> float:
    rng = np.random.default_rng(0)
    state = [[*rng.uniform(5, 95, 2), rng.uniform(0, 2 * math.pi), 0.0, 0.0] for _ in range(n_agents)]
    actions = rng.uniform(-1, 1, (n_agents, 2))
    return _time(lambda: naive_rendezvous_step(state, actions, 100.0), seconds)


def run(seconds: float = 2.0) -> list[dict]:
    rows = []
    baselines: dict[int, float] = {}
    for case in CASES:
        n = case.n_agents
        if n not in baselines and n <= 100:
            baselines[n] = measure_baseline(n, seconds)
        per_step = measure_env(case, seconds)
        env_steps = case.num_envs / per_step
        base = baselines.get(n)
        rows.append(
            dict(
                case=f"{case.task} N={n} E={case.num_envs}",
                env_steps=env_steps,
                agent_steps=env_steps * n,
                ms_per_step=1000 * per_step,
                ms_per_env_step=1000 * per_step / case.num_envs,
                baseline=None if base is None else 1.0 / base,
                ratio=None if base is None else env_steps * base,
                target=TARGETS.get((case.task, n, case.num_envs), ""),
            )
        )
    return rows


def format_table(rows: list[dict]) -> str:
    head = "| case | env-steps/s | agent-steps/s | ms per env step | naive baseline env-steps/s | ratio | target |"
    lines = [head, "|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        base = "—" if r["baseline"] is None else f"{r['baseline']:.0f}"
        ratio = "—" if r["ratio"] is None else f"{r['ratio']:.1f}x"
        lines.append(
            f"| {r['case']} | {r['env_steps']:.0f} | {r['agent_steps']:.0f} | {r['ms_per_env_step']:.3f} "
            f"| {base} | {ratio} | {r['target']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.5 s per measurement instead of 2 s")
    p.add_argument("--seconds", type=float, default=None)
    args = p.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else (0.5 if args.quick else 2.0)
    print(format_table(run(seconds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
