"""Where swarm TRPO's training time goes: a phase split of short training runs (issue 10, trainspeed).

Not a timed test. Runs :func:`benchmarks.runner.protocols.run_swarm_learner` (the runner's training
loop: sampling, update, periodic evaluation) on the chapter-3/4 training setups of
:data:`SETUPS` with timers wrapped around the parts of one iteration and reports, per setup, the
*exclusive* seconds of each part (a part's time minus the wrapped parts it calls), keyed by the
phase it ran in (``sample`` / ``update`` / ``eval``):

* env: ``motion`` (validated actions, dynamics), ``neighbourhood``, ``reward``, ``observe``
  (observation building), ``env other`` (the rest of ``SwarmTask.step`` and the batched env's
  autoreset), ``reset``;
* policy: ``obs->torch`` (numpy to torch), ``policy forward`` (the actor's mean while sampling;
  ``policy.act`` in the evaluation), ``sample other`` (noise, storing, bookkeeping);
* update: ``values`` (critic on the stored observations), ``gae + batch`` (advantages, flattening),
  ``policy gradient``, ``fisher/cg`` (the Fisher-vector graphs and conjugate gradient),
  ``line search``, ``value fit``, ``update other``.

Run::

    python -m benchmarks.perf.trpo_profile                 # every setup, 2 iterations each
    python -m benchmarks.perf.trpo_profile --setups link --iterations 3
    python -m benchmarks.perf.trpo_profile --setups thesis --iterations 2 --eager  # the eager reference path

The default learner runs the native kernels (``TRPOConfig.native``) for ``nn_mean`` policies; they
are timed under the same part names (``policy forward``, ``values``, ``policy gradient``,
``fisher/cg``, ``line search``, ``value fit``). The profile runs the value fit after the policy step
(``value_fit_thread=False``: the timers are per thread), so its parts add up to the sequential time;
``--eager`` profiles the eager torch path (``native=False``). The swarm core runs its native kernels
(:mod:`swarm_envs.native`, bitwise the numpy core) unless ``PSZOO_SWARM_NATIVE=0`` is set: with it the
profile shows the numpy core's parts.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import time
from collections import defaultdict
from collections.abc import Iterator
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported
    one_blas_thread()

#: name -> (task id, task kwargs, TRPO hyper-parameters, eval episodes): the configs the thesis figures train with
SETUPS: dict[str, tuple[str, dict, dict, int]] = {
    "pursuit": (
        "pszoo/PursuitGlobal-v0",
        dict(obs_model="set", feature_set="extended"),
        dict(policy="nn_mean", num_envs=4, horizon=1024),
        10,
    ),
    "rendezvous": (
        "pszoo/RendezvousGlobal-v0",
        dict(obs_model="set", feature_set="extended"),
        dict(policy="nn_mean", num_envs=4, horizon=1024),
        10,
    ),
    # the thesis's settings (REFERENCE.md: 10 copies x 2048 steps, 8 sampled agents, CG 10, FVP every 5th)
    "thesis": (
        "pszoo/RendezvousGlobal-v0",
        dict(obs_model="set", feature_set="extended"),
        dict(policy="nn_mean", num_envs=10, horizon=2048, sub_agents=8),
        4,
    ),
    "edge": (
        "pszoo/Edge-v0",
        dict(obs_model="2D", history=2),
        dict(policy="history", num_envs=4, horizon=500, sub_agents=None),
        4,
    ),
    "link": (
        "pszoo/Link-v0",
        dict(obs_model="2DSP", history=2),
        dict(policy="history", num_envs=4, horizon=500, sub_agents=None),
        4,
    ),
}

PHASES = ("sample", "update", "eval")


class PhaseTimer:
    """Exclusive seconds per ``(phase, part)`` on ``clock`` (default: the process's CPU time, which
    waiting for a core on the shared machine does not inflate): a wrapped call's time minus its
    wrapped callees'."""

    def __init__(self, clock: Any = time.process_time) -> None:
        self.clock = clock
        self.seconds: dict[tuple[str, str], float] = defaultdict(float)
        self._stack: list[list] = []  # [label, start, child seconds]
        self._phase = "other"

    @contextlib.contextmanager
    def part(self, label: str) -> Iterator[None]:
        outer_phase = self._phase
        if label in PHASES:
            self._phase = label
        frame = [label, self.clock(), 0.0]
        self._stack.append(frame)
        try:
            yield
        finally:
            dt = self.clock() - frame[1]
            self._stack.pop()
            self.seconds[(self._phase, label)] += dt - frame[2]
            if self._stack:
                self._stack[-1][2] += dt
            self._phase = outer_phase

    def wrap(self, owner: Any, name: str, label: str) -> None:
        """Replace ``owner.name`` (a class or module attribute) by a timed version."""
        fn = getattr(owner, name)

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            with self.part(label):
                return fn(*args, **kwargs)

        setattr(owner, name, timed)


