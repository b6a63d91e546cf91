"""The one registry of policy-search-zoo: every task id and every algorithm name.

Tasks come in two kinds:

* ``swarm`` tasks are PettingZoo parallel envs served by the batched numpy core in
  :mod:`swarm_envs`. ``make(id)`` returns a :class:`pettingzoo.ParallelEnv`,
  ``make_vec(id, num_envs=E)`` the batched swarm env (arrays with a leading ``(E, N)``) and
  ``make_agent_vec(id, num_envs=E)`` a Gymnasium ``VectorEnv`` over (env copy, agent) pairs.
* ``episodic`` tasks are Gymnasium envs (registered with :func:`gymnasium.register`, so
  ``gym.make("pszoo/...")`` works once this module is imported). ``make`` returns the
  ``gym.make`` env and ``make_vec`` calls ``gym.make_vec``.
* ``bbob`` tasks are the COCO ``bbob`` problems ``bbob/f<function>-d<dim>-i<instance>``
  (table in :mod:`benchmarks.bbob.suite`, the benchmark layer's one task table: COCO's functions are
  a benchmark suite, not envs; that module imports nothing of the project). ``make`` returns the
  black-box task (``dim``, ``evaluate(params, seeds)``) the runner optimises.

Algorithms come in two kinds as well: ``blackbox`` optimizers (ask/tell, built with
:func:`make_optimizer`) and ``learner`` algorithms (``learn(env, total_steps, callback)``).

Third-party packages add their own through the entry-point groups
``policy_search_zoo.tasks`` and ``policy_search_zoo.algos``: each entry point names a callable
that is called once with this module, e.g. ``def register(reg): reg.register_task(...)``.

Entry points of built-in tasks and algorithms are ``"module:attr"`` strings, imported only when
the task or algorithm is made, so ``import registry`` stays cheap.

Plug-ins (entry points, and the runner's config ``imports``) register inside
:func:`plugin_context`: every spec records its ``origin`` (``"builtin"``, the plug-in, or
``"python"`` for code that calls ``register_*`` itself); a plug-in may not replace a built-in name
even with ``override=True`` unless that name is allowed explicitly (``allow_override``, or the
environment variable ``PSZOO_ALLOW_OVERRIDE=name,name``); a plug-in that fails — also by
``sys.exit`` — leaves no registration behind, and its ``SystemExit`` becomes a :class:`PluginError`
naming it.
"""

from __future__ import annotations

import contextlib
import difflib
import importlib
import inspect
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from algos import meta_optimizers as _meta_optimizers

TaskKind = Literal["swarm", "episodic", "bbob"]
AlgoKind = Literal["blackbox", "learner"]

NAMESPACE = "pszoo"
TASK_ENTRY_POINT_GROUP = "policy_search_zoo.tasks"
ALGO_ENTRY_POINT_GROUP = "policy_search_zoo.algos"

# Façades of the swarm core; they take the task class plus keyword arguments.
_SWARM_PARALLEL = "swarm_envs.parallel:SwarmParallelEnv"
_SWARM_BATCHED = "swarm_envs.batched:BatchedSwarmEnv"
_SWARM_AGENT_VEC = "swarm_envs.agent_vector:AgentVectorEnv"
_SWARM_SB3 = "swarm_envs.sb3:SB3AgentVecEnv"
_SWARM_TORCHRL = "swarm_envs.torchrl:SwarmTorchRLEnv"


@dataclass(frozen=True)
class TaskSpec:
    """A registered task: id, kind, entry point (``"module:attr"`` or callable), defaults."""

    id: str
    kind: TaskKind
    entry_point: str | Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    max_episode_steps: int | None = None
    origin: str = "builtin"


@dataclass(frozen=True)
class AlgoSpec:
    """A registered algorithm: name, kind, entry point and a one-line description."""

    name: str
    kind: AlgoKind
    entry_point: str | Callable[..., Any]
    description: str = ""
    origin: str = "builtin"


_TASKS: dict[str, TaskSpec] = {}
_ALGOS: dict[str, AlgoSpec] = {}
_PLUGINS_LOADED = False
#: who registers now: "builtin" while this module registers its own, a plug-in's name inside
#: :func:`plugin_context`, "python" otherwise
_ORIGIN = "builtin"
_ALLOWED_OVERRIDES: frozenset[str] = frozenset()
_BBOB_ID_FORM = "bbob/..."  # how the built-in BBOB ids read (set with them)
ALLOW_OVERRIDE_ENV = "PSZOO_ALLOW_OVERRIDE"


