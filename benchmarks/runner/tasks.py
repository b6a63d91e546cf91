"""Black-box tasks as the runner sees them: ``dim`` and ``evaluate(params (K, D), seed) -> dict``.

Two kinds:

* episodic tasks — any registered Gymnasium id (``pszoo/...``) whose env exposes ``param_dim``
  and ``evaluate`` (the episodic-suite contract);
* BBOB functions through ``cocoex`` — ids ``bbob/f<function>-d<dim>-i<instance>``, e.g.
  ``bbob/f8-d5-i1``. The runner maximises, so the return is ``-(f(x) - f_opt)``, the negative
  precision; ``is_success`` is ``f(x) - f_opt <= 1e-8`` (the BBOB final target).
"""

from __future__ import annotations

import os
import re
import tempfile
import threading
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

BBOB_PATTERN = re.compile(r"^bbob/f(\d+)-d(\d+)-i(\d+)$")
BBOB_FINAL_TARGET = 1e-8
_CHDIR_LOCK = threading.Lock()


class Task(Protocol):
    """What the black-box protocol needs from a task."""

    id: str
    dim: int
    default_x0: np.ndarray
    default_sigma0: float
    has_collision: bool

    def evaluate(self, params: np.ndarray, seeds: int | None) -> dict[str, np.ndarray]: ...
    def close(self) -> None: ...


def is_bbob_id(task_id: str) -> bool:
    """Whether ``task_id`` names a BBOB function (``bbob/...``)."""
    return task_id.startswith("bbob/")


def parse_bbob_id(task_id: str) -> tuple[int, int, int]:
    """``bbob/f<f>-d<d>-i<i>`` → ``(f, d, i)``; raises ``ValueError`` naming the expected form."""
    m = BBOB_PATTERN.match(task_id)
    if not m:
        raise ValueError(f"bad BBOB task id {task_id!r}; expected bbob/f<function 1-24>-d<dim>-i<instance>")
    f, d, i = (int(g) for g in m.groups())
    if not 1 <= f <= 24:
        raise ValueError(f"BBOB task {task_id!r}: function must be in 1..24, got {f}")
    if d not in (2, 3, 5, 10, 20, 40):
        raise ValueError(f"BBOB task {task_id!r}: dimension must be one of 2, 3, 5, 10, 20, 40; got {d}")
    if i < 1:
        raise ValueError(f"BBOB task {task_id!r}: instance must be >= 1, got {i}")
    return f, d, i


class EpisodicTask:
    """A Gymnasium episodic env (``param_dim`` + ``evaluate``) behind the runner's task interface."""

    default_sigma0 = 1.0

    def __init__(self, task_id: str, kwargs: Mapping[str, Any] | None = None) -> None:
        import registry

        self.id = task_id
        self.env = registry.make(task_id, **dict(kwargs or {}))
        base = self.env.unwrapped
        for attr in ("param_dim", "evaluate"):
            if not hasattr(base, attr):
                raise TypeError(f"task {task_id!r} is not an episodic black-box task: its env has no {attr!r}")
        self.dim = int(base.param_dim)
        self.default_x0 = np.zeros(self.dim)
        self._collision: bool | None = None

    @property
    def has_collision(self) -> bool:
        """Whether ``evaluate`` reports a ``collision`` metric (known after the first call)."""
        return bool(self._collision)

    def evaluate(self, params: np.ndarray, seeds: int | None) -> dict[str, np.ndarray]:
        out = self.env.unwrapped.evaluate(np.asarray(params, dtype=np.float64), seeds=seeds)
        K = params.shape[0]
        if "return" not in out:
            raise KeyError(f"task {self.id!r}: evaluate() returned no 'return' (keys {sorted(out)})")
        res = {k: np.asarray(v) for k, v in out.items()}
        if res["return"].shape != (K,):
            raise ValueError(f"task {self.id!r}: evaluate() 'return' has shape {res['return'].shape}, expected ({K},)")
        self._collision = "collision" in res
        return res

    def close(self) -> None:
        self.env.close()


class BBOBTask:
    """One COCO ``bbob`` problem; return = ``-(f - f_opt)``."""

    default_sigma0 = 2.0
    has_collision = False

    def __init__(self, task_id: str, kwargs: Mapping[str, Any] | None = None) -> None:
        if kwargs:
            raise TypeError(f"BBOB task {task_id!r} takes no kwargs, got {sorted(kwargs)}")
        import cocoex

        fid, dim, inst = parse_bbob_id(task_id)
        self.id = task_id
        self.dim = dim
        suite = cocoex.Suite("bbob", "", f"function_indices:{fid} dimensions:{dim} instance_indices:{inst}")
        self.problem = suite[0]
        self._suite = suite
        self.default_x0 = np.asarray(self.problem.initial_solution, dtype=np.float64)
        self.f_opt = self._optimal_value()

    def _optimal_value(self) -> float:
        """``f(x_opt)``: cocoex writes ``x_opt`` to a file in the working directory, so do it in a temp dir."""
        with _CHDIR_LOCK, tempfile.TemporaryDirectory() as tmp:
            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                self.problem._best_parameter("print")
                x_opt = np.loadtxt("._bbob_problem_best_parameter.txt", ndmin=1)
            finally:
                os.chdir(cwd)
        return float(self.problem(x_opt))

    def evaluate(self, params: np.ndarray, seeds: int | None) -> dict[str, np.ndarray]:
        X = np.asarray(params, dtype=np.float64)
        f = np.array([self.problem(x) for x in X], dtype=np.float64)
        precision = np.maximum(f - self.f_opt, 0.0)
        return {
            "return": -precision,
            "is_success": precision <= BBOB_FINAL_TARGET,
            "length": np.ones(len(X), dtype=np.int64),
            "precision": precision,
        }

    def close(self) -> None:
        self.problem.free()


def initial_distribution(task: Any, x0: Any, sigma0: float | None) -> tuple[np.ndarray, float]:
    """The initial mean and std of a run: the config's values, else the task's defaults."""
    mean = task.default_x0 if x0 is None else np.broadcast_to(np.asarray(x0, dtype=np.float64), (task.dim,)).copy()
    return mean, (task.default_sigma0 if sigma0 is None else float(sigma0))


def make_task(task_id: str, kwargs: Mapping[str, Any] | None = None) -> EpisodicTask | BBOBTask:
    """The runner task for ``task_id`` (a ``bbob/...`` id or a registered episodic id)."""
    if is_bbob_id(task_id):
        return BBOBTask(task_id, kwargs)
    return EpisodicTask(task_id, kwargs)
