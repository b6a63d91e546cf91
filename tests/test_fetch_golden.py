"""Golden outputs of the eight Fetch ProMP ids: speed work on their episodes must leave every result the same.

``tests/golden/fetch_tasks.npz`` holds every array ``evaluate`` returns (returns, success flags,
final distances, the object metrics and, with ``return_trajectories``, the desired targets, actions,
gripper and object positions of every control step, goals and contexts) for seeded batches of the
registered ``pszoo/Fetch<Task>ProMP-v0`` and ``pszoo/Fetch<Task>RandomGoalProMP-v0`` ids, at a small
parameter scale (early-optimisation samples) and a large one (weights at the bound drive the arm
into the table, the box and its own links), plus the final MuJoCo state (``qpos``, ``qvel``, ``time``,
the mocap target and ``ctrl``) of each batch's last episode. They were recorded before the speed
work of issue 27 on :mod:`episodic_envs.task_space`, so this test checks that it is bitwise
neutral (the lead's Fetch experiments depend on it). Tolerance: none — integer and boolean arrays
equal, float arrays equal bit for bit (NaN where the recording has NaN: the Reach object slots)
with this project's pinned MuJoCo, NumPy and gymnasium-robotics (``constraints.txt``); a different
MuJoCo build may legitimately differ in the last bits, and then this file is regenerated on purpose:

    python tests/test_fetch_golden.py        # rewrites tests/golden/fetch_tasks.npz
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from golden_record import assert_matches_record, write_record

pytest.importorskip("gymnasium_robotics")

GOLDEN = Path(__file__).resolve().with_name("golden") / "fetch_tasks.npz"
TASKS = tuple(f"pszoo/Fetch{t}{v}ProMP-v0" for t in ("Reach", "Push", "Slide", "PickAndPlace")
              for v in ("", "RandomGoal"))  # fmt: skip
#: (parameter std, parameter seed, episode seed) of each random batch; batch ``len(BATCHES)`` is
#: :func:`contact_weights` (the gripper driven through the object) plus small noise, episode seed 13
BATCHES = ((0.5, 200, 11), (6.0, 201, 12))
K = 3
FINAL_STATE = ("qpos", "qvel", "time", "mocap_pos", "mocap_quat", "ctrl")

pytestmark = pytest.mark.mujoco


def contact_weights(env) -> np.ndarray:
    """Weights of a path from the gripper's start through the object (the goal for Reach) of the env's
    seed-0 reset to the goal (gripper open, then closed), so the batch has contacts with the object."""
    model = env.model
    model.env.reset(seed=0)
    data = model.env.data
    x0 = data.xpos[model._body].copy()
    target = data.site_xpos[model._object].copy() if model.has_object else model.env.goal.copy()
    t = np.arange(model.n_steps)[:, None]
    path = x0 + np.clip(t / 25, 0, 1) * (target - x0) + np.clip((t - 25) / 15, 0, 1) * (model.env.goal - target)
    if model.gripper:
        path = np.hstack([path, np.where(t < 25, 1.0, -1.0)])
    return model.fit_weights(path, x0)


def task_outputs(task_id: str) -> dict[str, np.ndarray]:
    """Every output array of the seeded batches of one task, keyed ``"<batch>/<name>"``."""
    import registry  # noqa: F401  (registers the pszoo ids)

    out = {}
    env = gym.make(task_id).unwrapped
    try:
        batches = [(scale * np.random.default_rng(pseed).standard_normal((K, env.param_dim)), eseed)
                   for scale, pseed, eseed in BATCHES]  # fmt: skip
        noise = 0.05 * np.random.default_rng(202).standard_normal((K, env.param_dim))
        batches.append((contact_weights(env) + noise, 13))
        for b, (raw, eseed) in enumerate(batches):
            params = np.clip(raw, -env.param_bound, env.param_bound)
            for name, value in env.evaluate(params, seeds=eseed, return_trajectories=True).items():
                out[f"{b}/{name}"] = np.asarray(value)
            data = env.model.env.data  # the MuJoCo state after the batch's last episode
            for name in FINAL_STATE:
                out[f"{b}/final_{name}"] = np.array(getattr(data, name), dtype=np.float64)
    finally:
        env.close()
    return out


@pytest.mark.parametrize("task_id", TASKS)
def test_outputs_equal_the_golden_record(task_id: str) -> None:
    assert_matches_record(GOLDEN, task_id, task_outputs(task_id))


if __name__ == "__main__":  # rewrite GOLDEN from the current code (a deliberate act: see the module docstring)
    write_record(GOLDEN, TASKS, task_outputs)