class PluginError(RuntimeError):
    """A plug-in failed to load (its registrations were rolled back)."""


def env_allowed_overrides() -> frozenset[str]:
    """Built-in names that plug-ins may replace, from ``$PSZOO_ALLOW_OVERRIDE`` (comma-separated)."""
    return frozenset(n.strip() for n in os.environ.get(ALLOW_OVERRIDE_ENV, "").split(",") if n.strip())


@contextlib.contextmanager
def plugin_context(origin: str, allow_override: Iterable[str] = ()) -> Iterator[None]:
    """Run a plug-in's registrations as ``origin``: all of them or, if it raises, none.

    ``allow_override`` (plus ``$PSZOO_ALLOW_OVERRIDE``) names the built-in tasks/algorithms it may
    replace. A ``SystemExit`` raised by the plug-in becomes a :class:`PluginError` naming it.
    """
    global _ORIGIN, _ALLOWED_OVERRIDES
    saved = (_ORIGIN, _ALLOWED_OVERRIDES, dict(_TASKS), dict(_ALGOS), dict(gym.registry))
    _ORIGIN, _ALLOWED_OVERRIDES = origin, frozenset(allow_override) | env_allowed_overrides()
    try:
        yield
    except BaseException as exc:
        _TASKS.clear()
        _TASKS.update(saved[2])
        _ALGOS.clear()
        _ALGOS.update(saved[3])
        gym.registry.clear()
        gym.registry.update(saved[4])
        if isinstance(exc, SystemExit):
            raise PluginError(f"plug-in {origin} called sys.exit({exc.code!r}) while loading") from None
        raise
    finally:
        _ORIGIN, _ALLOWED_OVERRIDES = saved[0], saved[1]


def _check_replace(what: str, name: str, old: TaskSpec | AlgoSpec | None, override: bool) -> None:
    if old is None:
        return
    if not override:
        raise ValueError(f"{what} {name!r} is already registered (pass override=True to replace it)")
    if old.origin == "builtin" and _ORIGIN not in ("builtin", "python") and name not in _ALLOWED_OVERRIDES:
        raise ValueError(
            f"plug-in {_ORIGIN} may not replace the built-in {what} {name!r}; allow it explicitly "
            f"(config key allow_override: [{name}] or {ALLOW_OVERRIDE_ENV}={name})"
        )


def load_entry_point(entry_point: str | Callable[..., Any]) -> Any:
    """Resolve ``"package.module:attr"`` (or return a callable unchanged)."""
    if callable(entry_point):
        return entry_point
    module_name, _, attr = entry_point.partition(":")
    if not attr:
        raise ValueError(f"entry point {entry_point!r} must have the form 'module:attr'")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, attr)
    except AttributeError as exc:
        raise ImportError(f"entry point {entry_point!r}: module {module_name!r} has no {attr!r}") from exc


# --------------------------------------------------------------------------- tasks
def register_task(
    id: str,
    kind: TaskKind,
    entry_point: str | Callable[..., Any],
    kwargs: Mapping[str, Any] | None = None,
    description: str = "",
    max_episode_steps: int | None = None,
    *,
    override: bool = False,
) -> TaskSpec:
    """Register a task id. Episodic ids are also registered with Gymnasium."""
    if kind not in ("swarm", "episodic", "bbob"):
        raise ValueError(f"task {id!r}: kind must be 'swarm', 'episodic' or 'bbob', got {kind!r}")
    _check_replace("task", id, _TASKS.get(id), override)
    spec = TaskSpec(id, kind, entry_point, dict(kwargs or {}), description, max_episode_steps, _ORIGIN)
    _TASKS[id] = spec
    if kind == "episodic":
        if id in gym.registry and override:
            del gym.registry[id]
        if id not in gym.registry:
            gym.register(
                id=id,
                entry_point=entry_point,
                kwargs=dict(kwargs or {}),
                max_episode_steps=max_episode_steps,
                disable_env_checker=True,
            )
    return spec


