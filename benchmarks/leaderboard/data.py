"""Runs from the results store, grouped for the leaderboard, and their curves on a common grid.

A :class:`Group` is one table of the leaderboard: the ``done`` runs of one experiment on one task
label at one budget. Within it, runs are keyed by algorithm label. Where a (task, algorithm, seed)
was run under several configs (a hyper-parameter changed), only the most recent run counts.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from benchmarks.runner.store import Store
from benchmarks.runner.tasks import is_bbob_id

#: per-iteration curves drawn in the learning-curve figures: (column, title)
CURVE_METRICS = (
    ("mean_return", "return of the mean"),
    ("sample_return", "mean return of the samples"),
    ("success_rate", "success rate of the samples"),
    ("collision_rate", "collision rate of the samples"),
)
#: task-specific extra curves, ``extra.<name>`` = a task metric the runner logged in ``extra``
EXTRA_CURVES: dict[str, tuple[tuple[str, str], ...]] = {
    # thesis Fig. 5.7, right column: how deep the end-effector ends up (the hole's bottom is at -1 m)
    "pszoo/HoleReacherProMP-v0": (("extra.mean_final_ee_y", "final end-effector height of the mean [m]"),),
}


def row_value(row: dict[str, Any], column: str) -> Any:
    """``row[column]``, or ``row["extra"][name]`` for ``column = "extra.<name>"``."""
    if column.startswith("extra."):
        return row.get("extra", {}).get(column[6:])
    return row.get(column)


@dataclass
class Group:
    """The runs of one experiment × task × budget, keyed by algorithm label."""

    experiment: str
    task: str
    task_id: str
    budget: int
    budget_unit: str
    runs: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    iterations: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    @property
    def is_bbob(self) -> bool:
        return is_bbob_id(self.task_id)

    @property
    def has_collision(self) -> bool:
        return any(r["has_collision"] for rs in self.runs.values() for r in rs)

    @property
    def slug(self) -> str:
        raw = f"{self.experiment}-{self.task}-{self.budget}"
        return "".join(c if c.isalnum() or c in "-_" else "_" for c in raw)

    def seed_counts(self) -> dict[str, int]:
        return {a: len(rs) for a, rs in self.runs.items()}

    def seeds_label(self) -> str:
        counts = sorted(set(self.seed_counts().values()))
        n = str(counts[0]) if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
        return f"{n} seed{'s' if counts != [1] else ''}"

    def label(self) -> str:
        """``budget 6400 evaluations · 5 seeds``, the tag every number of the group carries."""
        return f"budget {self.budget:,} {self.budget_unit} · {self.seeds_label()}"


def load_groups(store: Store, experiments: Sequence[str] | None = None) -> list[Group]:
    """All groups of ``done`` runs (optionally of some experiments), sorted by experiment and task."""
    latest: dict[tuple[str, str, str, int, int], dict[str, Any]] = {}
    for r in store.runs(status="done"):
        if experiments and r["experiment"] not in experiments:
            continue
        key = (r["experiment"], r["task"], r["algo"], r["budget"], r["seed"])
        if key not in latest or (r["finished_at"] or 0) > (latest[key]["finished_at"] or 0):
            latest[key] = r
    groups: dict[tuple[str, str, int], Group] = {}
    for (exp, task, algo, budget, _), r in sorted(latest.items()):
        g = groups.setdefault((exp, task, budget), Group(exp, task, r["task_id"], budget, r["budget_unit"]))
        g.runs.setdefault(algo, []).append(r)
    iters = store.iterations([r["run_id"] for r in latest.values()])
    for g in groups.values():
        g.iterations = {r["run_id"]: iters[r["run_id"]] for rs in g.runs.values() for r in rs}
    return [groups[k] for k in sorted(groups)]


def provenance(store: Store, experiments: Sequence[str] | None = None) -> dict[str, Any]:
    """Git SHAs and package versions of the ``done`` runs, plus counts of unfinished/failed runs."""
    shas: dict[str, int] = defaultdict(int)
    versions: dict[str, set[str]] = defaultdict(set)
    status: dict[str, int] = defaultdict(int)
    for r in store.runs(status=None):
        if experiments and r["experiment"] not in experiments:
            continue
        status[r["status"]] += 1
        if r["status"] != "done":
            continue
        shas[r["git_sha"] or "unknown"] += 1
        for k, v in json.loads(r["versions_json"] or "{}").items():
            versions[k].add(v)
    return {
        "git_sha": dict(shas),
        "versions": {k: sorted(v) for k, v in sorted(versions.items())},
        "status": dict(status),
    }


def curve_matrix(
    rows_per_run: Sequence[Sequence[dict[str, Any]]], column: str, n_points: int = 30
) -> tuple[np.ndarray, np.ndarray]:
    """Curves of ``column`` on a common evaluation grid: ``(grid (F,), values (runs, F))``.

    Each run's curve is a step function of its evaluations (the last logged value holds until the
    next; after the run's last iteration its final value holds, e.g. when an optimizer stopped
    early). The grid runs from the latest first logged point over the runs to the largest last one.
    Runs that never logged ``column`` are left out; no runs gives empty arrays.
    """
    series = []
    for rows in rows_per_run:
        pts = [(r["evaluations"], row_value(r, column)) for r in rows if row_value(r, column) is not None]
        if pts:
            e, v = np.array(pts, dtype=np.float64).T
            series.append((e, v))
    if not series:
        return np.zeros(0), np.zeros((0, 0))
    start = max(e[0] for e, _ in series)
    stop = max(e[-1] for e, _ in series)
    grid = np.linspace(start, stop, n_points) if stop > start else np.array([start])
    values = np.empty((len(series), grid.size))
    for i, (e, v) in enumerate(series):
        idx = np.searchsorted(e, grid, side="right") - 1
        values[i] = v[np.clip(idx, 0, len(v) - 1)]
    return grid, values
