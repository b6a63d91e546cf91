"""Helpers shared by the swarm-core tests (imported explicitly; not a conftest)."""

from __future__ import annotations

import numpy as np
from golden_data import require_golden
from system_deps import missing

from swarm_envs.tasks import TASKS

#: every swarm preset of the task table
PRESETS = tuple(t.id for t in TASKS)


def golden(name: str) -> dict[str, np.ndarray]:
    """Load ``golden/<name>.npz`` (skips the test when it is absent; fails under CI)."""
    path = require_golden() / f"{name}.npz"
    if not path.exists():
        missing(f"golden file {path} not available")
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def random_actions(task, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, task.action_shape)


def obs_equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


def obs_index(obs, idx):
    """``obs[idx]`` for array or dict observations."""
    if isinstance(obs, dict):
        return {k: v[idx] for k, v in obs.items()}
    return obs[idx]