def _unknown(what: str, name: str, known: list[str]) -> KeyError:
    close = difflib.get_close_matches(name, known, n=3)
    hint = f" Did you mean {', '.join(map(repr, close))}?" if close else ""
    bbob = [k for k in known if k in _TASKS and _TASKS[k].kind == "bbob" and _TASKS[k].origin == "builtin"]
    listed = sorted(set(known) - set(bbob)) + ([_BBOB_ID_FORM] if bbob else [])  # 2160 ids in one pattern
    return KeyError(f"unknown {what} {name!r}.{hint} Known: {', '.join(listed)}")


def task_spec(id: str) -> TaskSpec:
    """The :class:`TaskSpec` of ``id``; raises ``KeyError`` naming the known ids (for a malformed
    ``bbob/...`` id: what is wrong with it)."""
    _load_plugins()
    try:
        return _TASKS[id]
    except KeyError:
        malformed = _bbob_id_error(id)  # a bbob/... id out of the suite's range: say what is wrong with it
        raise (KeyError(malformed) if malformed else _unknown("task id", id, list(_TASKS))) from None


def _bbob_id_error(id: str) -> str | None:
    """What is wrong with a malformed ``bbob/...`` id (the suite's message), None for any other id."""
    from benchmarks.bbob import suite as bbob_suite  # the task table (the registry registers it)

    if not bbob_suite.is_bbob_id(id):
        return None
    try:
        bbob_suite.parse_id(id)
    except ValueError as exc:
        return str(exc)
    return None


def list_tasks(kind: TaskKind | None = None) -> list[str]:
    """Sorted ids of all registered tasks (optionally of one kind)."""
    _load_plugins()
    return sorted(t for t, s in _TASKS.items() if kind is None or s.kind == kind)


def _check_kwargs(spec: TaskSpec, target: Any, kwargs: Mapping[str, Any]) -> None:
    """Reject keyword arguments the task's constructor does not take, naming the allowed ones."""
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    allowed = [n for n, p in params.items() if p.kind is not inspect.Parameter.VAR_POSITIONAL]
    bad = [k for k in kwargs if k not in allowed]
    if bad:
        raise TypeError(f"task {spec.id!r}: unknown keyword argument(s) {bad}; allowed: {sorted(allowed)}")


def _swarm_task_class(spec: TaskSpec, kwargs: Mapping[str, Any]) -> tuple[Any, dict[str, Any]]:
    task_cls = load_entry_point(spec.entry_point)
    merged = {**spec.kwargs, **kwargs}
    return task_cls, merged


def make(id: str, **kwargs: Any) -> Any:
    """Make one env: a PettingZoo ``ParallelEnv`` (swarm) or a Gymnasium env (episodic)."""
    spec = task_spec(id)
    if spec.kind == "episodic":
        _check_kwargs(spec, load_entry_point(spec.entry_point), kwargs)
        return gym.make(id, **kwargs)
    if spec.kind == "bbob":
        if kwargs:
            raise TypeError(f"BBOB task {id!r} takes no kwargs, got {sorted(kwargs)}")
        return load_entry_point(spec.entry_point)(**spec.kwargs)
    task_cls, merged = _swarm_task_class(spec, kwargs)
    return load_entry_point(_SWARM_PARALLEL)(task_cls, **merged)


