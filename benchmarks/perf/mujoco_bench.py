"""Throughput of the MuJoCo ProMP tasks: episodes/s of ``evaluate`` at K=1 and K=64.

Each task is compared with a reference measured in the same run: the same episode simulated the
way fancy_gym does it — one ``MjData``, a Python loop over control steps computing the PD torque
in numpy (:class:`episodic_envs.controllers.PDController`, sample-and-hold) and calling
``mj_step`` once per physics step from Python. fancy_gym itself is measured against ours in one run
by :mod:`benchmarks.perf.fancy_gym_anchor` (it needs its own venv).

Run ``python -m benchmarks.perf.mujoco_bench`` (or ``python benchmarks/perf/mujoco_bench.py``);
``--reps`` repeats each measurement (best of), ``--k`` sets the batch size.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

if __package__ in (None, ""):  # run as a plain script: make the repository importable
    sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import registry  # noqa: E402,F401
from episodic_envs import mujoco_core as mc  # noqa: E402
from episodic_envs.controllers import PDController  # noqa: E402
from episodic_envs.mujoco_model import MujocoModel  # noqa: E402

TASKS = ("pszoo/TableTennisProMP-v0", "pszoo/BeerPongProMP-v0", "pszoo/HopperJumpProMP-v0")


def reference_episode(task: MujocoModel, model: mujoco.MjModel, params: np.ndarray, seed: int) -> float:
    """One episode the fancy_gym way (Python loop, PD torque in numpy, one mj_step per call); returns R_task."""
    sim = mc.BatchedSim(model, n_threads=1)
    try:
        eps = task.setup(sim, [np.random.default_rng(seed)])
        q_des, qd_des = task.promp.trajectory(params[None], start_pos=task.q_start(sim, eps))
        pd = PDController(task.kp, task.kd, limit=1.0)
        d = mujoco.MjData(model)
        mujoco.mj_setState(model, d, eps.init_state[0], mc.FULL_STATE)
        fs = task.frame_skip
        states = np.empty((1, task.n_steps * fs, sim.nstate))
        sens = np.empty((1, task.n_steps * fs, model.nsensordata))
        ctrl = np.zeros(model.nu)
        phase = 0
        for t in range(task.n_steps):
            if t in task.events:
                s = np.empty(sim.nstate)
                mujoco.mj_getState(model, d, s, mc.FULL_STATE)
                s = task.apply_event(sim, task.events.index(t), s[None].copy(), eps)[0]
                mujoco.mj_setState(model, d, s, mc.FULL_STATE)
                phase += 1
            ctrl[: task.n_dof] = pd(d.qpos[task.qadr], d.qvel[task.dadr], q_des[0, t], qd_des[0, t])
            control = np.concatenate([ctrl, task.extra_controls(phase)])
            for i in range(fs):
                mujoco.mj_setState(model, d, control, task.control_spec)
                mujoco.mj_step(model, d)
                mujoco.mj_getState(model, d, states[0, t * fs + i], mc.FULL_STATE)
                sens[0, t * fs + i] = d.sensordata
        out = task.task_reward(sim, mc.Recording(states, sens), eps)
        return float(out["task_reward"][0])
    finally:
        sim.close()


def _best_time(fn, reps: int) -> tuple[float, float]:  # noqa: ANN001
    """Best wall time and best process CPU time (all threads) of ``reps`` calls."""
    wall, cpu = np.inf, np.inf
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    return wall, cpu


def bench(task_id: str, k: int, reps: int, n_ref: int) -> dict[str, float]:
    """Wall and CPU seconds per episode of evaluate at K=1 and K=k, and of the reference loop."""
    env = gym.make(task_id).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    p1 = rng.uniform(-0.2, 0.2, (1, env.param_dim)) * env.param_bound
    pk = rng.uniform(-0.2, 0.2, (k, env.param_dim)) * env.param_bound
    env.evaluate(pk, seeds=0)  # warm-up: thread pool, model copies
    t1, c1 = _best_time(lambda: env.evaluate(p1, seeds=0), reps)
    tk, ck = _best_time(lambda: env.evaluate(pk, seeds=0), reps)
    torque_model = env.model.build_model("torque")
    tref, cref = _best_time(lambda: [reference_episode(env.model, torque_model, p1[0], s) for s in range(n_ref)], reps)
    threads = env.model.sim.n_threads
    env.close()
    return {
        "k1": t1,
        "c1": c1,
        "kk": tk / k,
        "ck": ck / k,
        "ref": tref / n_ref,
        "cref": cref / n_ref,
        "threads": threads,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=64)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--n-ref", type=int, default=2, help="reference episodes per measurement")
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = ap.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"MuJoCo {mujoco.__version__}, {os.cpu_count()} CPUs (load {load:.1f}), K={args.k}, best of {args.reps}; "
        "wall ms per episode (CPU ms per episode, all threads, in brackets)\n"
    )
    print(f"| task | threads | ref. loop | K=1 | K={args.k} | K={args.k} ep/s | vs ref. K=1 / K={args.k} (wall) |")
    print("|---|---|---|---|---|---|---|")
    for task_id in args.tasks:
        r = bench(task_id, args.k, args.reps, args.n_ref)
        print(
            f"| {task_id.split('/')[1]} | {r['threads']} | {1e3 * r['ref']:.1f} ({1e3 * r['cref']:.1f}) | "
            f"{1e3 * r['k1']:.1f} ({1e3 * r['c1']:.1f}) | {1e3 * r['kk']:.2f} ({1e3 * r['ck']:.2f}) | "
            f"{1 / r['kk']:.0f} | {r['ref'] / r['k1']:.1f}x / {r['ref'] / r['kk']:.1f}x |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
