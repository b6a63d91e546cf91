"""Where a MuJoCo ProMP episode's CPU time goes, and how far physics alone is from a speed target.

Not a timed test (issue 23.6). For each task it runs ``evaluate`` on K episodes with one MuJoCo
thread, with a CPU timer around :meth:`BatchedSim.run <episodic_envs.mujoco_core.BatchedSim.run>`
(the ``mujoco.rollout`` calls, i.e. ``mj_step`` plus the state/sensor recording), and reports per
episode:

* ``total``: process CPU ms of ``evaluate``; ``rollout``: ms inside the rollouts; ``python``: the
  rest (set-up, ProMP trajectories, PD controls, rewards, validity checks);
* ``us/step``: rollout CPU per physics step;
* the same recorded rollouts replayed on copies of the model with MuJoCo's contact handling
  (``mjDSBL_CONTACT``) and all constraints (``mjDSBL_CONSTRAINT``) switched off. Those are *not*
  the task's physics; they bound from below what ``mj_step`` costs on this model whatever the
  contacts do (kinematics, inertia, actuation, integration remain);
* where ``mj_step``'s time goes: MuJoCo's own pipeline timers (``MjData.timer``, per physics step:
  kinematics, inertia, collision broad and narrow phase, constraint making, velocity, actuation,
  constraint solver, integration), read from replays of the recorded rollouts with ``mjcb_time``
  set to OpenMP's ``omp_get_wtime`` (a C function from libgomp, so the timer adds no Python call);
  that is a wall clock, so each replay's stages are scaled to its process CPU time
  (:func:`stage_times`); omitted, with a note, where libgomp cannot be loaded;
* with ``--anchor`` (default: the committed ``fancy_gym_anchor`` record), fancy_gym's CPU ms per
  episode from that record and the per-physics-step budget ours would need for ``--target`` x;
* with ``--variants``: physics-changing options (:data:`VARIANTS`: integrator, solver tolerance and
  iterations, half the physics steps per control step) against the registered task, interleaved
  rounds of ``evaluate`` at ``--variant-scales``: CPU per episode (median over rounds) and how far
  the results drift (mean / max ``|Δ return|``, episodes whose ``is_success`` flips, episodes
  flagged unstable). These are measurements, not task options: the registered tasks keep their
  physics (issue 23.6).

    python -m benchmarks.perf.mujoco_profile
    python -m benchmarks.perf.mujoco_profile --tasks pszoo/HopperJumpProMP-v0 --k 16 --rounds 2
    python -m benchmarks.perf.mujoco_profile --variants --k 32 --rounds 3

Prints a table (``--json PATH`` also writes the numbers); writes no record.
"""

from __future__ import annotations

import argparse
import copy
import ctypes
import ctypes.util
import json
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import registry  # noqa: F401
from benchmarks.perf.record import RESULTS
from episodic_envs import mujoco_core as mc
from episodic_envs.mujoco_model import MujocoModel

TASKS = ("pszoo/TableTennisProMP-v1", "pszoo/BeerPongProMP-v1", "pszoo/HopperJumpProMP-v0")
#: model variants replayed on the recorded rollouts: label -> mjtDisableBit flags
FLOORS = {
    "no contacts": int(mujoco.mjtDisableBit.mjDSBL_CONTACT),
    "no constraints": int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT),
}

Call = tuple[np.ndarray, np.ndarray, Any, int]

#: MuJoCo pipeline timers reported per physics step (``mjtTimer`` names without ``mjTIMER_``), outer first
STAGES = ("STEP", "FORWARD", "POSITION", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD",
          "COL_NARROW", "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION", "CONSTRAINT", "ADVANCE")  # fmt: skip


@dataclass(frozen=True)
class Variant:
    """A physics-changing option set: ``opt`` attributes of ``MjModel.opt`` and ``half_steps``: half the
    physics steps per control step (``frame_skip // 2``, at least 1, at the timestep that keeps the
    control step)."""

    opt: dict[str, Any] = field(default_factory=dict)
    half_steps: bool = False


