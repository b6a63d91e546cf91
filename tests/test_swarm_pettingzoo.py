"""The PettingZoo test battery for every registered swarm preset (short episodes to stay fast)."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)
from pettingzoo.utils.conversions import parallel_to_aec
from swarm_testutil import PRESETS

import registry
from swarm_envs.zoo import MODULES, env_fns

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


@pytest.fixture(params=PRESETS)
def task_id(request):
    return request.param


# the ``set`` model's Dict observations trigger PettingZoo's advisory "should be Box" warnings
@pytest.mark.filterwarnings("ignore:Observation is not a NumPy array")
@pytest.mark.filterwarnings("ignore:Observation space for each agent probably")
def test_api(task_id):
    env, penv = env_fns(task_id)
    api_test(parallel_to_aec(registry.make(task_id, seed=0, max_cycles=40)), num_cycles=15)
    api_test(env(seed=1, max_cycles=40), num_cycles=15)
    parallel_api_test(penv(seed=0, max_cycles=40), num_cycles=15)


@pytest.mark.filterwarnings("error::UserWarning")
@pytest.mark.parametrize("obs_model", ["hist2d", "rbf", "concat", "moments"])
def test_api_flat_models_without_warnings(obs_model):
    env, _ = env_fns("pszoo/PursuitLocal-v0")
    api_test(env(seed=2, max_cycles=20, obs_model=obs_model), num_cycles=8)


def test_seed(task_id):
    env, penv = env_fns(task_id)
    seed_test(lambda: env(max_cycles=25), num_cycles=10)
    parallel_seed_test(lambda: penv(max_cycles=25), num_cycles=10)


def test_render(task_id):
    env, _ = env_fns(task_id)
    render_test(lambda render_mode=None: env(render_mode=render_mode, seed=0))


def test_max_cycles(task_id):
    env, penv = env_fns(task_id)
    mod = SimpleNamespace(
        env=lambda max_cycles: env(max_cycles=max_cycles, seed=3),
        parallel_env=lambda max_cycles: penv(max_cycles=max_cycles, seed=3),
    )
    max_cycles_test(mod)


def test_state(task_id):
    env, penv = env_fns(task_id)
    state_test(env(seed=0), penv(seed=0), num_cycles=8)
    p = penv(seed=0)
    p.reset()
    assert p.state_space.contains(p.state())


def test_zoo_modules_are_importable():
    import importlib

    for task_id, mod in MODULES.items():
        m = importlib.import_module(f"swarm_envs.zoo.{mod}")
        p = m.parallel_env(seed=0, max_cycles=3)
        obs, _ = p.reset()
        assert set(obs) == set(p.agents) and p.metadata["name"]
        assert registry.task_spec(task_id).kind == "swarm"


def test_same_seed_same_episode_differs_across_seeds():
    def rollout(seed):
        p = registry.make("pszoo/PursuitGlobal-v0", max_cycles=30, obs_model="rbf")
        obs, _ = p.reset(seed=seed)
        rng = np.random.default_rng(0)
        traj = [np.stack([obs[a] for a in p.agents])]
        while p.agents:
            obs, *_ = p.step({a: rng.uniform(-1, 1, 2) for a in p.agents})
            if obs:
                traj.append(np.stack(list(obs.values())))
        return np.concatenate(traj)

    a, b, c = rollout(5), rollout(5), rollout(6)
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_zoo_modules_come_from_the_task_table_without_the_registry():
    import subprocess
    import sys

    code = (
        "import sys, swarm_envs.zoo as z, swarm_envs.tasks as t\n"
        "import swarm_envs.zoo.pursuit_global_v0 as m\n"
        "assert 'registry' not in sys.modules and 'benchmarks' not in sys.modules\n"
        "assert sorted(z.MODULES) == sorted(e.id for e in t.TASKS)\n"
        "assert m.TASK_ID == 'pszoo/PursuitGlobal-v0'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert set(MODULES) == set(PRESETS) == set(registry.list_tasks("swarm"))
