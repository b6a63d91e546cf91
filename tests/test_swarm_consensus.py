"""The consensus baseline (thesis 4.4.2, App. A.4) rendezvouses the swarm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import pdist

import registry
from algos.baselines import ConsensusController


def _mean_pairwise(task):
    return np.array([pdist(task.pos[e, task.alive[e]]).mean() for e in range(task.num_envs)])


@pytest.mark.parametrize("seed", [0, 123])
def test_consensus_reduces_mean_distance_by_90_percent_in_300_steps(seed):
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=8, seed=seed)
    env.reset()
    ctrl = ConsensusController()
    d0 = _mean_pairwise(env.task)
    for _ in range(300):
        env.step(ctrl.act(env.task))
    assert np.all(_mean_pairwise(env.task) <= 0.1 * d0)


def test_random_actions_do_not_rendezvous():
    """Sanity check that the criterion above is not trivially met."""
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=4, seed=0)
    env.reset()
    d0 = _mean_pairwise(env.task)
    rng = np.random.default_rng(0)
    for _ in range(300):
        env.step(rng.uniform(-1, 1, env.action_space.shape))
    assert np.all(_mean_pairwise(env.task) > 0.5 * d0)


def test_consensus_single_integrator_and_dead_agents():
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=2, seed=1, dynamics="single")
    env.reset(options={"n_agents": 9})
    ctrl = ConsensusController()
    d0 = _mean_pairwise(env.task)
    for _ in range(150):
        a = ctrl.act(env.task)
        assert not a[:, 9:].any() and np.all(np.abs(a) <= 1)
        env.step(a)
    assert np.all(_mean_pairwise(env.task) <= 0.1 * d0)
