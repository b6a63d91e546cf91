"""Sanity: documented parameter vectors that solve each MuJoCo task, proving it is solvable as modelled.

The vectors were found with short pycma CMA-ES runs (first noise-free, then refined on the noisy
task) and are listed in ``episodic_envs/README_mujoco.md``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import registry  # noqa: F401

pytestmark = pytest.mark.mujoco

TABLE_TENNIS = np.array(
    [-0.349, 0.388, 0.454, -0.775, -0.507, 1.479, 0.726, -1.494, -0.169, -0.517, 0.337, -1.098, 0.413, 0.848]
)
BEERPONG = np.array([-0.06, 0.191, -0.373, 1.5, 0.089, -0.217, -0.021, -0.167, -0.095, 0.695, 0.254, -0.782])
HOPPER_JUMP = np.array([-2.331, 2.125, 0.861, 1.406, 0.743, -1.626, 2.392, -2.893, -2.328])
SOLUTIONS = {
    "pszoo/TableTennisProMP-v0": (TABLE_TENNIS, 0.4),
    "pszoo/BeerPongProMP-v0": (BEERPONG, 0.1),
    "pszoo/HopperJumpProMP-v0": (HOPPER_JUMP, 0.4),
}


@pytest.mark.parametrize("task_id", sorted(SOLUTIONS))
def test_solution_succeeds_without_noise(task_id: str) -> None:
    params, _ = SOLUTIONS[task_id]
    env = gym.make(task_id, noisy=False, n_threads=1).unwrapped
    out = env.evaluate(params[None], seeds=0)
    assert out["is_success"][0], {k: v[0] for k, v in out.items()}
    zero = env.evaluate(np.zeros((1, env.param_dim)), seeds=0)
    assert out["return"][0] > zero["return"][0] + 0.5  # the solution is clearly better than doing nothing
    env.close()


@pytest.mark.parametrize("task_id", sorted(SOLUTIONS))
def test_solution_success_rate_under_noise(task_id: str) -> None:
    params, min_rate = SOLUTIONS[task_id]
    env = gym.make(task_id, n_threads=2).unwrapped
    out = env.evaluate(np.repeat(params[None], 32, axis=0), seeds=7)
    assert out["is_success"].mean() >= min_rate
    assert not out["is_success"].all()  # the noise matters: some episodes miss
    env.close()


def test_table_tennis_solution_metrics() -> None:
    env = gym.make("pszoo/TableTennisProMP-v0", noisy=False, n_threads=1).unwrapped
    out = env.evaluate(TABLE_TENNIS[None], seeds=0)
    assert out["hit"][0] and out["landed_on_table"][0] and out["condition"][0] == 4
    assert -1.37 - 0.021 <= out["landing_x"][0] <= -1.27
    env.close()


def test_beerpong_solution_bounces_then_cup() -> None:
    env = gym.make("pszoo/BeerPongProMP-v0", noisy=False, n_threads=1).unwrapped
    out = env.evaluate(BEERPONG[None], seeds=0)
    assert out["first_contact_table"][0] and out["in_cup"][0] and out["condition"][0] == 4
    env.close()


def test_hopper_solution_lands_on_the_box() -> None:
    env = gym.make("pszoo/HopperJumpProMP-v0", noisy=False, n_threads=1).unwrapped
    out = env.evaluate(HOPPER_JUMP[None], seeds=0)
    assert out["on_box"][0] and out["healthy"][0]
    assert out["final_height"][0] > 0.6 + out["box_height"][0]  # the torso is well above the box, not lying on it
    assert out["max_height"][0] > 1.6
    env.close()


@pytest.mark.slow
def test_short_cma_es_run_finds_a_table_tennis_success() -> None:
    """From the zero (resting) ProMP, pycma finds a successful return within 80 iterations of 16."""
    cma = pytest.importorskip("cma")
    env = gym.make("pszoo/TableTennisProMP-v0", noisy=False, n_threads=2).unwrapped
    bound = float(env.param_bound[0])
    es = cma.CMAEvolutionStrategy(np.zeros(env.param_dim), 0.4, {"popsize": 16, "seed": 1, "verbose": -9,
                                                                 "bounds": [-bound, bound]})  # fmt: skip
    found = False
    for _ in range(80):
        x = np.asarray(es.ask())
        out = env.evaluate(x, seeds=0)
        es.tell(list(x), list(-out["return"]))
        if out["is_success"].any():
            found = True
            break
    env.close()
    assert found
