"""Swarm TRPO's per-step speed on the chapter-3/4 training setups (issue 26): vs its eager path and stock sb3-contrib.

Not a timed test. Per task of :data:`benchmarks.perf.trpo_bench.TASKS_E` (RendezvousGlobal, PursuitGlobal and
PursuitLocal with NN+ ``nn_mean`` on ``set`` observations; Edge and Link with the ``history`` policy on their
flat history observations), round-robin blocks of one whole iteration (sampling + update) each, after one
warm-up iteration each, of three sides in the same process:

* **ours** — the default learner (``registry.make_learner("trpo")``: native TRPO kernels where the policy has
  them, the ``history`` policy has none) on the swarm core with its kernels (:mod:`swarm_envs.native`);
* **eager** — the reference everything is tested against: ``TRPOConfig(native=False)`` on the numpy core
  (``PSZOO_SWARM_NATIVE=0`` while its blocks run);
* **stock** — sb3-contrib's ``TRPO("MlpPolicy")`` with every default, ``n_steps = T``, on the SB3 façade's flat
  observations (``concat`` for the set tasks, the task's own flat model for Edge / Link).

All sides update on all agents' transitions (ours ``sub_agents=None``): equal samples. The unit is agent
transitions per CPU-second; each ratio is the median of the per-block ratios. ::

    python -m benchmarks.perf.trpo_tasks                   # every task, 3 blocks
    python -m benchmarks.perf.trpo_tasks --tasks edge,link --blocks 2 --no-record

Writes ``benchmarks/perf/results/trpo_tasks.json`` (:mod:`benchmarks.perf.record`).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported
    one_blas_thread()

import registry
from benchmarks.perf.record import Recorder, Side, format_rows
from benchmarks.perf.trpo_bench import TASKS_E

TARGET = "the rendezvous speed-up (issue 26)"


def _with_core(native: bool, fn: Callable[[], Any]) -> Callable[[], None]:
    """``fn`` run with the swarm core's kernels on (``native``) or the numpy core."""

    def run() -> None:
        old = os.environ.get("PSZOO_SWARM_NATIVE")
        os.environ["PSZOO_SWARM_NATIVE"] = "1" if native else "0"
        try:
            fn()
        finally:
            if old is None:
                os.environ.pop("PSZOO_SWARM_NATIVE", None)
            else:
                os.environ["PSZOO_SWARM_NATIVE"] = old

    return run


def _stock(task_id: str, kwargs: dict, E: int, T: int, seed: int) -> Any:
    from sb3_contrib import TRPO

    flat = {**kwargs, "obs_model": "concat"} if kwargs.get("obs_model", "set") == "set" else kwargs
    venv = registry.make_sb3_vec(task_id, num_envs=E, seed=seed, **flat)
    return TRPO("MlpPolicy", venv, n_steps=T, seed=seed, device="cpu", verbose=0)


def bench_task(name: str, blocks: int, seed: int = 0, rec: Recorder | None = None) -> dict:
    import torch

    torch.set_num_threads(1)
    task_id, kwargs, hyper = TASKS_E[name]
    hyper = {**hyper, "sub_agents": None}
    E, T = hyper["num_envs"], hyper["horizon"]
    N = registry.make_vec(task_id, num_envs=1, **kwargs).n_agents
    n_tr = E * T * N
    sides: dict[str, tuple[Side, Callable[[], None]]] = {}
    used = {}
    for label, native in (("ours", True), ("eager", False)):
        env = registry.make_vec(task_id, num_envs=E, **kwargs)
        learner = registry.make_learner("trpo", seed=seed, native=native, **hyper)
        fn = _with_core(native, lambda lr=learner, ev=env: lr.learn(ev, E * T))
        fn()  # warm-up
        used[label] = learner.uses_native
        kernels = "native TRPO kernels" if learner.uses_native else "eager: the policy has no native path"
        what = f"default learner ({kernels}), swarm core kernels" if native else "eager torch path, numpy swarm core"
        sides[label] = (Side(what, "agent transitions"), fn)  # fmt: skip
    model = _stock(task_id, kwargs, E, T, seed)
    stock = lambda: model.learn(n_tr, reset_num_timesteps=False)  # noqa: E731
    stock()  # warm-up
    sides["stock"] = (Side("stock sb3-contrib TRPO, MlpPolicy 64-64 on flat observations", "agent transitions"), stock)
    for _ in range(blocks):
        for side, fn in sides.values():
            side.time(fn, n_tr)
    out: dict[str, Any] = {"uses_native_trpo": used["ours"]}
    if rec is not None:
        cfg = f"{task_id} {kwargs}, policy {hyper['policy']}, N={N}, E={E} x T={T}"
        ew = (f"whole iterations of {E * T:,} env steps = {n_tr:,} agent transitions, all of them in the update, on "
              "every side, from the same seed")  # fmt: skip
        ours = sides["ours"][0]
        out["eager"] = rec.add(f"{name}[vs_eager]", f"swarm TRPO, {cfg}: default learner vs the eager path", ours,
                               sides["eager"][0], equal_work=ew, target=TARGET, headline=False,
                               extra={"uses_native_trpo": used["ours"]})  # fmt: skip
        out["stock"] = rec.add(f"{name}[vs_sb3_stock]", f"swarm TRPO vs stock sb3-contrib TRPO, {cfg}, equal samples",
                               ours, sides["stock"][0], equal_work=ew, target=">= 5x", headline=False,
                               extra={"uses_native_trpo": used["ours"]})  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", default=",".join(TASKS_E), help=f"comma-separated, of {sorted(TASKS_E)}")
    p.add_argument("--blocks", type=int, default=3, help="round-robin blocks per task (3)")
    p.add_argument("--no-record", action="store_true", help="print only, write no record")
    args = p.parse_args(argv)
    names = args.tasks.split(",")
    bad = [n for n in names if n not in TASKS_E]
    if bad:
        raise SystemExit(f"unknown task(s) {bad}; expected some of {sorted(TASKS_E)}")
    rec = Recorder("trpo_tasks", "benchmarks.perf.trpo_tasks", argv)
    print(f"# {os.cpu_count()} CPUs, load average {rec.load_before[0]:.1f} at start; torch and BLAS on one thread\n")
    for name in names:
        r = bench_task(name, args.blocks, rec=rec)
        print(format_rows([r["eager"], r["stock"]]), "\n", flush=True)
    if not args.no_record:
        rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