VARIANTS: dict[str, Variant] = {
    "Euler": Variant({"integrator": int(mujoco.mjtIntegrator.mjINT_EULER)}),
    "implicit-fast": Variant({"integrator": int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)}),
    "tolerance 1e-6": Variant({"tolerance": 1e-6}),
    "2 solver iterations": Variant({"iterations": 2}),
    "half the physics steps": Variant(half_steps=True),
    "Euler, half the physics steps": Variant({"integrator": int(mujoco.mjtIntegrator.mjINT_EULER)}, True),
}


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=list(TASKS), help="episodic MuJoCo ProMP task ids")
    ap.add_argument("--k", type=int, default=64, help="episodes per evaluate call")
    ap.add_argument("--rounds", type=int, default=3, help="timed calls per task (medians are reported)")
    ap.add_argument("--scale", type=float, default=0.1, help="parameter std around the zero ProMP")
    ap.add_argument("--target", type=float, default=10.0, help="speed target against fancy_gym (x)")
    ap.add_argument("--anchor", type=Path, default=RESULTS / "fancy_gym_anchor.json", help="anchor record")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    ap.add_argument("--variants", action="store_true", help="also measure the physics-changing VARIANTS")
    ap.add_argument("--variant-scales", type=float, nargs="+", default=[0.1, 0.5],
                    help="parameter stds of the --variants batches")  # fmt: skip
    args = ap.parse_args(argv)
    if not all(v >= 0 for v in args.variant_scales):
        ap.error(f"--variant-scales must be >= 0, got {args.variant_scales}")
    for name in ("k", "rounds"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if not (args.scale >= 0 and args.target > 0):
        ap.error(f"--scale must be >= 0 and --target > 0, got {args.scale}, {args.target}")
    return args


def fancy_cpu_ms(anchor: Path) -> dict[str, float]:
    """Our task id -> fancy_gym's median CPU ms per episode in the anchor record (empty if absent)."""
    if not anchor.exists():
        return {}
    from benchmarks.perf.fancy_gym_anchor import PAIRS

    rows = {r["key"]: r for r in json.loads(anchor.read_text())["rows"]}
    out = {}
    for pair in PAIRS.values():
        row = next((r for key, r in rows.items() if key.startswith(f"{pair.label}_K") and r.get("headline")), None)
        if row is not None:
            base = row["baseline"]
            out[pair.ours] = 1e3 * statistics.median(c / w for c, w in zip(base["cpu_s"], base["work"]))
    return out


def _cpu(fn: Callable[[], object]) -> float:
    t = time.process_time()
    fn()
    return time.process_time() - t


def profile_task(task_id: str, k: int, rounds: int, scale: float) -> dict[str, Any]:
    """Median per-episode CPU split of ``evaluate`` and the physics floors (see the module docstring)."""
    try:
        env = gym.make(task_id, n_threads=1)
    except TypeError as exc:  # tasks without a MuJoCo thread pool take no n_threads
        raise ValueError(f"{task_id!r} is not a MuJoCo ProMP task ({exc})") from exc
    try:
        model = env.unwrapped.model
        if not isinstance(model, MujocoModel):
            raise ValueError(f"{task_id!r} is not a MuJoCo ProMP task (its model is {type(model).__name__})")
        sim = model.sim
        rng = np.random.default_rng(0)
        low, high = env.action_space.low, env.action_space.high
        params = np.clip(scale * rng.standard_normal((k, model.param_dim)), low, high)
        env.unwrapped.evaluate(params[:2], seeds=0)  # warm-up
        calls: list[Call] = []
        inside = [0.0]
        run = sim.run

        def timed_run(state: np.ndarray, control: np.ndarray, models: Any = None, spec: int = mc.CTRL_SPEC) -> Any:
            calls.append((state.copy(), control.copy(), models, spec))
            t = time.process_time()
            out = run(state, control, models, spec)
            inside[0] += time.process_time() - t
            return out

        sim.run = timed_run  # type: ignore[method-assign]
        totals, rollouts = [], []
        try:
            for r in range(rounds):
                calls.clear()
                inside[0] = 0.0
                totals.append(_cpu(lambda: env.unwrapped.evaluate(params, seeds=r)))  # noqa: B023
                rollouts.append(inside[0])
        finally:
            del sim.run
        steps = k * model.n_steps * model.frame_skip
        floors = {}
        roller = mujoco.rollout.Rollout(nthread=0)
        try:
            for label, flags in FLOORS.items():
                variant = copy.copy(sim.model)
                variant.opt.disableflags |= flags

                def replay(variant: mujoco.MjModel = variant) -> None:
                    data = mujoco.MjData(variant)
                    for state, control, models, spec in calls:
                        mdl = variant if models is None else [_with_flags(m, variant.opt.disableflags) for m in models]
                        roller.rollout(mdl, data, state, control, control_spec=spec)

                floors[label] = 1e6 * min(_cpu(replay) for _ in range(rounds)) / steps
        finally:
            roller.close()
        stages = stage_times(sim.model, calls, steps, rounds)
        total, roll = statistics.median(totals), statistics.median(rollouts)
        return {
            "stage_us_per_step": stages,
            "task": task_id,
            "physics_steps_per_episode": model.n_steps * model.frame_skip,
            "total_ms": 1e3 * total / k,
            "rollout_ms": 1e3 * roll / k,
            "python_ms": 1e3 * (total - roll) / k,
            "us_per_step": 1e6 * roll / steps,
            "floor_us_per_step": floors,
        }
    finally:
        env.close()


def stage_clock() -> Any:
    """A C function ``double f(void)`` for ``mjcb_time``: libgomp's ``omp_get_wtime``, or None if absent."""
    name = ctypes.util.find_library("gomp")
    if name is None:
        return None
    try:
        fn = ctypes.CDLL(name).omp_get_wtime
    except (OSError, AttributeError):
        return None
    fn.restype, fn.argtypes = ctypes.c_double, []
    return fn


def stage_times(model: mujoco.MjModel, calls: Sequence[Call], steps: int, rounds: int = 1) -> dict[str, float]:
    """CPU µs per physics step of each of :data:`STAGES` in replays of the recorded ``calls`` (empty
    without a clock; see the module docstring).

    MuJoCo's timers run on the wall clock; each replay's stage times are scaled by its process CPU
    time over its wall ``STEP`` total, so time the process spent preempted (a loaded machine) is
    spread over the stages in proportion instead of inflating them. Median over ``rounds`` replays.
    A stage run several times per step (RK4: 4 forward passes) reports the sum.
    """
    clock = stage_clock()
    if clock is None:
        return {}
    ids = {n: int(getattr(mujoco.mjtTimer, f"mjTIMER_{n}")) for n in STAGES}
    per_round: list[dict[str, float]] = []
    roller = mujoco.rollout.Rollout(nthread=0)
    try:
        for _ in range(rounds):
            data = mujoco.MjData(model)
            mujoco.set_mjcb_time(clock)
            try:
                c = time.process_time()
                for state, control, models, spec in calls:
                    mdl = model if models is None else list(models)
                    roller.rollout(mdl, data, state, control, control_spec=spec)
                cpu = time.process_time() - c
            finally:
                mujoco.set_mjcb_time(None)
            wall = data.timer[ids["STEP"]].duration  # seconds (omp_get_wtime)
            scale = cpu / wall if wall > 0 else 0.0
            per_round.append({n: 1e6 * scale * data.timer[i].duration / steps for n, i in ids.items()})
    finally:
        roller.close()
    return {n: statistics.median(r[n] for r in per_round) for n in STAGES}


def apply_variant(model: MujocoModel, variant: Variant) -> None:
    """Set ``variant`` on a task model: on ``sim.model`` and on its cached per-row copies (later copies
    are made from ``sim.model``). The control step ``dt`` and so the ProMP stay as they are."""
    models = [model.sim.model, *model.sim._copies]
    if variant.half_steps:
        model.frame_skip = max(1, model.frame_skip // 2)  # instance attribute: the class keeps its value
    for m in models:
        for key, value in variant.opt.items():
            setattr(m.opt, key, value)
        if variant.half_steps:
            m.opt.timestep = model.dt / model.frame_skip


def measure_variants(task_id: str, k: int, rounds: int, scales: Sequence[float]) -> list[dict[str, Any]]:
    """Per :data:`VARIANTS` entry and scale: CPU per episode against the registered task and the drift of
    its results (see the module docstring); rounds interleave the task and its variants."""
    envs = {"registered": gym.make(task_id, n_threads=1).unwrapped}
    try:
        for name, variant in VARIANTS.items():
            envs[name] = gym.make(task_id, n_threads=1).unwrapped
            apply_variant(envs[name].model, variant)
        ref = envs["registered"]
        rows = []
        for scale in scales:
            bound = np.broadcast_to(np.asarray(ref.param_bound, dtype=np.float64), (ref.param_dim,))
            params = np.clip(scale * np.random.default_rng(1).standard_normal((k, ref.param_dim)), -bound, bound)
            cpu: dict[str, list[float]] = {n: [] for n in envs}
            outs: dict[str, dict[str, np.ndarray]] = {}
            for env in envs.values():  # warm-up (first-call costs are nobody's physics)
                env.evaluate(params[:2], seeds=0)
            for r in range(rounds):
                for n, env in envs.items():
                    c = time.process_time()
                    outs[n] = env.evaluate(params, seeds=r)
                    cpu[n].append((time.process_time() - c) / k)
            base, base_cpu = outs["registered"], statistics.median(cpu["registered"])
            for n in VARIANTS:
                o = outs[n]
                dr = np.abs(o["return"] - base["return"])
                rows.append({
                    "task": task_id, "variant": n, "scale": scale, "episodes": k,
                    "cpu_ms_per_episode": 1e3 * statistics.median(cpu[n]),
                    "registered_cpu_ms_per_episode": 1e3 * base_cpu,
                    "speedup": base_cpu / statistics.median(cpu[n]),
                    "mean_abs_return_change": float(dr.mean()), "max_abs_return_change": float(dr.max()),
                    "identical_returns": float(np.mean(dr == 0)),
                    "success_flips": float(np.mean(o["is_success"] != base["is_success"])),
                    "success_rate": {"registered": float(base["is_success"].mean()),
                                     "variant": float(o["is_success"].mean())},
                    "unstable": {"registered": int(base["unstable"].sum()), "variant": int(o["unstable"].sum())},
                })  # fmt: skip
        return rows
    finally:
        for env in envs.values():
            env.close()


def _with_flags(model: mujoco.MjModel, flags: int) -> mujoco.MjModel:
    out = copy.copy(model)
    out.opt.disableflags = flags
    return out


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    args = parse_args(argv)
    fancy = fancy_cpu_ms(args.anchor)
    rows = []
    for task_id in args.tasks:
        row = profile_task(task_id, args.k, args.rounds, args.scale)
        if task_id in fancy:
            row["fancy_gym_ms"] = fancy[task_id]
            row["budget_us_per_step"] = 1e3 * fancy[task_id] / args.target / row["physics_steps_per_episode"]
        rows.append(row)
        floors = ", ".join(f"{lab} {v:.2f}" for lab, v in row["floor_us_per_step"].items())
        budget = f"; {args.target:g}x fancy_gym needs <= {row['budget_us_per_step']:.2f}" if task_id in fancy else ""
        print(
            f"{task_id}: {row['total_ms']:.2f} ms CPU/episode = rollout {row['rollout_ms']:.2f} + python "
            f"{row['python_ms']:.2f}; {row['physics_steps_per_episode']} physics steps at "
            f"{row['us_per_step']:.2f} us (floors: {floors}){budget} us/step"
        )
        if row["stage_us_per_step"]:
            st = row["stage_us_per_step"]
            parts = [f"{n.lower()} {v:.2f} ({100 * v / st['STEP']:.0f}%)" for n, v in st.items() if n != "STEP"]
            print(f"  stages, CPU us/step (share of mj_step): step {st['STEP']:.2f}; " + ", ".join(parts))
        else:
            print("  stages: libgomp's omp_get_wtime not found; MuJoCo's timers need a C clock")
    variants = []
    if args.variants:
        for task_id in args.tasks:
            for v in measure_variants(task_id, args.k, args.rounds, args.variant_scales):
                variants.append(v)
                print(
                    f"{task_id} scale {v['scale']:g}, {v['variant']}: {v['cpu_ms_per_episode']:.2f} ms/episode "
                    f"({v['speedup']:.2f}x); |dR| mean {v['mean_abs_return_change']:.3g} max "
                    f"{v['max_abs_return_change']:.3g}; identical {100 * v['identical_returns']:.0f}%; success "
                    f"flips {100 * v['success_flips']:.1f}%; unstable {v['unstable']['variant']} "
                    f"(registered {v['unstable']['registered']})"
                )
    if args.json is not None:
        args.json.write_text(json.dumps({"tasks": rows, "variants": variants}, indent=1) + "\n")
    return rows


if __name__ == "__main__":
    main()
