"""Shared test fixture: a batched swarm env moved a few random steps from its start."""

from __future__ import annotations

import numpy as np

import registry


def stepped_env(task_id: str, seed: int = 0, steps: int = 5, counts=None, **kw):
    """A batched env (3 copies) after ``steps`` random steps (non-zero velocities); ``counts`` gives
    each copy's number of active agents (None: all)."""
    env = registry.make_vec(task_id, num_envs=3, **kw)
    env.reset(seed=seed, options=None if counts is None else {"n_agents": np.array(counts)})
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        env.task.step(rng.uniform(-1, 1, env.task.action_shape))
    return env
