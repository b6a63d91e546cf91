"""Trial protocols: how one algorithm meets one task.

* :func:`run_blackbox` — ask → task ``evaluate`` → tell, until the evaluation budget is used or
  the optimizer stops. Every iteration logs the mean return / success / collision of the samples,
  the evaluations used and the wall time; every ``eval_every`` iterations (and always at the end)
  the mean of the search distribution is evaluated on ``eval_episodes`` episodes with fixed seeds.
  The optimizer's diagnostics (:data:`OPTIMIZER_DIAGNOSTICS`) go into ``extra["opt_<name>"]``; on a
  task with precision ``targets`` (BBOB) the last row's ``extra["target_hits"]`` lists, per target,
  the evaluation that first reached it (``None``: never, within the budget) — the runtimes the
  ECDFs are drawn from. On a task whose env declares ``solution_features`` (several agents, versatile
  solutions) the last row's ``extra["solutions"]`` is the final distribution's distinct-solution record
  (:func:`benchmarks.runner.solutions.solution_summary`: every component of ``optimizer.components()``,
  or the mean, run on the evaluation episodes and counted up to permutations of the agents).
* :func:`run_learner` — the step-based protocol: ``learner.learn(env, total_steps, callback)``
  (see :class:`Learner`). The callback receives a dict per learner iteration with ``steps`` (env
  steps so far) and, optionally, ``episode_returns`` / ``episode_successes`` /
  ``episode_collisions`` of the episodes finished since the last call (and the statistics of
  :data:`SWARM_EXTRAS`, kept in ``extra``); it returns ``False`` to ask the learner to stop. A
  learner that sets ``stop_reason`` (divergence; also passed as ``info["stop_reason"]``) keeps its
  rows and the trial ends with that reason. If the learner has ``predict(obs, deterministic=True)``,
  the runner rolls out the deterministic policy on a separate env (the step-based "return of the
  mean").
* :func:`run_swarm_learner` — the same for swarm learners on swarm tasks (a learner whose
  ``task_kinds`` include ``"swarm"``, see :func:`learner_task_kinds`): the learner trains on
  ``registry.make_vec(task_id, num_envs=learner.num_envs, **kwargs)``; every iteration logs the
  thesis's average return G_bar (``sample_return``: mean undiscounted team return of the episodes
  finished in the iteration) and the update's statistics (``extra``: KL, entropy, ...); on the
  evaluation schedule the deterministic policy runs one episode in each of ``eval_episodes`` copies
  of a batched env with fixed seeds. The trained policy is saved to a checkpoint at the end.

Seeds: every random stream derives from the trial seed through ``numpy.random.SeedSequence``
(optimizer / learner seed, per-iteration task seeds, evaluation seeds), so a trial is a pure
function of its spec. Both learner protocols seed the env they hand to ``learn`` the same way
(:func:`seed_training_env`: ``reset(seed=...)`` and ``action_space.seed(...)`` from the trial seed),
so a learner that only steps it is reproducible; a learner may reset it again from its own seed
(which derives from the trial seed too), as TRPO and the SB3 learners do.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from benchmarks.runner.solutions import solution_summary, task_solution_spec

# SeedSequence stream ids under the trial seed.
OPTIMIZER_STREAM, _ITER_STREAM, _EVAL_STREAM = 0, 1, 2
_RESERVED = ("return", "is_success", "length", "collision")


def derived_seed(seed: int, *path: int) -> int:
    """A 31-bit seed derived from ``seed`` and a stream path (positive; pycma rejects 0)."""
    state = np.random.SeedSequence([int(seed), *map(int, path)]).generate_state(1, dtype=np.uint32)[0]
    return int(state % (2**31 - 2)) + 1


@runtime_checkable
class Learner(Protocol):
    """A step-based learner the runner can drive.

    Optional attributes: ``task_kinds`` (the task kinds it trains on, default ``("episodic",)``;
    with ``"swarm"`` it is given a batched swarm env on swarm tasks and needs ``act``), ``predict``
    (evaluation on Gymnasium envs), ``check_env``, ``stop_reason``, ``num_envs``, ``save``.
    """

    def learn(self, env: Any, total_steps: int, callback: Callable[[Mapping[str, Any]], bool]) -> Any: ...


#: what a learner without ``task_kinds`` trains on
DEFAULT_TASK_KINDS = ("episodic",)
_TASK_KINDS = ("episodic", "swarm")


def learner_task_kinds(learner: Any) -> tuple[str, ...]:
    """The task kinds ``learner`` trains on: its ``task_kinds`` (``"episodic"``: a Gymnasium env,
    ``"swarm"``: a batched swarm env), default :data:`DEFAULT_TASK_KINDS`.

    The older spelling ``env_kind = "swarm_batched"`` is read as ``task_kinds = ("swarm",)`` and
    warns (deprecated, kept for one release).
    """
    kinds = getattr(learner, "task_kinds", None)
    if kinds is None:
        env_kind = getattr(learner, "env_kind", None)
        if env_kind is None:
            return DEFAULT_TASK_KINDS
        if env_kind != "swarm_batched":
            raise ValueError(f"{type(learner).__name__}.env_kind must be 'swarm_batched', got {env_kind!r}")
        warnings.warn(
            f"{type(learner).__name__}.env_kind = 'swarm_batched' is deprecated and will be removed in the "
            "next release; set task_kinds = ('swarm',)",
            DeprecationWarning,
            stacklevel=2,
        )
        return ("swarm",)
    if isinstance(kinds, str) or not all(k in _TASK_KINDS for k in kinds) or not kinds:
        raise ValueError(
            f"{type(learner).__name__}.task_kinds must be a non-empty tuple of {_TASK_KINDS}, got {kinds!r}"
        )
    return tuple(kinds)


def seed_training_env(env: Any, seed: int) -> None:
    """Reset ``env`` (Gymnasium or batched swarm) and seed its action space from the trial ``seed``:
    what both learner protocols do before ``learn``."""
    env.reset(seed=derived_seed(seed, _ITER_STREAM))
    env.action_space.seed(derived_seed(seed, _ITER_STREAM, 1))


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


#: the optimizer's :class:`algos.common.diagnostics.Diagnostics` fields kept per iteration, as ``extra["opt_<name>"]``
OPTIMIZER_DIAGNOSTICS = ("kl_mean", "kl_cov", "entropy", "step_size_factor", "n_nonfinite")


def _diagnostics(diag: Mapping[str, Any] | None) -> dict[str, float]:
    """The finite numeric :data:`OPTIMIZER_DIAGNOSTICS` of one ``tell`` (an optimizer may report none)."""
    out = {}
    for k in OPTIMIZER_DIAGNOSTICS:
        v = (diag or {}).get(k)
        if isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and np.isfinite(v):
            out[f"opt_{k}"] = float(v)
    return out


class _FirstHits:
    """Evaluation by evaluation, when each precision target of a task (``task.targets``, e.g. BBOB's 51)
    was first reached, from the per-sample ``precision`` its ``evaluate`` reports; only evaluations
    within the budget count (the last batch may run past it)."""

    def __init__(self, targets: Any) -> None:
        self.targets = np.asarray(targets, dtype=np.float64)
        self.hits: list[int | None] = [None] * self.targets.size
        self.best = np.inf

    def add(self, precision: Any, done_before: int, budget: int) -> None:
        prec = np.asarray(precision, dtype=np.float64)[: max(0, budget - done_before)]
        if not prec.size:
            return
        running = np.minimum.accumulate(np.minimum(prec, self.best))
        self.best = float(running[-1])
        for j, target in enumerate(self.targets):
            if self.hits[j] is None:
                reached = np.flatnonzero(running <= target * (1 + 1e-12))
                if reached.size:
                    self.hits[j] = done_before + int(reached[0]) + 1


class RunFailed(RuntimeError):
    """A trial that ran but produced no result (e.g. its optimizer broke down); recorded as failed."""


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
    """Optimise ``task`` with ``optimizer`` (maximising); returns the stop reason.

    Raises ``ValueError`` before evaluating anything when ``budget`` is smaller than the optimizer's
    population (the run would be one batch of initial samples and no update), and
    :class:`RunFailed` when the optimizer stops with a breakdown (``stop().failed``, e.g. a
    non-finite distribution): such a run has no result, and the runner records it as failed.
    """
    popsize = getattr(optimizer, "popsize", None)
    if popsize is not None and budget < int(popsize):
        raise ValueError(
            f"budget {budget} evaluations is smaller than the population of {type(optimizer).__name__} "
            f"({int(popsize)} samples per iteration): the run would end after one batch without an update"
        )
    eval_seed = derived_seed(seed, _EVAL_STREAM)
    t0 = time.perf_counter()
    opt_time = 0.0
    evaluations = 0
    it = 0
    reason = ""
    targets = getattr(task, "targets", None)
    first_hits = _FirstHits(targets) if targets is not None else None
    solutions = task_solution_spec(task)
    while not reason:
        ta = time.perf_counter()
        X = np.asarray(optimizer.ask(), dtype=np.float64)
        opt_time += time.perf_counter() - ta
        out = task.evaluate(X, seeds=derived_seed(seed, _ITER_STREAM, it))
        ta = time.perf_counter()
        diag = optimizer.tell(X, np.asarray(out["return"], dtype=np.float64))
        opt_time += time.perf_counter() - ta
        if first_hits is not None and "precision" in out:
            first_hits.add(out["precision"], evaluations, budget)
        evaluations += X.shape[0]
        stop = optimizer.stop()
        if stop and getattr(stop, "failed", False):
            raise RunFailed(
                f"{type(optimizer).__name__} broke down after {it + 1} iteration(s) ({evaluations} of {budget} "
                f"evaluations): {getattr(stop, 'reason', '') or 'failed'}; the run has no result "
                "(is sigma0 or x0 far outside the task's scale?)"
            )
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
            "extra": {**_extras(out, "sample_"), **_diagnostics(diag)},
        }
        if it % eval_every == 0 or reason:
            mean = np.tile(np.asarray(optimizer.mean, dtype=np.float64), (eval_episodes, 1))
            ev = task.evaluate(mean, seeds=eval_seed)
            row["mean_return"] = float(np.mean(ev["return"]))
            row["mean_success"] = _rate(ev, "is_success")
            row["mean_collision"] = _rate(ev, "collision")
            row["extra"].update(_extras(ev, "mean_"))
        if reason and first_hits is not None:
            row["extra"]["target_hits"] = list(first_hits.hits)  # evaluations to each target, None = never
        if reason and solutions is not None:  # the final distribution's distinct solutions (thesis 6.2)
            row["extra"]["solutions"] = solution_summary(
                task.evaluate, solutions[0], optimizer, seed=eval_seed, episodes=eval_episodes,
                quality_bar=solutions[1], threshold=solutions[2], samples=evaluations,
            )  # fmt: skip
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


class _LearnerRows:
    """The runner's side of a learner callback: checks ``steps``, builds and logs one row per call."""

    def __init__(self, log: Callable[[dict[str, Any]], None]) -> None:
        self.log = log
        self.t0 = time.perf_counter()
        self.it, self.steps, self.eval_time = 0, 0, 0.0
        self.rows: list[dict[str, Any]] = []

    def start(self, info: Mapping[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
        """A new row from the callback's ``info`` (``steps`` required, never decreasing)."""
        if "steps" not in info:
            raise KeyError("learner callback info must contain 'steps' (env steps so far)")
        steps = int(info["steps"])
        if steps < self.steps:
            raise ValueError(f"learner callback: 'steps' went backwards ({self.steps} -> {steps})")
        self.steps = steps
        rets = info.get("episode_returns")
        return {
            "iteration": self.it,
            "evaluations": steps,
            "sample_return": _reduce(np.mean, rets),
            "sample_return_max": _reduce(np.max, rets),
            "success_rate": _reduce(np.mean, info.get("episode_successes")),
            "collision_rate": _reduce(np.mean, info.get("episode_collisions")),
            "mean_return": None,
            "mean_success": None,
            "mean_collision": None,
            "extra": extra,
        }

    def timed_eval(self, fn: Callable[[], Any]) -> None:
        te = time.perf_counter()
        fn()
        self.eval_time += time.perf_counter() - te

    def stamp(self, row: dict[str, Any]) -> None:
        row["wall_time"] = time.perf_counter() - self.t0
        row["opt_time"] = row["wall_time"] - self.eval_time

    def finish(self, row: dict[str, Any]) -> None:
        """Stamp the wall/optimisation time, store and log ``row``."""
        self.stamp(row)
        self.rows.append(row)
        self.log(row)
        self.it += 1

    def conclude(
        self, learner: Any, evaluate_last: Callable[[dict[str, Any]], None] | None, stamp: bool = False
    ) -> str | None:
        """After ``learn``: check it logged, evaluate the final policy on the last row unless it was
        (a diverged policy's evaluation error is kept in ``extra["eval_error"]``; ``stamp`` re-times
        the row), and return the learner's ``stop_reason``."""
        if not self.rows:
            raise RuntimeError(f"{type(learner).__name__}.learn returned without calling the callback once")
        reason = getattr(learner, "stop_reason", None)
        last = self.rows[-1]
        if evaluate_last is not None and last["mean_return"] is None:  # the final policy is always evaluated
            try:
                evaluate_last(last)
            except ValueError as exc:  # a diverged policy may act non-finitely; keep the rows
                if reason is None:
                    raise
                last["extra"]["eval_error"] = str(exc)
            if stamp:
                self.stamp(last)
        return reason

    def resume_extra(self, key: str | None) -> dict[str, Any]:
        """What a training state file keeps of the rows (see :meth:`restore`)."""
        return {"key": key, "rows": self.rows, "eval_time": self.eval_time}

    def restore(self, extra: Mapping[str, Any]) -> None:
        """Continue after the rows of :meth:`resume_extra` (logged again; the clock goes on from the
        last row's wall time)."""
        rows = [dict(r) for r in extra["rows"]]
        self.rows, self.it = [], 0
        self.eval_time = float(extra["eval_time"])
        self.steps = int(rows[-1]["evaluations"])
        self.t0 = time.perf_counter() - float(rows[-1]["wall_time"])
        for row in rows:
            self.rows.append(row)
            self.log(row)
            self.it += 1

    def outcome(self, reason: str | None, budget: int) -> str:
        """The trial's stop reason: the learner's, else whether the budget was used."""
        if reason:
            return str(reason)
        return "budget" if self.steps >= budget else "learner returned"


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
    seed_training_env(env, seed)
    eval_env = make_env() if hasattr(learner, "predict") else None
    book = _LearnerRows(log)

    def callback(info: Mapping[str, Any]) -> bool:
        row = book.start(info, _swarm_extras(info))
        last = book.steps >= budget or bool(info.get("stop_reason"))
        if eval_env is not None and (book.it % eval_every == 0 or last) and not info.get("stop_reason"):
            book.timed_eval(lambda: row.update(_evaluate_policy(eval_env, learner, seed, eval_episodes)))
        book.finish(row)
        return not last

    def evaluate_last(row: dict[str, Any]) -> None:
        row.update(_evaluate_policy(eval_env, learner, seed, eval_episodes))

    try:
        learner.learn(env, total_steps=budget, callback=callback)
        reason = book.conclude(learner, evaluate_last if eval_env is not None else None)
    finally:
        env.close()
        if eval_env is not None:
            eval_env.close()
    return book.outcome(reason, budget)


# ------------------------------------------------------------------------ swarm learners
#: per-iteration statistics of a swarm learner's callback kept in the row's ``extra``
SWARM_EXTRAS = (
    "kl",
    "entropy",
    "surrogate_gain",
    "line_search_steps",
    "value_loss",
    "explained_variance",
    "agent_transitions",
    "samples",
    "sample_time",
    "update_time",
)


def uses_swarm_env(task_id: str, learner: Any) -> bool:
    """Whether ``learner`` trains on a batched swarm env: it trains on swarm tasks only
    (``task_kinds == ("swarm",)``), or ``task_id`` is a swarm task."""
    import registry

    if "episodic" not in learner_task_kinds(learner):
        return True
    try:
        return registry.task_spec(task_id).kind == "swarm"
    except KeyError:  # not a registered task: the learner's env is made (and fails) by name
        return False


def _can_terminate(task: Any) -> bool:
    """Whether a swarm task ends episodes before the time limit (pursuit: capture)."""
    return bool(getattr(task, "can_terminate", False))


def evaluate_swarm_policy(env: Any, policy: Any, seed: int) -> dict[str, Any]:
    """One deterministic episode in every copy of the batched swarm env ``env`` (reset with ``seed``).

    Plays all copies with ``policy.act(obs, deterministic=True)`` until each has ended its first
    episode (terminated or truncated; :func:`swarm_envs.evaluation.run_batch`, the core of
    :func:`registry.evaluate_policy`, which reports the task's full metrics). ``mean_return``: mean
    over copies of the undiscounted team return (:func:`swarm_envs.core.team_reward` summed over the
    episode); ``mean_success``: for tasks that can terminate (pursuit), the fraction of copies that
    terminated (captured) before the time limit, else ``None``; ``extra``: the mean episode length.
    """
    from swarm_envs.evaluation import run_batch

    obs, _ = env.reset(seed=seed)
    out = run_batch(env.task, obs, lambda o: policy.act(o, deterministic=True), int(env.task.max_steps))
    return {
        "mean_return": float(np.mean(out["return"])),
        "mean_success": float(np.mean(out["capture"] > 0)) if _can_terminate(env.task) else None,
        "mean_collision": None,
        "extra": {"mean_length": float(np.mean(out["length"]))},
    }


def _swarm_extras(info: Mapping[str, Any]) -> dict[str, float]:
    extra: dict[str, float] = {}
    for k in SWARM_EXTRAS:
        v = info.get(k)
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
            extra[k] = float(v)
    lengths = info.get("episode_lengths")
    if lengths is not None:
        extra["episodes"] = float(len(lengths))
        if len(lengths):
            extra["episode_length"] = float(np.mean(lengths))
    return extra


def run_swarm_learner(
    task_id: str,
    task_kwargs: Mapping[str, Any],
    learner: Any,
    *,
    seed: int,
    budget: int,
    eval_every: int,
    eval_episodes: int,
    log: Callable[[dict[str, Any]], None],
    checkpoint: Any = None,
    state: Any = None,
    state_every: int = 1,
    state_key: str | None = None,
) -> str:
    """Train a swarm learner for ``budget`` env steps on a batched swarm env; returns the stop reason.

    The learner trains on ``registry.make_vec(task_id, num_envs=learner.num_envs, **task_kwargs)``,
    seeded from the trial seed by :func:`seed_training_env` as in :func:`run_learner`. Rows:
    ``evaluations`` = env steps (one step of one copy); ``sample_return`` = G_bar, the mean
    undiscounted team return of the episodes that ended in the iteration (``None`` if none ended;
    the team reward is the mean over the alive agents' rewards, which is every agent's reward on the
    shared-reward tasks, so an episode's return is
    each agent's return and their mean); ``extra`` = :data:`SWARM_EXTRAS` of the callback, the number
    and mean length of those episodes. Every ``eval_every`` iterations and after the last one,
    :func:`evaluate_swarm_policy` on ``eval_episodes`` copies with fixed seeds fills
    ``mean_return`` / ``mean_success``. A learner that sets ``stop_reason`` (divergence) keeps its
    rows and returns that reason. With ``checkpoint`` (a path) the
    trained policy is saved there at the end (``learner.save``) and the path is noted in the last
    row's ``extra["checkpoint"]``.

    Resuming: with ``state`` (a path) and a learner that is ``resumable`` (``save_state`` /
    ``read_state`` / ``load_state_dict``: swarm TRPO, SB3's on-policy learners, torchrl MAPPO), the learner's full
    training state and the rows so far are written there atomically after every
    ``state_every``-th iteration and after the last. A trial that finds that file (an earlier
    attempt was interrupted) continues from it instead of from scratch: the restored rows are logged
    again, learning goes on for the rest of the budget, and the rows and weights end bitwise equal
    to an uninterrupted trial's (wall times aside; see :meth:`algos.trpo.TRPO.state_dict` for the
    tasks whose physics cannot be saved). ``state_key`` names the attempt (run id and code
    version); a file with another key, or one that cannot be read, is set aside (renamed
    ``*.discarded``) and the trial starts over, noting why in its first row's
    ``extra["resume_discarded"]``. Deleting the file after the result is recorded is the caller's
    job (:func:`benchmarks.runner.trial.discard_state`).
    """
    import registry

    if not isinstance(learner, Learner) or not hasattr(learner, "act"):
        raise TypeError(f"{type(learner).__name__} needs learn(env, total_steps, callback) and act(obs, deterministic)")
    kwargs = dict(task_kwargs)
    env = registry.make_vec(task_id, num_envs=int(getattr(learner, "num_envs", 1)), **kwargs)
    seed_training_env(env, seed)
    eval_env = registry.make_vec(task_id, num_envs=eval_episodes, **kwargs)
    eval_seed = derived_seed(seed, _EVAL_STREAM)
    book = _LearnerRows(log)

    def evaluate(row: dict[str, Any]) -> None:
        def run() -> None:
            ev = evaluate_swarm_policy(eval_env, learner, eval_seed)
            row["extra"].update(ev.pop("extra"))
            row.update(ev)

        book.timed_eval(run)

    methods = ("save_state", "read_state", "load_state_dict")
    resumable = state is not None and bool(getattr(learner, "resumable", False))
    resumable = resumable and all(hasattr(learner, m) for m in methods)
    discarded = _resume(learner, env, book, state, state_key) if resumable else None

    def callback(info: Mapping[str, Any]) -> bool:
        row = book.start(info, _swarm_extras(info))
        if discarded is not None and not book.rows:
            row["extra"]["resume_discarded"] = discarded
        last = book.steps >= budget or bool(info.get("stop_reason"))
        if book.it % eval_every == 0 and not last:  # the last row is evaluated after learn returns
            evaluate(row)
        book.finish(row)
        if resumable and (last or book.it % state_every == 0):
            learner.save_state(state, extra=book.resume_extra(state_key))
        return not last

    try:
        left = budget - book.steps
        if left > 0 and not getattr(learner, "stop_reason", None):
            learner.learn(env, total_steps=left, callback=callback)
        reason = book.conclude(learner, evaluate, stamp=True)
        if checkpoint is not None and hasattr(learner, "save"):  # the saved policy = the evaluated one
            book.rows[-1]["extra"]["checkpoint"] = str(learner.save(checkpoint) or checkpoint)
    finally:
        env.close()
        eval_env.close()
    return book.outcome(reason, budget)


def _resume(learner: Any, env: Any, book: _LearnerRows, state: Any, key: str | None) -> str | None:
    """Continue ``learner`` and ``book`` from the training state file ``state`` if there is one;
    returns why a file was set aside instead (``None``: resumed, or nothing to resume). A learner
    refuses a state before it changes anything, so a refused one starts over as a fresh one."""
    from pathlib import Path

    path = Path(state)
    if not path.is_file():
        return None
    try:
        payload = learner.read_state(path)
        extra = payload["extra"]
        if extra.get("key") != key:
            raise ValueError(f"it belongs to attempt {extra.get('key')!r}, not {key!r}")
        rows = extra["rows"]
        if not rows or not isinstance(rows, list):
            raise ValueError("it holds no rows")
        learner.load_state_dict(payload["state"], env)
    except (ValueError, KeyError, TypeError) as exc:
        path.replace(path.with_name(path.name + ".discarded"))
        return f"training state {path.name} set aside: {exc}"
    book.restore(extra)
    return None
