"""Golden outputs of the MuJoCo ProMP tasks: speed work on the physics must leave every result the same.

``tests/golden/mujoco_tasks.npz`` holds every array ``evaluate`` returns (returns, success flags,
metrics and, with ``return_trajectories``, the desired and actual joint trajectories and the task's
own trajectories) for seeded batches of the registered MuJoCo ProMP ids (the default ``-v1`` /
``-v0`` tasks and the deprecated ``-v0`` variants), noisy and not, at small and large parameter
scales (large ones drive the arm into the table and the hopper off balance). They were recorded
before the collision-filter and island changes of issue 23.6 (``arm_link_contypes``, the net's
affinity, the hopper's ``mjDSBL_ISLAND``), so this test checks that those changes are bitwise
neutral. Tolerance: none — integer and boolean arrays must be equal and float arrays equal bit for
bit (NaN where the recording has NaN) with this project's pinned MuJoCo and NumPy
(``constraints.txt``); a different MuJoCo build may legitimately differ in the last bits, and then
this file is regenerated on purpose:

    python tests/test_mujoco_golden.py        # rewrites tests/golden/mujoco_tasks.npz
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from golden_record import assert_matches_record, write_record

GOLDEN = Path(__file__).resolve().with_name("golden") / "mujoco_tasks.npz"
TASKS = (
    "pszoo/TableTennisProMP-v1",
    "pszoo/TableTennisProMP-v0",
    "pszoo/BeerPongProMP-v1",
    "pszoo/BeerPongProMP-v0",
    "pszoo/HopperJumpProMP-v0",
)
#: (noisy, parameter std, parameter seed, episode seed) of each batch
BATCHES = ((True, 0.1, 100, 7), (True, 1.5, 101, 8), (False, 0.5, 102, 9))
K = 6

pytestmark = pytest.mark.mujoco


def task_outputs(task_id: str) -> dict[str, np.ndarray]:
    """Every output array of the seeded batches of one task, keyed ``"<batch>/<name>"``."""
    import registry  # noqa: F401  (registers the pszoo ids)

    out = {}
    for b, (noisy, scale, pseed, eseed) in enumerate(BATCHES):
        env = gym.make(task_id, n_threads=1, noisy=noisy, return_trajectories=True).unwrapped
        try:
            bound = np.broadcast_to(np.asarray(env.param_bound, dtype=np.float64), (env.param_dim,))
            params = np.clip(scale * np.random.default_rng(pseed).standard_normal((K, env.param_dim)), -bound, bound)
            for name, value in env.evaluate(params, seeds=eseed).items():
                out[f"{b}/{name}"] = np.asarray(value)
        finally:
            env.close()
    return out


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("task_id", TASKS)
def test_outputs_equal_the_golden_record(task_id: str) -> None:
    assert_matches_record(GOLDEN, task_id, task_outputs(task_id))


if __name__ == "__main__":  # rewrite GOLDEN from the current code (a deliberate act: see the module docstring)
    write_record(GOLDEN, TASKS, task_outputs)