def instrument(timer: PhaseTimer, task_cls: type) -> None:
    """Wrap the parts of training (see the module doc) for tasks of ``task_cls``."""
    import algos.policies.networks as networks
    import algos.trpo as trpo
    from benchmarks.runner import protocols
    from swarm_envs import batched, core

    w = timer.wrap
    w(trpo.TRPO, "_sample", "sample")
    w(trpo.TRPO, "_update", "update")
    w(protocols, "evaluate_swarm_policy", "eval")
    w(batched.BatchedSwarmEnv, "step", "env other")
    w(core.SwarmTask, "reset", "reset")
    w(core.SwarmTask, "_move", "motion")
    w(core.SwarmTask, "observe", "observe")
    w(task_cls, "compute_neighborhood", "neighbourhood")
    w(task_cls, "_reward", "reward")
    w(trpo, "obs_to_torch", "obs->torch")
    w(networks, "obs_to_torch", "obs->torch")
    w(networks.SwarmPolicy, "act", "policy forward")
    w(trpo.TRPO, "_values", "values")
    w(trpo, "gae", "gae + batch")
    w(trpo.TRPO, "_batch", "gae + batch")
    w(trpo.TRPO, "_fvp_factory", "fisher/cg")
    w(trpo, "conjugate_gradient", "fisher/cg")
    w(trpo.TRPO, "_fit_value", "value fit")
    from algos.policies import native_set

    orig_forward = native_set.NativeSetNet.forward

    def forward(self: Any, *args: Any, **kwargs: Any) -> Any:
        if timer._phase == "sample" and timer._stack and timer._stack[-1][0] == "sample":
            with timer.part("policy forward"):
                return orig_forward(self, *args, **kwargs)
        return orig_forward(self, *args, **kwargs)

    native_set.NativeSetNet.forward = forward
    orig_losses = trpo.TRPO._losses

    def losses(self: Any, b: Any, old_logstd: Any, grad: bool = False) -> Any:
        with timer.part("policy gradient" if grad else "line search"):
            return orig_losses(self, b, old_logstd, grad)

    trpo.TRPO._losses = losses
    orig_mean = networks.SwarmPolicy.mean

    def mean(self: Any, obs: Any) -> Any:
        if timer._phase == "sample" and timer._stack and timer._stack[-1][0] == "sample":
            with timer.part("policy forward"):
                return orig_mean(self, obs)
        return orig_mean(self, obs)

    networks.SwarmPolicy.mean = mean


LABELS = {
    "sample": ("motion", "neighbourhood", "reward", "observe", "env other", "reset", "obs->torch",
               "policy forward", "sample"),
    "update": ("values", "obs->torch", "gae + batch", "policy gradient", "fisher/cg", "line search", "value fit",
               "update"),
    "eval": ("motion", "neighbourhood", "reward", "observe", "env other", "reset", "obs->torch", "policy forward",
             "eval"),
}
OTHER = {"sample": "sample other", "update": "update other", "eval": "eval other"}


def profile(setup: str, iterations: int, seed: int = 0, eval_every: int = 1, eager: bool = False) -> dict:
    """One run of ``iterations`` iterations of ``setup`` (evaluated every ``eval_every``); the split.
    ``eager``: the eager torch path (``native=False``)."""
    import torch

    import registry
    from benchmarks.runner.protocols import run_swarm_learner

    torch.set_num_threads(1)
    task_id, kwargs, hyper, episodes = SETUPS[setup]
    timer = PhaseTimer()
    instrument(timer, _task_class(task_id))
    hyper = {**hyper, "native": not eager, "value_fit_thread": False}
    learner = registry.make_learner("trpo", seed=seed, **hyper)
    budget = hyper["num_envs"] * hyper["horizon"] * iterations
    rows: list[dict] = []
    t0, c0 = time.perf_counter(), time.process_time()
    load = os.getloadavg()[0]
    with timer.part("run"):
        run_swarm_learner(
            task_id, kwargs, learner, seed=seed, budget=budget, eval_every=eval_every, eval_episodes=episodes,
            log=rows.append,
        )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return dict(setup=setup, task=task_id, hyper=hyper, iterations=iterations, env_steps=budget, wall=wall, cpu=cpu,
                load=[load, os.getloadavg()[0]], seconds=dict(timer.seconds))


def _task_class(task_id: str) -> type:
    import registry

    env = registry.make_vec(task_id, num_envs=1)
    return type(env.task)


def format_split(r: dict) -> str:
    s = r["seconds"]
    lines = [
        f"{r['setup']}: {r['task']} {r['hyper']}, {r['iterations']} iterations = {r['env_steps']:,} env steps, "
        f"{r['cpu']:.1f} CPU s ({r['env_steps'] / r['cpu']:,.0f} env-steps per CPU-s incl. evaluation), "
        f"{r['wall']:.1f} s wall at load {r['load'][0]:.1f} -> {r['load'][1]:.1f}",
        "",
        "| phase | part | CPU s | share |",
        "|---|---|---:|---:|",
    ]
    total = r["cpu"]
    for phase, labels in LABELS.items():
        for label in labels:
            v = s.get((phase, label), 0.0)
            name = OTHER[phase] if label == phase else label
            if v > 0:
                lines.append(f"| {phase} | {name} | {v:.2f} | {100 * v / total:.0f} % |")
    rest = total - sum(v for (ph, _), v in s.items() if ph in PHASES)
    lines.append(f"| other | setup, logging | {rest:.2f} | {100 * rest / total:.0f} % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--setups", default=",".join(SETUPS), help=f"comma-separated, of {sorted(SETUPS)}")
    p.add_argument("--iterations", type=int, default=2)
    p.add_argument("--eval-every", type=int, default=1)
    p.add_argument("--eager", action="store_true", help="profile the eager torch path (native=False)")
    args = p.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {os.cpu_count()} CPUs, load average {load:.1f} at start; torch and BLAS on one thread\n")
    for name in args.setups.split(","):
        if name not in SETUPS:
            raise SystemExit(f"unknown setup {name!r}; expected one of {sorted(SETUPS)}")
        r = profile(name, args.iterations, eval_every=args.eval_every, eager=args.eager)
        print(format_split(r), "\n", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

