"""The COCO ``bbob`` suite as tasks: one table, one task class, one set of targets (thesis 5.5.1).

:data:`FUNCTIONS` is the table of the 24 noiseless functions. ``registry`` registers one task
``bbob/f<function>-d<dim>-i<instance>`` (kind ``"bbob"``) for every function, dimension of
:data:`DIMENSIONS` and instance of :data:`INSTANCES` (:func:`task_entries`); ``registry.make(id)``
builds a :class:`BBOBTask`, the runner's black-box task. Importing this module imports no COCO code
(``cocoex`` is imported when a task is made) and nothing of the project.

The runner maximises, so a task's return is ``-(f(x) - f_opt)``, the negative precision;
``is_success`` is ``f(x) - f_opt <= 1e-8`` (:data:`FINAL_TARGET`). :data:`TARGETS` are COCO's 51
precision targets ``10**(2 - 0.2 k)``, ``k = 0..50``; :class:`TargetTracker` records when each was
first reached, evaluation by evaluation.

>>> task_id(8, 5, 1)
'bbob/f8-d5-i1'
>>> parse_id("bbob/f8-d5-i1")
(8, 5, 1)
>>> len(TARGETS), float(TARGETS[0]), float(TARGETS[-1])
(51, 100.0, 1e-08)
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

#: the 24 noiseless functions of Hansen et al. (2009), "Real-parameter black-box optimization
#: benchmarking 2009: noiseless functions definitions"
FUNCTIONS: dict[int, str] = {
    1: "sphere",
    2: "separable ellipsoid",
    3: "Rastrigin",
    4: "Büche-Rastrigin",
    5: "linear slope",
    6: "attractive sector",
    7: "step ellipsoid",
    8: "Rosenbrock",
    9: "rotated Rosenbrock",
    10: "ellipsoid",
    11: "discus",
    12: "bent cigar",
    13: "sharp ridge",
    14: "different powers",
    15: "rotated Rastrigin",
    16: "Weierstrass",
    17: "Schaffers F7",
    18: "Schaffers F7, moderately ill-conditioned",
    19: "composite Griewank-Rosenbrock F8F2",
    20: "Schwefel x sin(x)",
    21: "Gallagher's Gaussian 101-me peaks",
    22: "Gallagher's Gaussian 21-hi peaks",
    23: "Katsuura",
    24: "Lunacek bi-Rastrigin",
}
DIMENSIONS: tuple[int, ...] = (2, 3, 5, 10, 20, 40)
INSTANCES: tuple[int, ...] = tuple(range(1, 16))
#: COCO's precision targets f - f_opt: 10**(2 - 0.2 k), k = 0..50 (1e2 ... 1e-8)
TARGETS: np.ndarray = 10.0 ** (2.0 - 0.2 * np.arange(51))
FINAL_TARGET = 1e-8
ENTRY_POINT = "benchmarks.bbob.suite:BBOBTask"
PREFIX = "bbob/"
#: how the ids read, for messages
ID_FORM = "bbob/f<function 1-24>-d<dim 2|3|5|10|20|40>-i<instance 1-15>"

_ID_PATTERN = re.compile(r"^bbob/f(\d+)-d(\d+)-i(\d+)$")
_BEST_PARAMETER_FILE = "._bbob_problem_best_parameter.txt"  # written by cocoex into the working directory
_CHDIR_LOCK = threading.Lock()


@dataclass(frozen=True)
class TaskEntry:
    """One registered BBOB problem: id, entry point, constructor arguments, one-line description."""

    id: str
    entry_point: str
    kwargs: dict[str, int]
    description: str


def task_id(function: int, dim: int, instance: int) -> str:
    """The task id of a problem, ``bbob/f<function>-d<dim>-i<instance>``."""
    return f"{PREFIX}f{int(function)}-d{int(dim)}-i{int(instance)}"


def is_bbob_id(task_id: str) -> bool:
    """Whether ``task_id`` is in the BBOB namespace (``bbob/...``), registered or not."""
    return task_id.startswith(PREFIX)


def parse_id(task_id: str) -> tuple[int, int, int]:
    """``bbob/f<f>-d<d>-i<i>`` → ``(f, d, i)``; raises ``ValueError`` naming the expected form."""
    m = _ID_PATTERN.match(task_id)
    if not m:
        raise ValueError(f"bad BBOB task id {task_id!r}; expected {ID_FORM}")
    f, d, i = (int(g) for g in m.groups())
    if f not in FUNCTIONS:
        raise ValueError(f"BBOB task {task_id!r}: function must be in 1..24, got {f}")
    if d not in DIMENSIONS:
        raise ValueError(f"BBOB task {task_id!r}: dimension must be one of 2, 3, 5, 10, 20, 40; got {d}")
    if i not in INSTANCES:
        raise ValueError(f"BBOB task {task_id!r}: instance must be in 1..15 (COCO's bbob instances), got {i}")
    return f, d, i


def task_entries() -> Iterator[TaskEntry]:
    """One :class:`TaskEntry` per function × dimension × instance, for the registry."""
    for f, name in FUNCTIONS.items():
        for d in DIMENSIONS:
            for i in INSTANCES:
                kwargs = {"function": f, "dim": d, "instance": i}
                yield TaskEntry(task_id(f, d, i), ENTRY_POINT, kwargs, f"COCO bbob f{f} ({name}), {d}-D, instance {i}")


def problem_suite(function: int, dim: int, instance: int) -> tuple[Any, Any]:
    """``(suite, problem)``: a fresh, unobserved ``cocoex`` problem and the suite that owns it — keep
    the suite referenced while the problem is used (a problem outliving its suite is freed memory)."""
    import cocoex

    suite = cocoex.Suite("bbob", "", f"function_indices:{function} dimensions:{dim} instance_indices:{instance}")
    return suite, suite.get_problem_by_function_dimension_instance(function, dim, instance)


@contextlib.contextmanager
def open_problem(function: int, dim: int, instance: int) -> Iterator[Any]:
    """A fresh, unobserved ``cocoex`` problem for the ``with`` block, freed at its end."""
    suite, p = problem_suite(function, dim, instance)
    try:
        yield p
    finally:
        p.free()
        del suite


def optimal_value(function: int, dim: int, instance: int) -> float:
    """``f_opt`` of a problem, from an unobserved copy: cocoex writes ``x_opt`` to a file in the
    working directory, so that happens in a temporary one."""
    with open_problem(function, dim, instance) as p:
        with _CHDIR_LOCK, tempfile.TemporaryDirectory() as tmp:
            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                p._best_parameter("print")
                x_opt = np.loadtxt(_BEST_PARAMETER_FILE, ndmin=1)
            finally:
                os.chdir(cwd)
        return float(p(x_opt))


class TargetTracker:
    """Counts evaluations and records when each precision target of :data:`TARGETS` was first reached.

    >>> t = TargetTracker(f_opt=1.0, budget=3, final_target=1e-8)
    >>> for f in (101.5, 2.0, 1.0):
    ...     t.add(f)
    >>> t.hit[:2], t.done, t.evals
    ([2, 2], True, 3)
    """

    def __init__(self, f_opt: float, budget: int, final_target: float = FINAL_TARGET) -> None:
        self.f_opt, self.budget, self.final_target = f_opt, int(budget), final_target
        self.evals = 0
        self.best = math.inf
        self.hit: list[float] = [math.inf] * len(TARGETS)
        self._next = 0

    def add(self, fvalue: float) -> None:
        """Count one evaluation with value ``fvalue``."""
        self.evals += 1
        prec = fvalue - self.f_opt
        if prec < self.best:
            self.best = prec
            while self._next < len(TARGETS) and prec <= TARGETS[self._next] * (1 + 1e-12):
                self.hit[self._next] = self.evals
                self._next += 1

    @property
    def done(self) -> bool:
        """Whether the budget is used up or the final target reached."""
        return self.evals >= self.budget or self.best <= self.final_target


class BBOBTask:
    """One COCO ``bbob`` problem as a runner task; return = ``-(f - f_opt)``.

    ``targets`` tells the black-box protocol to track first hits of :data:`TARGETS` per evaluation
    (``precision`` in ``evaluate``'s output is the per-sample ``f - f_opt``)."""

    default_sigma0 = 2.0
    has_collision = False
    targets = TARGETS

    def __init__(self, *, function: int, dim: int, instance: int) -> None:
        self.function, self.dim, self.instance = int(function), int(dim), int(instance)
        self.id = task_id(function, dim, instance)
        parse_id(self.id)
        self._suite, self.problem = problem_suite(self.function, self.dim, self.instance)
        self.default_x0 = np.asarray(self.problem.initial_solution, dtype=np.float64)
        self.f_opt = optimal_value(self.function, self.dim, self.instance)

    def evaluate(self, params: np.ndarray, seeds: int | None) -> dict[str, np.ndarray]:
        """Evaluate the rows of ``params (K, dim)``; ``seeds`` is ignored (the functions are noiseless)."""
        X = np.asarray(params, dtype=np.float64)
        f = np.array([self.problem(x) for x in X], dtype=np.float64)
        precision = np.maximum(f - self.f_opt, 0.0)
        return {
            "return": -precision,
            "is_success": precision <= FINAL_TARGET,
            "length": np.ones(len(X), dtype=np.int64),
            "precision": precision,
        }

    def close(self) -> None:
        self.problem.free()
