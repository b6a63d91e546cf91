"""Grid expansion: an :class:`Experiment` → one :class:`TrialSpec` per (task, algorithm, seed).

Settings are merged in this order (later wins): experiment defaults → task entry (``budget``,
``sigma0``, ``x0``, ``hyper``, ``eval``) → algorithm entry (``sigma0``, ``hyper``) → the
algorithm's ``per_task`` entry for that task. The ``config_hash`` covers every resolved setting of a
trial except its seed, so changing a hyper-parameter, budget or task kwarg makes new runs while an
unchanged trial is recognised (and skipped) on rerun. ``origin`` records who registered the task and
the algorithm (``registry``: ``"builtin"``, a plug-in, ``"python"``); it enters the hash only when a
plug-in replaced a built-in name, so such a run never passes for the genuine one.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import registry
from benchmarks.runner.experiment import ConfigAlgo, ConfigTask, Experiment


@dataclass(frozen=True)
class TrialSpec:
    """Everything a worker needs to run one trial; plain data, picklable, JSON-serialisable."""

    experiment: str
    task: str
    task_id: str
    algo: str
    algo_name: str
    kind: str
    seed: int
    budget: int
    sigma0: float | None
    x0: float | list[float] | None
    hyper: Mapping[str, Any]
    task_kwargs: Mapping[str, Any]
    eval_every: int
    eval_episodes: int
    imports: tuple[str, ...] = field(default_factory=tuple)
    origin: Mapping[str, Any] = field(default_factory=dict)
    allow_override: tuple[str, ...] = field(default_factory=tuple)
    #: the trial protocol: ``""`` = the kind's own (black-box / step-based), ``"coco"`` = the BBOB
    #: track's (restarts, pycma references, COCO observer output; :mod:`benchmarks.bbob.track`)
    protocol: str = ""

    @property
    def budget_unit(self) -> str:
        """``evaluations`` (episodes / function evaluations) for black-box, ``steps`` for learners."""
        return "evaluations" if self.kind == "blackbox" else "steps"

    def settings(self) -> dict[str, Any]:
        """The resolved settings that define the trial (everything but experiment, labels and seed)."""
        d = asdict(self)
        for k in ("experiment", "task", "algo", "seed", "imports", "origin", "allow_override"):
            d.pop(k)
        if self.origin.get("replaces_builtin"):
            d["origin"] = dict(self.origin)
        if not self.protocol:  # the default protocol leaves the hashes of all earlier runs unchanged
            d.pop("protocol")
        return d

    @property
    def config_hash(self) -> str:
        """Stable hash of :meth:`settings`."""
        return stable_hash(self.settings())

    @property
    def run_id(self) -> str:
        """Identity of the run in the store: experiment, labels, seed and config hash."""
        return stable_hash([self.experiment, self.task, self.algo, self.seed, self.config_hash])

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)


def stable_hash(obj: Any) -> str:
    """SHA-256 (first 16 hex digits) of the canonical JSON of ``obj``."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def trial_settings(exp: Experiment, task: ConfigTask, algo: ConfigAlgo) -> dict[str, Any]:
    """Resolved (seed-independent) settings of ``algo`` on ``task``."""
    per = algo.per_task.get(task.label, {})
    hyper = {**task.hyper, **algo.hyper, **per.get("hyper", {})}
    sigma0 = per.get("sigma0") or algo.sigma0 or task.sigma0
    ev = task.eval or exp.eval
    return {
        "budget": task.budget or exp.budget,
        "sigma0": sigma0,
        "x0": task.x0,
        "hyper": hyper,
        "eval_every": ev.every,
        "eval_episodes": ev.episodes,
    }


def expand(
    exp: Experiment,
    seeds: Sequence[int] | None = None,
    budget: int | None = None,
    only_tasks: Sequence[str] | None = None,
    only_algos: Sequence[str] | None = None,
) -> list[TrialSpec]:
    """All trials of ``exp`` in task → algorithm → seed order, with optional CLI overrides."""
    seeds = tuple(exp.seeds if seeds is None else seeds)
    for name, only, labels in (
        ("task", only_tasks, [t.label for t in exp.tasks]),
        ("algorithm", only_algos, [a.label for a in exp.algorithms]),
    ):
        bad = [x for x in (only or []) if x not in labels]
        if bad:
            raise ValueError(f"{exp.source}: unknown {name} label(s) {bad}; allowed: {labels}")
    out: list[TrialSpec] = []
    for t in exp.tasks:
        if only_tasks and t.label not in only_tasks:
            continue
        for a in exp.algorithms:
            if only_algos and a.label not in only_algos:
                continue
            if a.tasks is not None and t.label not in a.tasks:
                continue
            s = trial_settings(exp, t, a)
            origin: dict[str, Any] = {
                "task": registry.task_spec(t.id).origin,
                "algo": registry.algo_spec(a.algo).origin,
            }
            replaced = [name for name in (t.id, a.algo) if registry.replaces_builtin(name)]
            if replaced:
                origin["replaces_builtin"] = replaced
            base = TrialSpec(
                experiment=exp.name,
                task=t.label,
                task_id=t.id,
                algo=a.label,
                algo_name=a.algo,
                kind=a.kind,
                seed=0,
                task_kwargs=dict(t.kwargs),
                imports=tuple(exp.imports),
                origin=origin,
                allow_override=tuple(getattr(exp, "allow_override", ())),
                **s,
            )
            if budget is not None:
                base = replace(base, budget=int(budget))
            out.extend(replace(base, seed=int(seed)) for seed in seeds)
    return out
