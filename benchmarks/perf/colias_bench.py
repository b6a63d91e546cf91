"""Throughput of the chapter-3 tasks on pymunk against the unicycle rendezvous (not a timed test).

Prints env-steps/s of ``pszoo/Edge-v0`` and ``pszoo/Link-v0`` (batched, N = 10, E = 32) and of
``pszoo/RendezvousGlobal-v0`` at the same E * N, measured interleaved in the same run, the ratio
(the cost of rigid-body physics and sensors), and how much of an edge step the physics takes.
Issue target: edge N = 10, E = 32 >= 2 000 env-steps/s. Run::

    python -m benchmarks.perf.colias_bench            # 3 rounds of 2 s per case
    python -m benchmarks.perf.colias_bench --quick    # 3 rounds of 0.5 s
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import registry
from benchmarks.perf.swarm_bench import _time

N, E = 10, 32
CASES = {
    "Edge (2D, eta=2)": ("pszoo/Edge-v0", {}),
    "Link (2DSP, eta=2)": ("pszoo/Link-v0", {}),
    "RendezvousGlobal (set)": ("pszoo/RendezvousGlobal-v0", {}),
}


def _stepper(task_id: str, kwargs: dict):
    env = registry.make_vec(task_id, num_envs=E, seed=0, n_agents=N, **kwargs)
    env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (16, *env.task.action_shape))
    k = [0]

    def step() -> None:
        env.step(actions[k[0] % 16])
        k[0] += 1

    return env, step


def run(seconds: float, rounds: int = 3) -> dict[str, dict[str, float]]:
    steppers = {name: _stepper(*spec) for name, spec in CASES.items()}
    wall: dict[str, list[float]] = {n: [] for n in CASES}
    cpu: dict[str, list[float]] = {n: [] for n in CASES}
    for _ in range(rounds):  # interleaved, so load changes hit every case alike
        for name, (_, step) in steppers.items():
            w, c = _time(step, seconds)
            wall[name].append(w)
            cpu[name].append(c)
    # the physics alone (ColiasDynamics.step) inside the edge env
    edge = steppers["Edge (2D, eta=2)"][0].task
    a = np.random.default_rng(1).uniform(-1, 1, edge.action_shape)
    move = edge.alive.copy()
    phys_w, phys_c = _time(lambda: edge.motion.step(edge.pos, edge.theta, edge.vel, a, move), seconds)
    out = {}
    for name in CASES:
        w, c = float(np.median(wall[name])), float(np.median(cpu[name]))
        out[name] = dict(env_steps=E / w, env_steps_cpu=E / c, wall=w, cpu=c)
    out["physics"] = dict(wall=phys_w, cpu=phys_c)
    return out


def format_table(res: dict[str, dict[str, float]]) -> str:
    ref = res["RendezvousGlobal (set)"]
    lines = [
        f"| task (N={N}, E={E}) | env-steps/s (wall) | env-steps/s (CPU) | vs rendezvous (wall / CPU) |",
        "|---|---:|---:|---:|",
    ]
    for name in CASES:
        r = res[name]
        lines.append(
            f"| {name} | {r['env_steps']:.0f} | {r['env_steps_cpu']:.0f} "
            f"| {r['env_steps'] / ref['env_steps']:.3f} / {r['env_steps_cpu'] / ref['env_steps_cpu']:.3f} |"
        )
    edge, phys = res["Edge (2D, eta=2)"], res["physics"]
    lines.append(
        f"\nphysics (ColiasDynamics.step, 5 pymunk sub-steps x {E} spaces): {1000 * phys['wall']:.2f} ms of an edge "
        f"step's {1000 * edge['wall']:.2f} ms (CPU {1000 * phys['cpu']:.2f} of {1000 * edge['cpu']:.2f})"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.5 s per measurement instead of 2 s")
    args = p.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {os.cpu_count()} CPUs, load average {load:.1f} at start")
    print(format_table(run(0.5 if args.quick else 2.0)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
