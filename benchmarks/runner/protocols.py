"""Trial protocols: how one algorithm meets one task.

* :func:`run_blackbox` — ask → task ``evaluate`` → tell, until the evaluation budget is used or
  the optimizer stops. Every iteration logs the mean return / success / collision of the samples,
  the evaluations used and the wall time; every ``eval_every`` iterations (and always at the end)
  the mean of the search distribution is evaluated on ``eval_episodes`` episodes with fixed seeds.
* :func:`run_learner` — the step-based protocol: ``learner.learn(env, total_steps, callback)``
  (see :class:`Learner`). The callback receives a dict per learner iteration with ``steps`` (env
  steps so far) and, optionally, ``episode_returns`` / ``episode_successes`` /
  ``episode_collisions`` of the episodes finished since the last call; it returns ``False`` to ask
  the learner to stop. If the learner has ``predict(obs, deterministic=True)``, the runner rolls out
  the deterministic policy on a separate env (the step-based "return of the mean").

Seeds: every random stream derives from the trial seed through ``numpy.random.SeedSequence``
(optimizer / learner seed, per-iteration task seeds, evaluation seeds), so a trial is a pure
function of its spec.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

# SeedSequence stream ids under the trial seed.
OPTIMIZER_STREAM, _ITER_STREAM, _EVAL_STREAM = 0, 1, 2
_RESERVED = ("return", "is_success", "length", "collision")


def derived_seed(seed: int, *path: int) -> int:
    """A 31-bit seed derived from ``seed`` and a stream path (positive; pycma rejects 0)."""
    state = np.random.SeedSequence([int(seed), *map(int, path)]).generate_state(1, dtype=np.uint32)[0]
    return int(state % (2**31 - 2)) + 1


@runtime_checkable
class Learner(Protocol):
    """A step-based learner the runner can drive."""

    def learn(self, env: Any, total_steps: int, callback: Callable[[Mapping[str, Any]], bool]) -> Any: ...


def _rate(out: Mapping[str, np.ndarray], key: str) -> float | None:
    return float(np.mean(out[key])) if key in out else None


def _extras(out: Mapping[str, np.ndarray], prefix: str) -> dict[str, float]:
    """Means of the task's additional numeric metrics (distances, precision, ...)."""
    extra = {}
    for k, v in out.items():
        if k in _RESERVED or "seed" in k:  # per-episode seeds are bookkeeping, not metrics
            continue
        arr = np.asarray(v)
        if arr.ndim == 1 and arr.dtype.kind in "biuf" and arr.size:
            extra[f"{prefix}{k}"] = float(np.mean(arr))
    return extra


def run_blackbox(
    task: Any,
    optimizer: Any,
    *,
    seed: int,
    budget: int,
    eval_every: int,
    eval_episodes: int,
    log: Callable[[dict[str, Any]], None],
) -> str:
    """Optimise ``task`` with ``optimizer`` (maximising); returns the stop reason."""
    eval_seed = derived_seed(seed, _EVAL_STREAM)
    t0 = time.perf_counter()
    opt_time = 0.0
    evaluations = 0
    it = 0
    reason = ""
    while not reason:
        ta = time.perf_counter()
        X = np.asarray(optimizer.ask(), dtype=np.float64)
        opt_time += time.perf_counter() - ta
        out = task.evaluate(X, seeds=derived_seed(seed, _ITER_STREAM, it))
        ta = time.perf_counter()
        optimizer.tell(X, np.asarray(out["return"], dtype=np.float64))
        opt_time += time.perf_counter() - ta
        evaluations += X.shape[0]
        stop = optimizer.stop()
        if evaluations >= budget:
            reason = "budget"
        elif stop:
            reason = f"optimizer: {getattr(stop, 'reason', '') or 'stop'}"
        row: dict[str, Any] = {
            "iteration": it,
            "evaluations": evaluations,
            "sample_return": float(np.mean(out["return"])),
            "sample_return_max": float(np.max(out["return"])),
            "success_rate": _rate(out, "is_success"),
            "collision_rate": _rate(out, "collision"),
            "mean_return": None,
            "mean_success": None,
            "mean_collision": None,
            "extra": _extras(out, "sample_"),
        }
        if it % eval_every == 0 or reason:
            mean = np.tile(np.asarray(optimizer.mean, dtype=np.float64), (eval_episodes, 1))
            ev = task.evaluate(mean, seeds=eval_seed)
            row["mean_return"] = float(np.mean(ev["return"]))
            row["mean_success"] = _rate(ev, "is_success")
            row["mean_collision"] = _rate(ev, "collision")
            row["extra"].update(_extras(ev, "mean_"))
        row["wall_time"] = time.perf_counter() - t0
        row["opt_time"] = opt_time
        log(row)
        it += 1
    return reason