def _num_envs(num_envs: Any) -> int:
    """``num_envs`` as an int (numpy integers too); anything but a positive int raises ``ValueError``."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
    return int(num_envs)


def make_vec(id: str, num_envs: int = 1, seed: int | None = None, **kwargs: Any) -> Any:
    """Make the batched version of a task.

    Swarm: the batched swarm env with ``num_envs`` copies. Episodic: ``gym.make_vec``
    (``vectorization_mode`` may be passed; defaults to ``"sync"``); ``seed`` is applied by the
    first ``reset`` of the returned vector env.
    """
    spec = task_spec(id)
    num_envs = _num_envs(num_envs)
    if spec.kind == "bbob":
        raise ValueError(f"BBOB task {id!r} has no vector env; make({id!r}) evaluates batches of points")
    if spec.kind == "episodic":
        mode = kwargs.pop("vectorization_mode", "sync")
        _check_kwargs(spec, load_entry_point(spec.entry_point), kwargs)
        return gym.make_vec(id, num_envs=num_envs, vectorization_mode=mode, **kwargs)
    task_cls, merged = _swarm_task_class(spec, kwargs)
    venv = load_entry_point(_SWARM_BATCHED)(task_cls, num_envs=num_envs, seed=seed, **merged)
    venv.task_id, venv.task_kwargs = id, dict(kwargs)  # learners record these in checkpoints
    return venv


def _swarm_facade(maker: str, entry_point: str, id: str, num_envs: Any, seed: int | None, kwargs: Any) -> Any:
    """The façade ``entry_point(task_cls, num_envs=, seed=, **task_kwargs)`` of the swarm task ``id``
    (what :func:`make_agent_vec`, :func:`make_sb3_vec` and :func:`make_torchrl` share)."""
    spec = task_spec(id)
    if spec.kind != "swarm":
        hint = f"; use torchrl.envs.GymEnv({id!r})" if maker == "make_torchrl" else ""
        raise ValueError(f"{maker} needs a swarm task, {id!r} is {spec.kind}{hint}")
    task_cls, merged = _swarm_task_class(spec, kwargs)
    return load_entry_point(entry_point)(task_cls, num_envs=_num_envs(num_envs), seed=seed, **merged)


def make_agent_vec(id: str, num_envs: int = 1, seed: int | None = None, **kwargs: Any) -> Any:
    """A Gymnasium ``VectorEnv`` over (env copy, agent) pairs of a swarm task (parameter sharing)."""
    return _swarm_facade("make_agent_vec", _SWARM_AGENT_VEC, id, num_envs, seed, kwargs)


def make_sb3_vec(id: str, num_envs: int = 1, seed: int | None = None, **kwargs: Any) -> Any:
    """A Stable-Baselines3 ``VecEnv`` over (env copy, agent) pairs of a swarm task
    (:class:`swarm_envs.sb3.SB3AgentVecEnv`; needs the ``[sb3]`` extra)."""
    return _swarm_facade("make_sb3_vec", _SWARM_SB3, id, num_envs, seed, kwargs)


def make_torchrl(id: str, num_envs: int = 1, seed: int | None = None, **kwargs: Any) -> Any:
    """A torchrl env of a swarm task with ``batch_size [num_envs]`` in VMAS's layout
    (:class:`swarm_envs.torchrl.SwarmTorchRLEnv`; needs the ``[torchrl]`` extra). Episodic tasks
    under torchrl: ``torchrl.envs.GymEnv(id)`` once this module is imported."""
    return _swarm_facade("make_torchrl", _SWARM_TORCHRL, id, num_envs, seed, kwargs)


# ---------------------------------------------------------------------- algorithms
def register_algo(
    name: str,
    kind: AlgoKind,
    entry_point: str | Callable[..., Any],
    description: str = "",
    *,
    override: bool = False,
) -> AlgoSpec:
    """Register an algorithm name (``blackbox`` optimizer or step-based ``learner``)."""
    if kind not in ("blackbox", "learner"):
        raise ValueError(f"algorithm {name!r}: kind must be 'blackbox' or 'learner', got {kind!r}")
    _check_replace("algorithm", name, _ALGOS.get(name), override)
    spec = AlgoSpec(name, kind, entry_point, description, _ORIGIN)
    _ALGOS[name] = spec
    return spec


def algo_spec(name: str) -> AlgoSpec:
    """The :class:`AlgoSpec` of ``name``; raises ``KeyError`` naming the known names."""
    _load_plugins()
    try:
        return _ALGOS[name]
    except KeyError:
        raise _unknown("algorithm", name, list(_ALGOS)) from None


def list_algos(kind: AlgoKind | None = None) -> list[str]:
    """Sorted names of all registered algorithms (optionally of one kind)."""
    _load_plugins()
    return sorted(a for a, s in _ALGOS.items() if kind is None or s.kind == kind)


def make_optimizer(
    name: str,
    dim: int,
    x0: Any = None,
    sigma0: float = 1.0,
    seed: int | None = None,
    **hyper: Any,
) -> Any:
    """Build a black-box optimizer (maximising) by name.

    ``x0`` defaults to zeros, ``sigma0`` is the initial standard deviation, ``hyper`` overrides
    fields of the optimizer's hyper-parameter dataclass (unknown fields raise ``TypeError``).
    """
    spec = algo_spec(name)
    if spec.kind != "blackbox":
        raise ValueError(f"{name!r} is a {spec.kind}, not a black-box optimizer")
    if not isinstance(dim, (int, np.integer)) or isinstance(dim, bool) or dim < 1:
        raise ValueError(f"dim must be a positive int, got {dim!r}")
    dim = int(dim)  # numpy integers too
    cls = load_entry_point(spec.entry_point)
    return cls(dim=dim, x0=x0, sigma0=sigma0, seed=seed, **hyper)


class OptimizerFactory:
    """``factory(x0=, sigma0=, seed=, popsize=)`` building the registered optimizer ``name`` (picklable).

    What the meta-optimizers of :mod:`algos.meta_optimizers` (``Restart("cma_es", ...)``) get for an optimizer name:
    this module installs it as their name resolver, so ``algos`` never imports the registry."""

    def __init__(self, name: str, dim: int, hyper: Mapping[str, Any]) -> None:
        algo_spec(name)  # unknown names fail here, with suggestions
        self.name, self.dim, self.hyper = name, dim, dict(hyper)

    def __call__(self, popsize: int | None = None, **kw: Any) -> Any:
        extra = self.hyper if popsize is None else {**self.hyper, "popsize": popsize}
        return make_optimizer(self.name, self.dim, **kw, **extra)


def make_learner(name: str, **kwargs: Any) -> Any:
    """Build a step-based learner (``learn(env, total_steps, callback)``) by name."""
    spec = algo_spec(name)
    if spec.kind != "learner":
        raise ValueError(f"{name!r} is a {spec.kind}, not a step-based learner")
    return load_entry_point(spec.entry_point)(**kwargs)


def _policy_loader(path: Any) -> Any:
    """The reader of the policy checkpoint ``path``: torchrl MAPPO's (:func:`algos.torchrl_mappo.load_policy`)
    for its format, else the swarm policies' (:func:`algos.policies.checkpoint.load_checkpoint`,
    which also names what is wrong with a file that is neither)."""
    from algos.policies.checkpoint import load_checkpoint
    from algos.torchrl_mappo import is_policy_file
    from algos.torchrl_mappo import load_policy as load_mappo_policy

    return load_mappo_policy if is_policy_file(path) else load_checkpoint


def load_policy(path: Any, task: Any = None, threads: int | None = 1) -> Any:
    """Load a trained swarm policy checkpoint (``learner.save(path)``: swarm TRPO's, torchrl MAPPO's).

    Returns an object with ``act(obs, deterministic=True)`` for batched observations ``(E, N, ...)``
    at any swarm size (torchrl MAPPO's actor: at the size it was trained with; another raises).
    ``task`` may be a task id, a batched env or a swarm task. With a task id the
    env is made with the observation keyword arguments the checkpoint was trained with (e.g.
    ``feature_set='extended'`` of an NN+ policy), so what is checked is that the policy belongs to
    that task: its task id, dynamics and observations. A mismatch, a corrupt file or a file that is
    no checkpoint raises ``ValueError`` naming the file and what differs. ``act`` runs on
    ``threads`` torch threads (default 1; the process's count is restored after each call; ``None``:
    torch's own setting).
    """
    from algos.policies.checkpoint import CheckpointError
    from swarm_envs.tasks import OBSERVATION_KWARGS

    load_checkpoint = _policy_loader(path)
    if isinstance(task, str):
        loaded = load_checkpoint(path, threads=threads)
        spec = task_spec(task)  # KeyError naming an unknown id
        if spec.kind != "swarm":
            raise CheckpointError(f"checkpoint {path}: {task!r} is a {spec.kind} task, a policy needs a swarm task")
        if loaded.task_id is not None and loaded.task_id != task:
            raise CheckpointError(f"checkpoint {path} was trained on {loaded.task_id!r}, not on {task!r}")
        trained = dict(loaded.meta.get("task_kwargs") or {})
        kw = {k: trained[k] for k in OBSERVATION_KWARGS if k in trained}
        probe = make_vec(task, num_envs=1, **kw)
        try:
            loaded.check_task(probe)
        finally:
            probe.close()
        return loaded
    return load_checkpoint(path, task, threads=threads)


def evaluate_policy(
    policy: Any,
    task_id: str,
    n_agents: int | None = None,
    episodes: int = 100,
    seed: int = 0,
    *,
    steps: int | None = None,
    batch: int = 100,
    distance: bool | None = None,
    **task_kwargs: Any,
) -> dict[str, Any]:
    """Run ``episodes`` deterministic evaluation episodes of a trained swarm policy; the task's metrics.

    ``policy``: a checkpoint path (``learner.save(path)``; loaded with :func:`load_policy`, which
    checks it fits the task) or any object with ``act(obs, deterministic=True)`` for batched
    observations (a :class:`~algos.policies.checkpoint.LoadedPolicy`, a trained ``TRPO``). The
    env is ``make_vec(task_id, n_agents=n_agents, **task_kwargs)`` with the observation settings a
    checkpoint was trained with (``feature_set``, ``obs_model``, ...) unless ``task_kwargs`` name
    them; ``n_agents=None`` keeps the task's default. Episode ``k`` starts from ``reset(seed=seed +
    k)`` of a single env (copy ``k mod batch`` of a batch reset with ``seed + k - k mod batch``) —
    the starts of ``pszoo swarm-eval`` (thesis 4.4 protocols), whose core observation path gives the
    same numbers — and runs ``steps`` steps (default: the task's ``max_steps``) or until it ends.

    Returns a dict: ``task_id``, ``n_agents``, ``episodes``, ``seed``, ``steps``; ``returns``
    (per episode, the undiscounted team return) with ``mean_return`` and ``return_ci`` (95 %
    normal interval of the mean); ``lengths``. With ``distance`` (default: on rendezvous tasks,
    the metric of Fig 4.5): ``distance`` — the mean pairwise agent distance at ``t = 0..steps``
    averaged over the episodes — and ``final_distance``. On tasks that end early (pursuit, Figs
    4.8-4.9): ``capture_step`` (per episode; ``-1``: not caught within ``steps``),
    ``capture_rate`` with its Wilson 95 % interval ``capture_rate_ci``, ``p_caught`` (``P(caught
    by t)`` for ``t = 1..steps``) and ``median_capture_step`` (``None`` if none was caught). On
    multi-evader pursuit (Fig 4.10): ``caught`` per episode and ``mean_caught``. Arrays are numpy.
    Bad arguments (unknown id, a non-swarm task, non-positive counts, a policy without ``act``)
    raise naming the argument.
    """
    from algos.common.checks import positive_int
    from swarm_envs.evaluation import capture_curve, run_batch, wilson
    from swarm_envs.tasks import OBSERVATION_KWARGS

    spec = task_spec(task_id)  # KeyError naming an unknown id
    if spec.kind != "swarm":
        raise ValueError(f"evaluate_policy needs a swarm task, {task_id!r} is {spec.kind}")
    episodes, batch = positive_int("episodes", episodes), positive_int("batch", batch)
    if steps is not None:
        steps = positive_int("steps (or None)", steps)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    if isinstance(policy, (str, os.PathLike)):
        policy = load_policy(policy, task_id)
    if not callable(getattr(policy, "act", None)):
        raise TypeError(f"policy must be a checkpoint path or have act(obs, deterministic=True), got {policy!r}")
    meta = getattr(policy, "meta", None)
    trained = dict((meta.get("task_kwargs") if isinstance(meta, Mapping) else None) or {})
    kwargs = {**{k: trained[k] for k in OBSERVATION_KWARGS if k in trained}, **task_kwargs}
    if n_agents is not None:
        kwargs["n_agents"] = positive_int("n_agents (or None)", n_agents)
    E = min(batch, episodes)
    parts: list[dict[str, Any]] = []
    envs: dict[int, Any] = {}
    try:
        for start in range(0, episodes, E):
            e = min(E, episodes - start)
            if e not in envs:
                envs[e] = make_vec(task_id, num_envs=e, **kwargs)
                if hasattr(policy, "check_task"):
                    policy.check_task(envs[e])
            env = envs[e]
            task = env.task
            T = steps if steps is not None else int(task.max_steps)
            want_distance = task.task_name == "rendezvous" if distance is None else bool(distance)
            obs, _ = env.reset(seed=int(seed) + start)
            parts.append(run_batch(task, obs, lambda o: policy.act(o, deterministic=True), T,
                                   distance=want_distance, cumulative=hasattr(task, "caught")))  # fmt: skip
    finally:
        for env in envs.values():
            env.close()
    returns = np.concatenate([p["return"] for p in parts])
    half = 1.96 * float(returns.std(ddof=1)) / float(np.sqrt(episodes)) if episodes > 1 else 0.0
    out: dict[str, Any] = {
        "task_id": task_id,
        "n_agents": int(task.n_agents),
        "episodes": episodes,
        "seed": int(seed),
        "steps": T,
        "returns": returns,
        "mean_return": float(returns.mean()),
        "return_ci": (float(returns.mean()) - half, float(returns.mean()) + half),
        "lengths": np.concatenate([p["length"] for p in parts]),
    }
    if want_distance:
        out["distance"] = np.concatenate([p["dist"] for p in parts]).mean(axis=0)
        out["final_distance"] = float(out["distance"][-1])
    if task.can_terminate:
        cap = np.concatenate([p["capture"] for p in parts])
        caught = cap[cap > 0]
        out.update(capture_step=cap, capture_rate=float(caught.size / episodes),
                   capture_rate_ci=wilson(int(caught.size), episodes), p_caught=capture_curve(cap, T),
                   median_capture_step=float(np.median(caught)) if caught.size else None)  # fmt: skip
    if hasattr(task, "caught"):
        out["caught"] = np.concatenate([p["cum"][:, -1] for p in parts])
        out["mean_caught"] = float(out["caught"].mean())
    return out


# ------------------------------------------------------------------------ plug-ins
def _load_plugins() -> None:
    """Call every ``policy_search_zoo.tasks``/``.algos`` entry point once with this module."""
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    import sys

    this = sys.modules[__name__]
    for group in (TASK_ENTRY_POINT_GROUP, ALGO_ENTRY_POINT_GROUP):
        for ep in metadata.entry_points(group=group):
            dist = getattr(ep, "dist", None)
            origin = f"entry point {ep.name!r} ({ep.value}" + (f", {dist.name} {dist.version})" if dist else ")")
            try:
                with plugin_context(origin):
                    ep.load()(this)
            except Exception as exc:  # a broken plug-in must not break the built-ins (nor leave half of itself)
                import warnings

                warnings.warn(f"plug-in {origin} failed to register (rolled back): {exc!r}", stacklevel=2)


# ------------------------------------------------------------------- built-in tasks
def _builtin_tasks() -> None:
    global _BBOB_ID_FORM
    from benchmarks.bbob import suite as bbob_suite  # the task tables (no task code imported)
    from episodic_envs.tasks import TASKS as EPISODIC_TASKS
    from swarm_envs.tasks import TASKS as SWARM_TASKS

    for entry in SWARM_TASKS:
        register_task(entry.id, "swarm", entry.entry_point, dict(entry.kwargs), entry.description)
    for e in EPISODIC_TASKS:
        register_task(e.id, "episodic", e.entry_point, e.kwargs, e.description, e.max_episode_steps)
    for b in bbob_suite.task_entries():
        register_task(b.id, "bbob", b.entry_point, b.kwargs, b.description)
    _BBOB_ID_FORM = bbob_suite.ID_FORM
    register_protocol("coco", "benchmarks.bbob.protocol:run_trial")  # the BBOB track's (thesis 5.5.1.1)


# --------------------------------------------------- trial protocols (issue 28)
_PROTOCOLS: dict[str, str | Callable[..., Any]] = {}


def register_protocol(name: str, entry_point: str | Callable[..., Any], override: bool = False) -> None:
    """Register the runner trial protocol ``name`` (a trial spec's ``protocol``, e.g. ``"coco"``): the
    runner calls ``fn(spec, rows) -> stop reason`` for such a trial, ``fn`` given as ``"module:function"``
    (imported on first use) or as the function; ``rows`` takes the trial's iteration rows. Registering
    another entry point under a taken name raises ``ValueError`` unless ``override``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a trial protocol needs a non-empty name, got {name!r}")
    if name in _PROTOCOLS and _PROTOCOLS[name] != entry_point and not override:
        raise ValueError(f"trial protocol {name!r} is already registered ({_PROTOCOLS[name]!r}); pass override=True")
    _PROTOCOLS[name] = entry_point


def trial_protocol(name: str) -> Callable[..., str]:
    """The function of the trial protocol ``name``; raises ``KeyError`` naming the known protocols."""
    _load_plugins()
    try:
        entry_point = _PROTOCOLS[name]
    except KeyError:
        raise _unknown("trial protocol", name, sorted(_PROTOCOLS)) from None
    return load_entry_point(entry_point)


# -------------------------------------------------------------- built-in algorithms
def _builtin_algos() -> None:
    bb = [
        ("cma_es", "algos.cma_es:CMAES", "CMA-ES through pycma (Hansen 2016)"),
        ("xnes", "algos.xnes:XNES", "exponential natural evolution strategies (Wierstra et al. 2014)"),
        ("more", "algos.more.variants:MORE", "original MORE, dim.-reduction surrogate (Abdolmaleki et al. 2015)"),
        ("more_ls", "algos.more.variants:MORELS", "MORE with the least-squares surrogate (thesis 5.4)"),
        ("ca_more", "algos.more.variants:CAMORE", "coordinate-ascent MORE, decoupled trust regions (5.3.1)"),
        ("cas_more", "algos.more.variants:CASMORE", "CA-MORE with evolution-path step-size control (5.3.2)"),
        ("factorized_more", "algos.more.variants:FactorizedMORE", "block-diagonal MORE, one block per agent (6.1)"),
        ("bbrl_ppo", "algos.bbrl:BBRLPPO", "black-box RL with PPO clipping (Otto et al. 2022)"),
        ("bbrl_trpl", "algos.bbrl:BBRLTRPL", "black-box RL with trust-region projection layers (Otto et al. 2022)"),
    ]
    for name, ep, desc in bb:
        register_algo(name, "blackbox", ep, desc)
    # versatile solutions with Gaussian mixtures (thesis 6.2, issue 29)
    versatile = [
        ("vips", "algos.vips.vips:VIPS", "VIPS: GMM with per-component max-entropy MORE updates (6.2, Arenz et al.)"),
        ("pi_vips", "algos.vips.pi_vips:PIVIPS", "permutation-invariant VIPS over agent blocks (6.2.2, App. C.1)"),
        ("multi_cas_more", "algos.multi_start:MultiCASMORE", "K independent CAS-MORE runs sharing the budget (6.2)"),
    ]
    for name, ep, desc in versatile:
        register_algo(name, "blackbox", ep, desc)
    register_algo(
        "trpo", "learner", "algos.trpo:TRPO", "swarm TRPO with parameter sharing and mean embeddings (thesis 4.3.6)"
    )
    sb3 = [
        ("sb3_ppo", "algos.sb3_learners:SB3PPO", "Stable-Baselines3 PPO, Table B.2 preset (twins, swarm)"),
        ("sb3_sac", "algos.sb3_learners:SB3SAC", "Stable-Baselines3 SAC, Table B.2 preset"),
        ("sb3_td3", "algos.sb3_learners:SB3TD3", "Stable-Baselines3 TD3, Table B.2 preset"),
        ("sb3c_trpo", "algos.sb3_learners:SB3TRPO", "sb3-contrib TRPO (swarm: the thesis's TRPO settings)"),
    ]
    for name, ep, desc in sb3:
        register_algo(name, "learner", ep, desc)
    # torchrl's MAPPO / IPPO as a runner learner (issue 27: the MaMuJoCo comparison)
    register_algo(
        "torchrl_mappo", "learner", "algos.torchrl_mappo:TorchRLMAPPO",
        "torchrl MAPPO / IPPO (Yu et al. 2022): MultiAgentMLP actor, centralised critic",
    )  # fmt: skip


_builtin_tasks()
_builtin_algos()
_ORIGIN = "python"
_BUILTIN_NAMES = frozenset(_TASKS) | frozenset(_ALGOS)


def replaces_builtin(name: str) -> bool:
    """Whether the task id / algorithm name ``name`` is a built-in one now registered by someone else."""
    spec = _TASKS.get(name) or _ALGOS.get(name)
    return name in _BUILTIN_NAMES and spec is not None and spec.origin != "builtin"


_meta_optimizers.set_name_resolver(OptimizerFactory)

__all__ = [
    "AlgoSpec",
    "OptimizerFactory",
    "PluginError",
    "TaskSpec",
    "algo_spec",
    "evaluate_policy",
    "list_algos",
    "list_tasks",
    "load_entry_point",
    "load_policy",
    "make",
    "make_agent_vec",
    "make_learner",
    "make_optimizer",
    "make_sb3_vec",
    "make_torchrl",
    "make_vec",
    "plugin_context",
    "register_algo",
    "register_task",
    "task_spec",
]
