"""SB3 and torchrl façade speed (issue 11): same-run ratios against the raw batched swarm env.

Not a timed test. RendezvousGlobal (N = 20; ``set`` observations unless ``--obs-model``), the raw
baseline being ``registry.make_vec`` stepped with uniform random actions. Blocks alternate
(baseline, candidate, baseline, ...); each ratio is the median of the per-block ratios of
process-CPU rates, so it compares timings taken under the same machine load (wall rates are printed
too). glibc keeps large buffers in the heap for the whole process (``algos.allocator``, as the SB3
swarm learners set it themselves), baseline and candidates alike; ``--no-heap`` for (b) without it.

* **(a) SB3 PPO rollout** — agent-steps/s of SB3 PPO's rollout collection (``collect_rollouts`` of
  ``registry.make_learner("sb3_ppo")``'s swarm model: ``SwarmPPO`` + ``SwarmActorCriticPolicy`` +
  ``SwarmVecNormalize``; the policy's forward pass, Gaussian sampling, VecNormalize, the rollout
  buffer, SB3's per-step Python over dones/infos) on the SB3 façade with ``E`` copies (``E * N``
  sub-envs), vs the raw env's agent-steps/s; ``ppo_native``: the same with ``compile="native"`` (the
  hand-written C++ rollout pass of ``algos.sb3_native`` and the C++ VecNormalize statistics;
  ``--no-native`` skips it); ``ppo_compiled``: with ``compile=True`` (torch.compile; ``--no-compile``
  skips it); both ``set`` model only; ``--components``: where the native rollout's time goes
  (:func:`components_sb3`). Target: >= 0.5. Also reported: ``ppo_stock``, the same
  PPO on SB3's stock classes (``PPO``, ``MultiInputPolicy`` / ``MlpPolicy``, ``VecNormalize``: the
  "before"), and the façade alone (random actions through ``VecEnv.step``).
* **(b) torchrl env** — env-steps/s of ``SwarmTorchRLEnv.rollout(T, break_when_any_done=False)``
  from a reset (random actions, TensorDict building, torchrl's step/reset bookkeeping, the
  trajectory stack) vs the raw env's env-steps/s over a reset and ``T`` steps. Target: >= 0.8. Also
  reported: ``generic_mdp``, the env with torchrl's own ``_StepMDP``; ``rollout_v0``, the env as
  first written (validating TensorDict constructors, torchrl's post-step completion, step_mdp and
  any_done; today's array conversions and random actions: close to the "before"); the step loop alone
  (``step_and_maybe_reset``, as a collector runs it, without the stack); two ceilings (``bound``: a
  free core step; ``floor``: a free ``_step`` too: torchrl with the env's step_mdp / any_done /
  rand_action alone; both optimistic, as torchrl's Python runs with warm caches there). The rows
  of a block run round robin, each right after its own baseline run. ``--profile R``: the CPU time
  of each piece inside ``R`` real rollouts (:func:`profile_torchrl`).

Every run writes ``benchmarks/perf/results/ecosystem_bench.json`` (:mod:`benchmarks.perf.record`):
each candidate against its own interleaved raw-env blocks; README's table shows the best rollout
pass of (a), stock SB3 PPO, and (b)'s rollout.

Run::

    python -m benchmarks.perf.ecosystem_bench                          # (a) and (b) at E=32, 5 blocks
    python -m benchmarks.perf.ecosystem_bench --only a --obs-model concat
    python -m benchmarks.perf.ecosystem_bench --only b --torchrl-envs 128 --no-heap
    python -m benchmarks.perf.ecosystem_bench --only b --blocks 11 --profile 20   # (b) + where the time goes
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported: stable timings on a shared machine
    one_blas_thread()

import numpy as np
from gymnasium import spaces

import registry
from benchmarks.perf.record import Recorder, Side, format_rows

TASK = "pszoo/RendezvousGlobal-v0"
TARGETS = {"a": ">= 0.5", "b": ">= 0.8"}
#: what each candidate of (a) / (b) is (the sides' labels in the record)
SB3_LABELS = {
    "ppo_rollout": "SB3 PPO rollout, the zoo's swarm classes, eager",
    "ppo_native": "SB3 PPO rollout, the zoo's swarm classes, compile='native'",
    "ppo_compiled": "SB3 PPO rollout, the zoo's swarm classes, compile=True",
    "ppo_stock": "SB3 PPO rollout on SB3's stock PPO / policy / VecNormalize",
    "facade": "the SB3 VecEnv façade alone, random actions",
}
TORCHRL_LABELS = {
    "rollout": "SwarmTorchRLEnv.rollout from a reset, random actions",
    "generic_mdp": "the same with torchrl's own _StepMDP",
    "rollout_v0": "the env as first written (validating TensorDicts)",
    "step_loop": "step_and_maybe_reset loop (no trajectory stack)",
    "bound": "ceiling: a free core step",
    "floor": "ceiling: a free _step",
}


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall and process-CPU seconds of one call."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def _raw_stepper(
    num_envs: int, steps: int, seed: int = 0, from_reset: bool = False, **task_kw: Any
) -> Callable[[], None]:
    """``steps`` uniform random steps of the raw batched env; ``from_reset``: each call starts with a
    full reset ((b)'s baseline: a torchrl rollout starts from a reset too, which costs about one step)."""
    env = registry.make_vec(TASK, num_envs=num_envs, seed=seed, **task_kw)
    env.reset()
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape

    def run() -> None:
        if from_reset:
            env.reset()
        for _ in range(steps):
            env.step(rng.uniform(-1.0, 1.0, shape))

    return run


def _facade_stepper(num_envs: int, steps: int, **task_kw: Any) -> Callable[[], None]:
    """``steps`` uniform random steps of the SB3 VecEnv façade (E·N sub-envs), without VecNormalize."""
    facade = registry.make_sb3_vec(TASK, num_envs=num_envs, seed=0, **task_kw)
    facade.reset()
    rng = np.random.default_rng(0)

    def run() -> None:
        for _ in range(steps):
            facade.step(rng.uniform(-1.0, 1.0, (facade.num_envs, 2)))

    return run


def _interleaved(base: Callable[[], None], cand: Callable[[], None], blocks: int, work: float, unit: str,
                 label: str) -> tuple[Side, Side]:  # fmt: skip
    """(candidate, raw baseline) sides of ``blocks`` alternating blocks after one warm-up of each."""
    base(), cand()
    c, b = Side(label, unit), Side("raw batched env, uniform random actions", unit)
    for _ in range(blocks):
        b.time(base, work)
        c.time(cand, work)
    return c, b


def _rollout_of(model: object, steps: int) -> Callable[[], None]:
    """``steps`` steps of ``model.collect_rollouts`` (an SB3 on-policy model), with a no-op callback."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Nop(BaseCallback):
        def _on_step(self) -> bool:
            return True

    model._setup_learn(total_timesteps=10**9, callback=None)
    cb = Nop()
    cb.init_callback(model)

    def rollout() -> None:
        model.collect_rollouts(model.env, cb, model.rollout_buffer, n_rollout_steps=steps)

    return rollout


def _stock_ppo(learner: Any, num_envs: int, **task_kw: Any) -> Any:
    """The same PPO (settings, network, initialisation) on SB3's stock classes: ``PPO``,
    ``MultiInputPolicy``, ``VecNormalize`` (the masks outside ``norm_obs_keys``) — the "before"."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from algos.sb3_learners import MaskedVecNormalize

    env = registry.make_vec(TASK, num_envs=num_envs, seed=0, **task_kw)
    venv, n = learner._wrap(env)
    kw, own = learner._settings(True, venv.num_envs, n)
    if venv.mask_keys or isinstance(venv.observation_space, spaces.Dict):
        keys = [k for k in venv.observation_space.spaces if k not in venv.mask_keys]
        venv = VecNormalize(venv, norm_obs_keys=keys, gamma=kw.get("gamma", 0.99))
        policy = "MultiInputPolicy"
    else:
        venv = MaskedVecNormalize(venv, venv.mask_columns, gamma=kw.get("gamma", 0.99))
        policy = "MlpPolicy"
    pk = learner._policy_kwargs(venv.observation_space, own, kw)
    return PPO(policy, venv, policy_kwargs=pk, seed=learner.seed, device="cpu", **kw)


def bench_sb3(
    num_envs: int, steps: int, blocks: int, compiled: bool = True, native: bool = True, **task_kw: Any
) -> dict[str, tuple[Side, Side]]:
    """(a): PPO's rollout collection (the learner's, with ``compile=True`` too, and the same PPO on
    SB3's stock classes) and the bare façade vs the raw env (agent steps per call: E * N * steps)."""
    import torch

    torch.set_num_threads(1)

    def model(**hyper: Any) -> Any:  # the learner's lean swarm path (keeps large buffers in the heap: process wide)
        learner = registry.make_learner("sb3_ppo", seed=0, num_envs=num_envs, horizon=steps, **hyper)
        venv, n = learner._wrap(registry.make_vec(TASK, num_envs=num_envs, seed=0, **task_kw))
        learner._build(venv, n)
        return learner.model

    rollout = _rollout_of(model(), steps)
    out: dict[str, Callable[[], None]] = {}
    if native:
        out["ppo_native"] = _rollout_of(model(compile="native"), steps)
    if compiled:
        out["ppo_compiled"] = _rollout_of(model(compile=True), steps)
    twin = registry.make_learner("sb3_ppo", seed=0, num_envs=num_envs, horizon=steps)
    stock = _rollout_of(_stock_ppo(twin, num_envs, **task_kw), steps)

    facade_steps = _facade_stepper(num_envs, steps, **task_kw)
    raw = _raw_stepper(num_envs, steps, **task_kw)
    cands = {"ppo_rollout": rollout, **out, "ppo_stock": stock, "facade": facade_steps}
    work = num_envs * steps * 20
    return {name: _interleaved(raw, fn, blocks, work, "agent steps", SB3_LABELS[name]) for name, fn in cands.items()}


def components_sb3(num_envs: int, steps: int, blocks: int, **task_kw: Any) -> dict[str, float]:
    """Where the ``compile="native"`` rollout's CPU time goes: the rollout per step in raw-env steps
    (median over ``blocks`` round-robin blocks, each variant right after its own raw run) as it is,
    with the numpy VecNormalize, with a free policy (``forward`` / ``predict_values`` return one
    precomputed result), with a free VecNormalize (the façade's observations pass through), with
    both free, and the façade alone; differences between rows are the pieces' costs."""
    import torch
    from stable_baselines3.common.utils import obs_as_tensor

    torch.set_num_threads(1)

    def variant(free_policy: bool = False, free_norm: bool = False, numpy_norm: bool = False) -> Callable[[], None]:
        learner = registry.make_learner("sb3_ppo", seed=0, num_envs=num_envs, horizon=steps, compile="native")
        venv, n = learner._wrap(registry.make_vec(TASK, num_envs=num_envs, seed=0, **task_kw))
        learner._build(venv, n)
        model, norm = learner.model, learner.vec_norm
        if numpy_norm:
            norm.native = None
        roll = _rollout_of(model, steps)
        roll()
        if free_policy:
            with torch.inference_mode():
                out = model.policy(obs_as_tensor(model._last_obs, "cpu"))
            model.policy.forward = lambda obs, deterministic=False: out
            model.policy.predict_values = lambda obs: out[1]
        if free_norm:
            norm.normalize_obs = lambda obs: obs
            norm.step_wait = norm.venv.step_wait
        return roll

    facade_steps = _facade_stepper(num_envs, steps, **task_kw)
    cands = {"native": variant(), "numpy VecNormalize": variant(numpy_norm=True),
             "free policy": variant(free_policy=True), "free VecNormalize": variant(free_norm=True),
             "free both": variant(free_policy=True, free_norm=True), "facade": facade_steps}  # fmt: skip
    raw = _raw_stepper(num_envs, steps, **task_kw)
    for _ in range(2):
        for fn in (raw, *cands.values()):
            fn()
    rows: dict[str, list[float]] = {name: [] for name in cands}
    for _ in range(blocks):
        for name, fn in cands.items():
            base, cand = _timed(raw)[1], _timed(fn)[1]
            rows[name].append(cand / base)
    return {name: float(np.median(v)) for name, v in rows.items()}


def _validated_torchrl(num_envs: int) -> Any:
    """The torchrl env as first written (the "before"): every TensorDict built through the validating
    constructor, torchrl's post-step completion pass run (``EnvBase._step_proc_data``) and torchrl's
    own step_mdp / any_done (the array conversions and random actions are today's)."""
    from tensordict import TensorDict
    from torchrl.envs import EnvBase

    from swarm_envs.torchrl import SwarmTorchRLEnv

    class Validated(SwarmTorchRLEnv):
        def _agents_td(self, obs: Any, alive: np.ndarray, **extra: Any) -> TensorDict:
            entries = self._agents_entries(obs, alive)
            if isinstance(obs, dict):
                entries["observation"] = TensorDict(entries["observation"].to_dict(), batch_size=self._agent_batch)
            return TensorDict({**entries, **extra}, batch_size=self._agent_batch, device=self.device)

        def _step(self, tensordict: Any) -> Any:
            out = super()._step(tensordict)
            return TensorDict({k: out.get(k) for k in out.keys()}, batch_size=self.batch_size, device=self.device)

        def _step_proc_data(self, next_tensordict_out: Any) -> Any:
            return EnvBase._step_proc_data(self, next_tensordict_out)

        _step_mdp = EnvBase._step_mdp  # torchrl's own, as first written
        any_done = EnvBase.any_done

    task_cls, kwargs = registry._swarm_task_class(registry.task_spec(TASK), {})
    return Validated(task_cls, num_envs=num_envs, seed=0, **kwargs)


def _generic_mdp_torchrl(num_envs: int) -> Any:
    """The torchrl env with torchrl's own ``_StepMDP`` instead of the env's dict-operation one."""
    from torchrl.envs import EnvBase

    from swarm_envs.torchrl import SwarmTorchRLEnv

    class GenericMDP(SwarmTorchRLEnv):
        _step_mdp = EnvBase._step_mdp

    task_cls, kwargs = registry._swarm_task_class(registry.task_spec(TASK), {})
    return GenericMDP(task_cls, num_envs=num_envs, seed=0, **kwargs)


def bench_torchrl(num_envs: int, steps: int, blocks: int) -> dict[str, tuple[Side, Side]]:
    """(b): torchrl random-action rollout (and the bare step loop; the env with torchrl's generic
    step_mdp; the rollout of the env as first written; the two ceilings) vs the raw env from a reset
    (env steps per call: E * steps). Round robin: every block times each candidate right after its
    own baseline run, so all rows of one block saw the same machine load."""
    import torch

    torch.set_num_threads(1)

    def rollout_of(env: Any) -> Callable[[], None]:
        env.reset()
        return _rollout_from_reset(env, steps)

    env = registry.make_torchrl(TASK, num_envs=num_envs, seed=0)

    def step_loop() -> None:  # what a collector does per step, without stacking the trajectory
        td = env.reset()
        for _ in range(steps):
            td = env.step_and_maybe_reset(env.rand_action(td))[1]

    cands = {
        "rollout": rollout_of(env),
        "generic_mdp": rollout_of(_generic_mdp_torchrl(num_envs)),
        "rollout_v0": rollout_of(_validated_torchrl(num_envs)),
        "step_loop": step_loop,
    }
    bounds = _torchrl_bounds(num_envs, steps)
    raw = _raw_stepper(num_envs, steps, from_reset=True)
    for _ in range(3):  # warm-up: glibc's heap settles after a few trajectory stacks (no page faults then)
        for fn in (raw, *cands.values(), *bounds.values()):
            fn()
    work = num_envs * steps
    out: dict[str, tuple[Side, Side]] = {}
    for name in (*cands, *bounds):
        out[name] = (Side(TORCHRL_LABELS[name], "env steps"),
                     Side("raw batched env from a reset, uniform random actions", "env steps"))  # fmt: skip
    for _ in range(blocks):
        for name, fn in (*cands.items(), *bounds.items()):
            c, b = out[name]
            bw, bc = _timed(raw)
            cw, cc = _timed(fn)
            if name in bounds:  # raw / (raw + free): the ratio with the rest of the rollout costing nothing
                cw, cc = bw + cw, bc + cc
            b.add(work, bw, bc)
            c.add(work, cw, cc)
    return out


def _torchrl_bounds(num_envs: int, steps: int) -> dict[str, Callable[[], None]]:
    """Rollouts that bound what the rollout could reach with this torchrl: the ratio
    ``raw / (raw + free)``, ``free`` being the same rollout with ``bound``: a free core step
    (``task.step`` returns one precomputed result): torchrl's step / step_mdp / reset bookkeeping,
    the trajectory stack, the random actions and the façade's conversions; ``floor``: a free
    ``_step`` too (a shallow copy of one output): torchrl (and the env's step_mdp / any_done /
    rand_action) alone."""
    out = {}
    for name in ("bound", "floor"):
        env = registry.make_torchrl(TASK, num_envs=num_envs, seed=0)
        td = env.reset()
        result = env.task.step(np.zeros(env.task.action_shape))
        env.task.step = lambda _actions, result=result: result
        if name == "floor":
            one = env._step(env.rand_action(td.clone()))
            env._step = lambda _td, one=one: one.clone(False)
        out[name] = _rollout_from_reset(env, steps)
    return out


def _rollout_from_reset(env: Any, steps: int) -> Callable[[], None]:
    """``env.rollout(steps)`` of random actions from a reset, through every copy's time limit."""
    return lambda: env.rollout(steps, break_when_any_done=False, auto_reset=False, tensordict=env.reset())


def profile_torchrl(num_envs: int, steps: int, rollouts: int) -> dict[str, float]:
    """Where the rollout's CPU time goes inside real rollouts (timers around its pieces, process CPU
    time), in microseconds per env step, next to the raw env's step (reset included, as the rollout
    starts from one) timed in the same run: ``core step`` (``task.step``), ``_step own`` (the env's
    conversions and TensorDicts), ``step glue`` (``EnvBase.step`` around ``_step``), ``step_mdp``,
    ``maybe_reset``, ``rand_action``, ``stack`` (the trajectory), ``reset`` (one per rollout) and
    ``loop`` (the rest of ``rollout``). The pieces cost more here than alone: the core step's arrays
    evict torchrl's code and data from the caches at every step."""
    from tensordict import LazyStackedTensorDict

    env = registry.make_torchrl(TASK, num_envs=num_envs, seed=0)
    acc: dict[str, float] = {}

    def timed(label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            c = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[label] = acc.get(label, 0.0) + time.process_time() - c

        return wrapper

    env.task.step = timed("core step", env.task.step)
    for name in ("_step", "step", "maybe_reset", "rand_action", "reset"):
        setattr(env, name, timed(name, getattr(env, name)))
    mdp_cls = type(env._step_mdp)
    stack_attr = LazyStackedTensorDict.__dict__["maybe_dense_stack"]
    mdp_call = mdp_cls.__call__
    mdp_cls.__call__ = timed("step_mdp", mdp_call)  # restored below
    LazyStackedTensorDict.maybe_dense_stack = staticmethod(timed("stack", LazyStackedTensorDict.maybe_dense_stack))
    raw = _raw_stepper(num_envs, steps, from_reset=True)
    rollout = _rollout_from_reset(env, steps)
    try:
        for _ in range(3):
            raw(), rollout()
        acc.clear()
        raw_s = total = 0.0
        for _ in range(rollouts):
            raw_s += _timed(raw)[1]
            total += _timed(rollout)[1]
    finally:
        mdp_cls.__call__ = mdp_call
        LazyStackedTensorDict.maybe_dense_stack = stack_attr
    per = 1e6 / (rollouts * steps)
    top = ("step", "step_mdp", "maybe_reset", "rand_action", "stack", "reset")
    out = {"raw env step": raw_s * per, "rollout step": total * per, "core step": acc["core step"] * per}
    out["_step own"] = (acc["_step"] - acc["core step"]) * per
    out["step glue"] = (acc["step"] - acc["_step"]) * per
    out.update({name: acc[name] * per for name in top[1:]})
    out["loop"] = (total - sum(acc[name] for name in top)) * per
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="SB3 / torchrl façade speed vs the raw batched env")
    p.add_argument("--sb3-envs", type=int, default=32)
    p.add_argument("--torchrl-envs", type=int, default=32)
    p.add_argument("--obs-model", default="set", help="the swarm observation model for (a), e.g. set or concat")
    p.add_argument("--steps", type=int, default=64)
    p.add_argument("--blocks", type=int, default=5)
    p.add_argument("--only", choices=("a", "b"))
    p.add_argument("--no-heap", action="store_true", help="(b) without algos.allocator.keep_buffers_in_heap")
    p.add_argument("--profile", type=int, default=0, metavar="R", help="(b) also: where R rollouts' time goes")
    p.add_argument("--no-compile", action="store_true", help="(a) without the compiled rollout pass (compile=True)")
    p.add_argument("--no-native", action="store_true", help="(a) without the native rollout pass (compile='native')")
    p.add_argument("--components", action="store_true", help="(a) also: where the native rollout's time goes")
    a = p.parse_args(argv)
    if not a.no_heap or a.only != "b":  # (a): the SB3 swarm learners set it themselves
        from algos.allocator import keep_buffers_in_heap

        keep_buffers_in_heap()  # process wide: for the baseline and the candidates alike
    rec = Recorder("ecosystem_bench", "benchmarks.perf.ecosystem_bench", argv)
    print(f"{TASK}, N = 20; ratios = median over {a.blocks} interleaved blocks (CPU); load {rec.load_before[0]:.1f}")
    if a.only in (None, "a"):
        compiled = not a.no_compile and a.obs_model == "set"
        native = not a.no_native and a.obs_model == "set"
        r = bench_sb3(a.sb3_envs, a.steps, a.blocks, compiled, native, obs_model=a.obs_model)
        best = "ppo_native" if native else "ppo_rollout"
        for name, (cand, base) in r.items():
            rec.add(f"sb3_{name}_{a.obs_model}_E{a.sb3_envs}", f"{cand.label} vs the raw batched env, RendezvousGlobal "
                    f"N=20, {a.obs_model!r} observations, E={a.sb3_envs}, {a.steps}-step rollouts", cand, base,
                    equal_work=f"{a.sb3_envs * a.steps * 20:,} agent steps per block on both sides (no episode ends "
                    f"inside a {a.steps}-step block: the time limit is 1024)",
                    target=TARGETS["a"] if name.startswith("ppo") else "",
                    headline=name in (best, "ppo_stock"))  # fmt: skip
        print(format_rows(rec.rows), flush=True)
        if a.components and a.obs_model == "set":
            for name, cost in components_sb3(a.sb3_envs, a.steps, a.blocks, obs_model=a.obs_model).items():
                print(f"(a) components E={a.sb3_envs:3d} {name:18s} {cost:.3f} raw-env steps per step")
    if a.only in (None, "b"):
        n0 = len(rec.rows)
        for name, (cand, base) in bench_torchrl(a.torchrl_envs, a.steps, a.blocks).items():
            rec.add(f"torchrl_{name}_E{a.torchrl_envs}", f"{cand.label} vs the raw batched env from a reset, "
                    f"RendezvousGlobal N=20, E={a.torchrl_envs}, T={a.steps}", cand, base,
                    equal_work=f"a reset and {a.steps} steps of {a.torchrl_envs} copies per block on both sides",
                    target=TARGETS["b"] if name == "rollout" else "", headline=name == "rollout")  # fmt: skip
        print(format_rows(rec.rows[n0:]), flush=True)
        if a.profile:
            prof = profile_torchrl(a.torchrl_envs, a.steps, a.profile)
            raw_us = prof["raw env step"]
            for name, us in prof.items():
                print(f"(b) profile E={a.torchrl_envs:3d} {name:13s} {us:8.1f} us per env step = {us / raw_us:.3f} raw")
    rec.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
