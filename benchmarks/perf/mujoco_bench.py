"""Throughput of the MuJoCo ProMP tasks: episodes/s of ``evaluate`` at K=1 and K=64.

Each task is compared with a reference measured in the same run: the same episode simulated the
way fancy_gym does it — one ``MjData``, a Python loop over control steps computing the PD torque
in numpy (:class:`episodic_envs.controllers.PDController`, sample-and-hold) and calling
``mj_step`` once per physics step from Python. fancy_gym itself is measured against ours in one run
by :mod:`benchmarks.perf.fancy_gym_anchor` (it needs its own venv).

Run ``python -m benchmarks.perf.mujoco_bench``; ``--reps`` rounds (each a block; the sides
alternate), ``--k`` sets the batch size. Writes ``benchmarks/perf/results/mujoco_bench.json``
(:mod:`benchmarks.perf.record`); fancy_gym itself is README's peer (the anchor's record).
"""

from __future__ import annotations

import argparse
import os

import gymnasium as gym
import mujoco
import numpy as np

import registry  # noqa: F401
from benchmarks.perf.record import Recorder, Side, format_rows
from episodic_envs import mujoco_core as mc
from episodic_envs.controllers import PDController
from episodic_envs.mujoco_model import MujocoModel

TASKS = ("pszoo/TableTennisProMP-v1", "pszoo/BeerPongProMP-v1", "pszoo/HopperJumpProMP-v0")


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


def bench(task_id: str, k: int, reps: int, n_ref: int, rec: Recorder) -> list[dict]:
    """``reps`` rounds of: evaluate at K=1, at K=``k``, and ``n_ref`` reference-loop episodes; two rows."""
    env = gym.make(task_id).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    p1 = rng.uniform(-0.2, 0.2, (1, env.param_dim)) * env.param_bound
    pk = rng.uniform(-0.2, 0.2, (k, env.param_dim)) * env.param_bound
    env.evaluate(pk, seeds=0)  # warm-up: thread pool, model copies
    torque_model = env.model.build_model("torque")
    threads = env.model.sim.n_threads
    name = task_id.split("/")[1]
    k1 = Side(f"{name} evaluate, K=1, {threads} thread(s)", "episodes")
    kk = Side(f"{name} evaluate, K={k}, {threads} thread(s)", "episodes")
    ref = Side("the same episodes the fancy_gym way (one MjData, Python loop, PD torque in numpy, one mj_step "
               "per call)", "episodes")  # fmt: skip
    for _ in range(reps):
        k1.time(lambda: env.evaluate(p1, seeds=0), 1)
        kk.time(lambda: env.evaluate(pk, seeds=0), k)
        ref.time(lambda: [reference_episode(env.model, torque_model, p1[0], s) for s in range(n_ref)], n_ref)
    steps = env.model.n_steps
    env.close()
    ew = (f"full episodes of {steps} control steps on both sides (the same task model and PD controller; the "
          "reference re-simulates the K=1 parameters); CPU time of all threads")
    return [rec.add(f"{name}_K{kk_}", f"{name} evaluate K={kk_} vs a per-step Python MuJoCo loop", side, ref,
                    equal_work=ew, headline=False)
            for kk_, side in ((1, k1), (k, kk))]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=64)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--n-ref", type=int, default=2, help="reference episodes per measurement")
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = ap.parse_args(argv)
    rec = Recorder("mujoco_bench", "benchmarks.perf.mujoco_bench", argv)
    print(f"MuJoCo {mujoco.__version__}, {os.cpu_count()} CPUs (load {rec.load_before[0]:.1f}), K={args.k}\n")
    rows = []
    for task_id in args.tasks:
        rows += bench(task_id, args.k, args.reps, args.n_ref, rec)
    print(format_rows(rows))
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