def _rollout(env: Any, learner: Any, seed: int) -> tuple[float, bool | None, bool | None]:
    """One deterministic episode of ``learner.predict``; (return, success, collision)."""
    obs, info = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        action = learner.predict(obs, deterministic=True)
        if isinstance(action, tuple):  # SB3 returns (action, state)
            action = action[0]
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        done = bool(term or trunc)
    success = info.get("is_success")
    collision = info.get("collision")
    return total, None if success is None else bool(success), None if collision is None else bool(collision)


def _reduce(fn: Callable[[Any], Any], values: Any) -> float | None:
    """``fn(values)`` as a float, ``None`` for a missing or empty sequence."""
    return float(fn(values)) if values is not None and len(values) else None


def _evaluate_policy(env: Any, learner: Any, seed: int, episodes: int) -> dict[str, float | None]:
    """Mean return / success / collision of ``episodes`` deterministic episodes with fixed seeds."""
    rs, ss, cs = zip(*[_rollout(env, learner, derived_seed(seed, _EVAL_STREAM, e)) for e in range(episodes)])
    return {
        "mean_return": float(np.mean(rs)),
        "mean_success": None if ss[0] is None else float(np.mean(ss)),
        "mean_collision": None if cs[0] is None else float(np.mean(cs)),
    }


def run_learner(
    make_env: Callable[[], Any],
    learner: Any,
    *,
    seed: int,
    budget: int,
    eval_every: int,
    eval_episodes: int,
    log: Callable[[dict[str, Any]], None],
) -> str:
    """Train ``learner`` for ``budget`` env steps through its ``learn``; returns the stop reason."""
    if not isinstance(learner, Learner):
        raise TypeError(f"{type(learner).__name__} has no learn(env, total_steps, callback)")
    env = make_env()
    env.reset(seed=derived_seed(seed, _ITER_STREAM))
    env.action_space.seed(derived_seed(seed, _ITER_STREAM, 1))
    eval_env = make_env() if hasattr(learner, "predict") else None
    t0 = time.perf_counter()
    state = {"it": 0, "steps": 0, "eval_time": 0.0}
    rows: list[dict[str, Any]] = []

    def callback(info: Mapping[str, Any]) -> bool:
        if "steps" not in info:
            raise KeyError("learner callback info must contain 'steps' (env steps so far)")
        steps = int(info["steps"])
        if steps < state["steps"]:
            raise ValueError(f"learner callback: 'steps' went backwards ({state['steps']} -> {steps})")
        state["steps"] = steps
        rets = info.get("episode_returns")
        row: dict[str, Any] = {
            "iteration": state["it"],
            "evaluations": steps,
            "sample_return": _reduce(np.mean, rets),
            "sample_return_max": _reduce(np.max, rets),
            "success_rate": _reduce(np.mean, info.get("episode_successes")),
            "collision_rate": _reduce(np.mean, info.get("episode_collisions")),
            "mean_return": None,
            "mean_success": None,
            "mean_collision": None,
            "extra": {},
        }
        last = steps >= budget
        if eval_env is not None and (state["it"] % eval_every == 0 or last):
            te = time.perf_counter()
            row.update(_evaluate_policy(eval_env, learner, seed, eval_episodes))
            state["eval_time"] += time.perf_counter() - te
        row["wall_time"] = time.perf_counter() - t0
        row["opt_time"] = row["wall_time"] - state["eval_time"]
        rows.append(row)
        log(row)
        state["it"] += 1
        return not last

    try:
        learner.learn(env, total_steps=budget, callback=callback)
        if not rows:
            raise RuntimeError(f"{type(learner).__name__}.learn returned without calling the callback once")
        if eval_env is not None and rows[-1]["mean_return"] is None:  # the final policy is always evaluated
            rows[-1].update(_evaluate_policy(eval_env, learner, seed, eval_episodes))
    finally:
        env.close()
        if eval_env is not None:
            eval_env.close()
    return "budget" if state["steps"] >= budget else "learner returned"
