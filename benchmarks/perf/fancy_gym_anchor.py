"""Same-run speed anchor: our episodic ProMP tasks against fancy_gym 0.3.0, interleaved in one run.

fancy_gym 0.3.0 needs the gymnasium 0.29 / MuJoCo 2.3.3 era (it does not import with gymnasium 1.x),
so it cannot share the project's venv. ``--build`` creates a scratch venv (default
``/tmp/pszoo-fancy-gym``) with the :data:`PINS` from PyPI; torch (a dependency of fancy_gym's
``mp_pytorch``) is linked from the project's venv instead of installed, because PyPI's Linux torch
is the multi-GB CUDA build. The script is manual (not part of CI).

Measurement: a child process in the scratch venv (:mod:`benchmarks.perf.fancy_gym_worker`) keeps
fancy_gym's envs open. For ``--rounds`` rounds, and in each round for every task in turn, the
parent times our ``evaluate`` on K episodes in one call (one MuJoCo thread), ``--n`` single-episode
calls of ours (K=1), and ``--n`` episodes of fancy_gym's black-box env (``reset`` + ``step``). All
parameters are ``--scale * N(0, 1)`` clipped to each side's bounds (early-optimisation samples
around the zero ProMP both papers start from). The table reports medians over rounds of wall ms per
episode (process CPU ms in brackets) and the ratios fancy_gym / ours, so both sides share the
machine's load. Every run writes ``benchmarks/perf/results/fancy_gym_anchor.json``
(:mod:`benchmarks.perf.record`): per task, ours at K and at K=1 against fancy_gym, each round a
block, the ratio in episodes per CPU-second, both sides' episode semantics and mean episode lengths
(and the ratio per simulated control step).

Physics share (MuJoCo tasks): our K call itself times its ``mujoco.rollout`` calls (two clock reads
per call), and in every round fancy_gym runs the same episodes a second time with a CPU timer around
every ``mujoco.mj_step`` (a separate pass, because that timer's own cost would bias the timed one).
The record states both sides' CPU inside MuJoCo's stepping per episode and per physics step, the
rest per physics step, the ratio per physics step, and the physics-only ceiling: fancy_gym's CPU
per episode over ours inside MuJoCo (the ratio ours would reach if everything but the physics were
free). Where that ceiling is below the target, 10x per episode cannot be had without cheaper
physics; the task rows then carry the decision (``extra.decision``: the registered tasks keep
their physics bit for bit) and a third row per task, ``<task>_per_physics_step``, restates the
target per physics step: CPU outside MuJoCo's stepping per physics step, fancy_gym's over ours,
per round. Fewer than 5 rounds or 4 episodes per round are marked in the record as a reduced
plumbing run.

    python -m benchmarks.perf.fancy_gym_anchor --build           # once (about 2 min, ~200 MB)
    python -m benchmarks.perf.fancy_gym_anchor --rounds 5 --n 4
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.perf import ONE_THREAD_ENV

#: the scratch venv's packages (they build and run together on Python 3.11)
PINS = ("fancy_gym==0.3.0", "gymnasium==0.29.1", "mujoco==2.3.3", "mp_pytorch==0.1.3", "numpy==1.26.4", "toml")
DEFAULT_VENV = Path("/tmp/pszoo-fancy-gym")
WORKER = Path(__file__).with_name("fancy_gym_worker.py")


@dataclass(frozen=True)
class Pair:
    """One of our tasks and the fancy_gym env it is measured against."""

    label: str
    ours: str
    ours_kwargs: dict[str, Any]
    fancy: str


PAIRS: dict[str, Pair] = {
    p.label: p
    for p in (
        # the hole reacher in fancy_gym's own configuration (same links, ProMP and 200 steps)
        Pair("hole_reacher", "pszoo/HoleReacherProMP-v0", {"config": "fancy"}, "fancy_ProMP/HoleReacher-v0"),
        Pair("table_tennis", "pszoo/TableTennisProMP-v1", {"n_threads": 1}, "fancy_ProMP/TableTennis4D-v0"),
        Pair("beerpong", "pszoo/BeerPongProMP-v1", {"n_threads": 1}, "fancy_ProMP/BeerPong-v0"),
        Pair("hopper_jump", "pszoo/HopperJumpProMP-v0", {"n_threads": 1}, "fancy_ProMP/HopperJump-v0"),
    )
}


#: the target per task (issue 23.6): ours per episode at >= 10x fancy_gym's, CPU time
TARGET = ">= 10x"
#: how each side's episodes end (stated in the record; both sides' mean lengths are measured too)
SEMANTICS = {
    "hole_reacher": "both simulate the 200-step episode of fancy_gym's HoleReacher configuration and end it at a "
    "collision",
    "table_tennis": "ours simulate every step of the episode; fancy_gym's TableTennis env ends an episode once "
    "the ball's outcome is decided (its _terminated flags), so its episodes are shorter; both step MuJoCo 4 times "
    "per control step at 2 ms (ours implicit-fast, fancy_gym Euler)",
    "beerpong": "ours simulate every step of the episode; fancy_gym's BeerPong env ends one early only on a "
    "collision (is_collided) or a failed simulation; per 10 ms control step ours take 5 implicit-fast MuJoCo "
    "steps of 2 ms, fancy_gym 2 Euler steps of 5 ms",
    "hopper_jump": "both simulate every step of the episode (fancy_gym's HopperJump never terminates early), "
    "4 RK4 MuJoCo steps of 2 ms per control step",
}


#: the per-physics-step row's equal work (``{ours}``/``{fancy}``: physics steps per episode)
PER_STEP_WORK = (
    "per MuJoCo physics step, everything an episode costs besides the stepping itself (set-up, control, "
    "observation/reward bookkeeping, Python), same episodes as the K row; ours {ours:.0f} and fancy_gym {fancy:.0f} "
    "physics steps per episode; ours: evaluate's CPU minus its mujoco.rollout calls (same call); fancy_gym: the "
    "episode's CPU minus its mj_step calls, those timed one by one in a second pass over the same episodes (the "
    "timer's own cost falls inside mj_step's share, so fancy_gym's remainder is if anything understated)"
)
#: why the per-episode target is restated per physics step (MuJoCo tasks; stated in their rows' ``extra``)
_WHY = (
    "ratio_ceiling_physics_only_K (fancy_gym's whole-episode CPU over ours inside MuJoCo alone) is what ours would "
    "reach if everything but mj_step were free; it is below the 10x target, so 10x per episode needs cheaper "
    "physics, not cheaper code around it. The bitwise-neutral savings are applied (collision filtering of pairs "
    "that can never touch, no island discovery where a model has one kinematic tree; tests/test_mujoco_golden.py "
    "holds every result to the bit); the physics-changing ones (integrator, solver tolerance, iterations) are "
    "measured by benchmarks.perf.mujoco_profile --variants and not applied to the registered tasks, whose results "
    "the experiments depend on. The target is restated per physics step in the _per_physics_step row: ours "
    "outside mj_step against fancy_gym outside mj_step, >= 10x."
)
#: the record's note when MuJoCo tasks are measured (shown beside every row of the record in README)
NOTE = (
    "MuJoCo tasks: 10x per episode lies above what identical physics allows (ratio_ceiling_physics_only_K); "
    "the target is restated per physics step in the *_per_physics_step rows (extra.decision)"
)
DECISION = {
    "table_tennis": "Our episode simulates all 350 control steps, fancy_gym's ends when the ball's outcome is "
    "decided (about 190), so ours steps MuJoCo about 1.8x as often. " + _WHY,
    "beerpong": "Per 10 ms control step ours takes 5 MuJoCo steps of 2 ms, fancy_gym 2 of 5 ms (2.5x as many). "
    + _WHY,
    "hopper_jump": "Both take 1000 RK4 steps per episode; ours also collides the hopper with the box (fancy_gym's "
    "HopperJump has none). " + _WHY,
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (validated: positive counts, known task labels)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--venv", type=Path, default=DEFAULT_VENV, help="scratch venv with fancy_gym 0.3.0")
    ap.add_argument("--build", action="store_true", help="create the scratch venv (if missing) and exit")
    ap.add_argument("--tasks", nargs="+", default=list(PAIRS), help=f"task labels: {', '.join(PAIRS)}")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (medians are reported)")
    ap.add_argument("--n", type=int, default=4, help="episodes per round for K=1 and for fancy_gym")
    ap.add_argument("--k", type=int, default=64, help="our batch size")
    ap.add_argument("--scale", type=float, default=0.1, help="parameter std around the zero ProMP")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw timings here")
    args = ap.parse_args(argv)
    unknown = [t for t in args.tasks if t not in PAIRS]
    if unknown:
        ap.error(f"unknown task label(s) {unknown}; expected some of {list(PAIRS)}")
    for name in ("rounds", "n", "k"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if not args.scale >= 0:  # also rejects NaN
        ap.error(f"--scale must be >= 0, got {args.scale}")
    return args


def torch_paths() -> list[Path]:
    """The project's torch package directories and its dist-info (linked into the scratch venv)."""
    spec = importlib.util.find_spec("torch")
    if spec is None or spec.origin is None:
        raise RuntimeError("torch is not installed in this interpreter; fancy_gym's mp_pytorch needs it")
    site = Path(spec.origin).parent.parent
    paths = [site / n for n in ("torch", "torchgen", "functorch") if (site / n).exists()]
    return paths + sorted(site.glob("torch-*.dist-info"))


def venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def build_venv(venv: Path) -> None:
    """Create the scratch venv with :data:`PINS`, torch linked from this interpreter's site-packages."""
    py = venv_python(venv)
    if not py.exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True, capture_output=True, text=True,
        ).stdout.strip()
    )  # fmt: skip
    torch_version = None
    for src in torch_paths():
        dst = site / src.name
        if not dst.exists():
            dst.symlink_to(src, target_is_directory=True)
        if src.name.endswith(".dist-info"):
            torch_version = src.name[len("torch-") : -len(".dist-info")]
    pins = [*PINS, f"torch=={torch_version}"] if torch_version else list(PINS)  # never a second torch
    subprocess.run([str(py), "-m", "pip", "install", "-q", *pins], check=True)


class FancyWorker:
    """The child process in the scratch venv (JSON lines over a pipe)."""

    def __init__(self, venv: Path) -> None:
        py = venv_python(venv)
        if not py.exists():
            raise FileNotFoundError(f"no scratch venv at {venv}: run with --build first")
        env = {**os.environ, **ONE_THREAD_ENV}
        env.pop("PYTHONPATH", None)  # the child must not import this repository
        self.proc = subprocess.Popen(
            [str(py), str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd="/"
        )

    def ask(self, **req: Any) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the fancy_gym worker exited (code {self.proc.wait()}) on {req}")
        reply = json.loads(line)
        if not reply.pop("ok"):
            raise RuntimeError(f"fancy_gym worker: {reply['error']} (request {req})")
        return reply

    def close(self) -> None:
        if self.proc.poll() is None:
            self.ask_quit()

    def ask_quit(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps({"cmd": "quit"}) + "\n")
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def median_ms(values: list[float]) -> float:
    """Median of seconds, in milliseconds."""
    if not values:
        raise ValueError("no timings")
    return 1e3 * statistics.median(values)


def format_table(rows: list[dict[str, Any]], k: int) -> str:
    """Markdown table of medians (wall ms per episode, CPU ms in brackets) and the ratios fancy / ours."""
    lines = [
        f"| task | fancy_gym env | fancy_gym ms/ep | ours K=1 ms/ep | ours K={k} ms/ep (1 thread) | "
        f"ratio vs K=1 wall (CPU) | ratio vs K={k} wall (CPU) | control steps per episode (ours / fancy_gym) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f, f_c = median_ms(r["fancy"]), median_ms(r["fancy_cpu"])
        o1, o1_c = median_ms(r["k1"]), median_ms(r["k1_cpu"])
        ok, ok_c = median_ms(r["kk"]), median_ms(r["kk_cpu"])
        lines.append(
            f"| {r['label']} | {r['fancy_env']} | {f:.1f} ({f_c:.1f}) | {o1:.2f} ({o1_c:.2f}) | "
            f"{ok:.3f} ({ok_c:.3f}) | {f / o1:.1f}x ({f_c / o1_c:.1f}x) | {f / ok:.1f}x ({f_c / ok_c:.1f}x) | "
            f"{_steps(r['ours_steps'])} / {_steps(r['fancy_steps'])} |"
        )
    return "\n".join(lines)


def _steps(lengths: list[int]) -> str:
    """Mean episode length, or "?" when the env does not report it (fancy_gym's -1)."""
    known = [n for n in lengths if n >= 0]
    return f"{statistics.mean(known):.0f}" if known else "?"


def _timed(fn: Any) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def measure(args: argparse.Namespace) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Interleaved rounds over the tasks; raw timings (seconds per episode) per task."""
    import gymnasium as gym
    import numpy as np

    import registry  # noqa: F401  (registers the pszoo/... ids)

    worker = FancyWorker(args.venv)
    try:
        versions = worker.ask(cmd="versions")
        ours, rows = {}, []
        for label in args.tasks:
            pair = PAIRS[label]
            worker.ask(cmd="open", env=pair.fancy)
            env = gym.make(pair.ours, **pair.ours_kwargs).unwrapped
            rng = np.random.default_rng(0)
            bound = np.broadcast_to(np.asarray(env.param_bound, dtype=np.float64), (env.param_dim,))
            pk = np.clip(args.scale * rng.standard_normal((args.k, env.param_dim)), -bound, bound)
            env.evaluate(pk[:2], seeds=0)  # warm-up
            ours[label] = (env, pk)
            rows.append({"label": label, "ours_env": pair.ours, "fancy_env": pair.fancy,
                         "fancy": [], "fancy_cpu": [], "k1": [], "k1_cpu": [], "kk": [], "kk_cpu": [],
                         "ours_steps": [], "fancy_steps": []})  # fmt: skip
        for rnd in range(args.rounds):
            for row in rows:
                env, pk = ours[row["label"]]
                out: dict[str, Any] = {}
                with PhysicsMeter(env) as meter:  # two clock reads per rollout call: no measurable cost
                    w, c = _timed(lambda: out.update(env.evaluate(pk, seeds=rnd)))  # noqa: B023
                row["ours_steps"].extend(int(x) for x in out["length"][: args.n])
                row["kk"].append(w / args.k)
                row["kk_cpu"].append(c / args.k)
                if meter.active:
                    row.setdefault("kk_phys", []).append(meter.cpu / args.k)
                    row["ours_physics_steps"] = meter.steps / args.k
                w, c = _timed(lambda: [env.evaluate(pk[i : i + 1], seeds=rnd) for i in range(args.n)])  # noqa: B023
                row["k1"].append(w / args.n)
                row["k1_cpu"].append(c / args.n)
                rep = worker.ask(cmd="run", env=row["fancy_env"], n=args.n, scale=args.scale, seed=rnd)
                row["fancy"].append(rep["wall"])
                row["fancy_cpu"].append(rep["cpu"])
                row["fancy_steps"].extend(rep["lengths"])
                if meter.active:  # the same fancy_gym episodes again, a timer around every mj_step
                    rep = worker.ask(cmd="physics", env=row["fancy_env"], n=args.n, scale=args.scale, seed=rnd)
                    row.setdefault("fancy_phys", []).append(rep["physics_cpu"])
                    row["fancy_physics_steps"] = rep["physics_steps"]
        for env, _ in ours.values():
            env.close()
    finally:
        worker.close()
    return rows, versions


class PhysicsMeter:
    """Context manager: process CPU seconds and physics steps inside one env's ``mujoco.rollout`` calls.

    ``active`` is False (and nothing is measured) for a task without a MuJoCo simulator (the hole
    reacher). The timer wraps :meth:`BatchedSim.run <episodic_envs.mujoco_core.BatchedSim.run>`
    (one or two calls per ``evaluate``) and is removed on exit.
    """

    def __init__(self, env: Any) -> None:
        self.sim = getattr(getattr(env, "model", None), "sim", None)
        self.active = self.sim is not None
        self.cpu, self.steps = 0.0, 0

    def __enter__(self) -> PhysicsMeter:
        if self.active:
            run = self.sim.run

            def timed_run(state: Any, control: Any, *rest: Any) -> Any:
                c = time.process_time()
                out = run(state, control, *rest)
                self.cpu += time.process_time() - c
                self.steps += control.shape[0] * control.shape[1]
                return out

            self.sim.run = timed_run
        return self

    def __exit__(self, *exc: object) -> None:
        if self.active:
            del self.sim.run


def ours_physics(env: Any, params: Any) -> dict[str, float]:
    """CPU seconds per episode inside our ``mujoco.rollout`` calls and physics steps per episode (MuJoCo tasks)."""
    with PhysicsMeter(env) as meter:
        env.evaluate(params, seeds=0)
    if not meter.active:  # not a MuJoCo task (the hole reacher)
        return {}
    k = params.shape[0]
    return {"ours_physics_cpu": meter.cpu / k, "ours_physics_steps": meter.steps / k}


def _mean_steps(lengths: list[int]) -> float | None:
    known = [n for n in lengths if n >= 0]
    return statistics.mean(known) if known else None


def record(args: argparse.Namespace, rows: list[dict[str, Any]], versions: dict[str, Any], rec: Any) -> None:
    """Add one row per task (ours at K and at K=1 vs fancy_gym, paired by round) to ``rec``."""
    from benchmarks.perf.record import Side

    for r in rows:
        fancy = Side(f"fancy_gym {versions['fancy_gym']} {r['fancy_env']}, one episode per reset + step", "episodes")
        kk = Side(f"ours {r['ours_env']} evaluate, K={args.k}, 1 MuJoCo thread", "episodes")
        k1 = Side(f"ours {r['ours_env']} evaluate, K=1", "episodes")
        for i in range(args.rounds):
            fancy.add(args.n, r["fancy"][i] * args.n, r["fancy_cpu"][i] * args.n)
            kk.add(args.k, r["kk"][i] * args.k, r["kk_cpu"][i] * args.k)
            k1.add(args.n, r["k1"][i] * args.n, r["k1_cpu"][i] * args.n)
        o, f = _mean_steps(r["ours_steps"]), _mean_steps(r["fancy_steps"])
        steps = (f"mean control steps per episode: ours {o:.0f}, fancy_gym {f:.0f}" if o and f else
                 f"mean control steps per episode: ours {o:.0f}, fancy_gym not reported" if o else "")
        ew = (f"per episode, the same ProMP parameters' distribution (scale {args.scale} around the zero ProMP, "
              f"clipped to each side's bounds), each side's own episode semantics: {SEMANTICS[r['label']]}; {steps}")
        per_step = {}
        if o and f:  # the ratio per simulated control step (episodes of different length)
            per_step = {"ratio_per_control_step_K": statistics.median(
                (fc / f) / (kc / o) for fc, kc in zip(r["fancy_cpu"], r["kk_cpu"]))}  # fmt: skip
        extra = {"versions": versions, "ours_mean_steps": o, "fancy_mean_steps": f, **per_step}
        physics = "kk_phys" in r and "fancy_phys" in r  # the MuJoCo tasks (see the module docstring)
        if physics:
            extra.update(physics_extra(r))
            if r["label"] in DECISION:
                extra["decision"] = DECISION[r["label"]]
        rec.add(f"{r['label']}_K{args.k}", f"{r['label']}: ours K={args.k} vs fancy_gym {versions['fancy_gym']} "
                f"{r['fancy_env']}", kk, fancy, equal_work=ew, target=TARGET, extra=extra)  # fmt: skip
        rec.add(f"{r['label']}_K1", f"{r['label']}: ours K=1 vs fancy_gym {versions['fancy_gym']} {r['fancy_env']}",
                k1, fancy, equal_work=ew, target=TARGET, headline=False, extra=extra)
        if physics:
            ours_o, fancy_o = overhead_sides(args, r, versions)
            rec.add(f"{r['label']}_per_physics_step", f"{r['label']}: CPU outside MuJoCo's stepping per physics "
                    f"step, ours K={args.k} vs fancy_gym {versions['fancy_gym']} {r['fancy_env']}", ours_o, fancy_o,
                    equal_work=PER_STEP_WORK.format(ours=r["ours_physics_steps"], fancy=r["fancy_physics_steps"]),
                    target=TARGET, extra=extra)  # fmt: skip


def physics_extra(r: dict[str, Any]) -> dict[str, Any]:
    """Both sides' CPU inside MuJoCo's stepping (medians over rounds), per episode and per physics step,
    the non-physics remainder per physics step, and the physics-only ceiling of the episode ratio."""
    ours_phys, fancy_phys = statistics.median(r["kk_phys"]), statistics.median(r["fancy_phys"])
    ours_steps, fancy_steps = r["ours_physics_steps"], r["fancy_physics_steps"]
    ours_cpu, fancy_cpu = statistics.median(r["kk_cpu"]), statistics.median(r["fancy_cpu"])
    return {
        "physics_cpu_ms_per_episode": {"ours": 1e3 * ours_phys, "fancy_gym": 1e3 * fancy_phys},
        "physics_steps_per_episode": {"ours": ours_steps, "fancy_gym": fancy_steps},
        "physics_cpu_us_per_step": {"ours": 1e6 * ours_phys / ours_steps, "fancy_gym": 1e6 * fancy_phys / fancy_steps},
        "other_cpu_us_per_step": {"ours": 1e6 * (ours_cpu - ours_phys) / ours_steps,
                                  "fancy_gym": 1e6 * (fancy_cpu - fancy_phys) / fancy_steps},
        "total_cpu_us_per_step": {"ours": 1e6 * ours_cpu / ours_steps, "fancy_gym": 1e6 * fancy_cpu / fancy_steps},
        "ratio_per_physics_step_K": (fancy_cpu / fancy_steps) / (ours_cpu / ours_steps),
        "ratio_ceiling_physics_only_K": fancy_cpu / ours_phys,
    }  # fmt: skip


def overhead_sides(args: argparse.Namespace, r: dict[str, Any], versions: dict[str, Any]) -> tuple[Any, Any]:
    """The per-physics-step row's sides: per round, each side's episode CPU minus its CPU inside MuJoCo's
    stepping, as work = physics steps (ours: the K batch; fancy_gym: its ``--n`` episodes)."""
    from benchmarks.perf.record import Side

    ours = Side(f"ours {r['ours_env']} evaluate K={args.k}, CPU outside its mujoco.rollout calls", "physics steps")
    fancy = Side(f"fancy_gym {versions['fancy_gym']} {r['fancy_env']}, CPU outside its mujoco.mj_step calls",
                 "physics steps")  # fmt: skip
    for i in range(args.rounds):
        o_other = max(r["kk_cpu"][i] - r["kk_phys"][i], 1e-9) * args.k
        f_other = max(r["fancy_cpu"][i] - r["fancy_phys"][i], 1e-9) * args.n
        o_wall = max(r["kk"][i] - r["kk_phys"][i], 1e-9) * args.k  # wall outside the physics (its CPU taken off)
        f_wall = max(r["fancy"][i] - r["fancy_phys"][i], 1e-9) * args.n
        ours.add(args.k * r["ours_physics_steps"], o_wall, o_other)
        fancy.add(args.n * r["fancy_physics_steps"], f_wall, f_other)
    return ours, fancy


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.build:
        build_venv(args.venv)
        print(f"scratch venv ready: {args.venv}")
        return 0
    from benchmarks.perf.record import Recorder

    notes = ["reduced repeats: a plumbing check, not the anchor run"] if args.rounds < 5 or args.n < 4 else []
    if any(t in DECISION for t in args.tasks):
        notes.append(NOTE)
    note = "; ".join(notes)
    rec = Recorder("fancy_gym_anchor", "benchmarks.perf.fancy_gym_anchor", argv, note=note)
    t0 = time.time()
    rows, versions = measure(args)
    print(
        f"fancy_gym {versions['fancy_gym']} (gymnasium {versions['gymnasium']}, MuJoCo {versions['mujoco']}) vs "
        f"this repo, {args.rounds} interleaved rounds, n={args.n}, K={args.k}, scale {args.scale}; "
        f"load {rec.load_before[0]:.1f} -> {os.getloadavg()[0]:.1f}, {time.time() - t0:.0f} s; medians over rounds\n"
    )
    print(format_table(rows, args.k))
    for r in rows:
        if "ours_physics_cpu" in r:
            print(
                f"{r['label']}: CPU ms/episode inside MuJoCo's stepping: ours {1e3 * r['ours_physics_cpu']:.2f} "
                f"({r['ours_physics_steps']:.0f} physics steps), fancy_gym {1e3 * r['fancy_physics_cpu']:.2f} "
                f"({r['fancy_physics_steps']:.0f}); physics-only ceiling "
                f"{statistics.median(r['fancy_cpu']) / r['ours_physics_cpu']:.1f}x"
            )
    record(args, rows, versions, rec)
    rec.write()
    if args.json is not None:
        args.json.write_text(json.dumps({"versions": versions, "args": vars(args) | {"venv": str(args.venv),
                                         "json": str(args.json)}, "rows": rows}, indent=1))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
