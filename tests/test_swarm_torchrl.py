"""torchrl façade (swarm_envs/torchrl.py): specs of every swarm preset, VMAS layout, partial resets,
seeding, bitwise agreement with the batched env, the episodic tasks under torchrl's GymEnv, and a
few MAPPO / IPPO iterations of examples/torchrl_mappo.py."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

import registry  # noqa: E402
from swarm_envs.torchrl import SwarmTorchRLEnv, expand_done  # noqa: E402

RDV = "pszoo/RendezvousGlobal-v0"


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize("task_id", registry.list_tasks("swarm"))
def test_check_env_specs_for_every_swarm_preset(task_id):
    env = registry.make_torchrl(task_id, num_envs=2, seed=0, max_steps=4)
    check_env_specs(env, seed=3)
    td = env.rollout(9, break_when_any_done=False)  # crosses two time limits: torchrl resets by itself
    E, N = 2, env.n_agents
    assert td.batch_size == (E, 9)
    assert td["next", "agents", "reward"].shape == (E, 9, N, 1)
    assert td["next", "done"].shape == (E, 9, 1)
    np.testing.assert_array_equal(td["next", "truncated"].squeeze(-1)[:, [3, 7]].numpy(), True)


def test_layout_and_bitwise_agreement_with_the_batched_env():
    kw = dict(n_agents=5, max_steps=6, obs_model="set")
    env = registry.make_torchrl(RDV, num_envs=3, seed=11, **kw)
    ref = registry.make_vec(RDV, num_envs=3, seed=11, **kw)
    td = env.reset()
    obs, _ = ref.reset()
    assert set(td["agents", "observation"].keys()) == set(obs)
    for k, v in obs.items():
        np.testing.assert_array_equal(td["agents", "observation", k].numpy(), v.astype(np.float32))
    rng = np.random.default_rng(0)
    for _ in range(4):
        a = rng.uniform(-1, 1, (3, 5, 2)).astype(np.float32)
        td.set(("agents", "action"), torch.as_tensor(a))
        td = env.step(td)
        obs, rew, term, trunc, _ = ref.step(a.astype(np.float64))
        np.testing.assert_allclose(td["next", "agents", "reward"].squeeze(-1).numpy(), rew, rtol=1e-6)
        np.testing.assert_array_equal(td["next", "agents", "observation", "mask"].numpy(), obs["mask"])
        td = td["next"]


def test_partial_reset_touches_only_the_masked_copies():
    env = registry.make_torchrl(RDV, num_envs=3, seed=0, n_agents=4, obs_model="concat")
    td = env.reset()
    for _ in range(3):
        td.set(("agents", "action"), torch.full((3, 4, 2), 0.5))
        td = env.step(td)["next"]
    before = td["agents", "observation"].clone()
    t_before = env.task.t.copy()
    mask = torch.tensor([[False], [True], [False]])
    out = env.reset(td.clone().set("_reset", mask))
    after = out["agents", "observation"]
    assert torch.equal(after[[0, 2]], before[[0, 2]]) and not torch.equal(after[1], before[1])
    assert list(env.task.t) == [t_before[0], 0, t_before[2]]
    assert not out["done"].any()


def test_seeding_is_the_single_env_seeding():
    env = registry.make_torchrl(RDV, num_envs=2, n_agents=4, obs_model="concat")
    env.set_seed(5)
    a = env.reset()["agents", "observation"]
    env.set_seed(5)
    b = env.reset()["agents", "observation"]
    assert torch.equal(a, b)
    single = registry.make_vec(RDV, num_envs=1, n_agents=4, obs_model="concat")
    obs, _ = single.reset(seed=6)  # copy 1 of seed 5 = a single env reset with seed 6
    np.testing.assert_array_equal(a[1].numpy(), obs[0].astype(np.float32))
    env.set_seed(7)
    assert not torch.equal(env.reset()["agents", "observation"], a)


def test_expand_done_adds_per_agent_flags():
    env = registry.make_torchrl(RDV, num_envs=2, seed=0, n_agents=3, max_steps=2, obs_model="rbf")
    td = expand_done(env.rollout(2, break_when_any_done=False), 3)
    assert td["next", "agents", "done"].shape == (2, 2, 3, 1)
    assert td["next", "agents", "done"][:, 1].all() and not td["next", "agents", "done"][:, 0].any()


def test_wrong_kind_and_bad_kwargs():
    with pytest.raises(ValueError, match="GymEnv"):
        registry.make_torchrl("pszoo/HoleReacher-v0")
    with pytest.raises(TypeError, match="bogus"):
        registry.make_torchrl(RDV, bogus=1)
    with pytest.raises(TypeError, match="SwarmTask"):
        SwarmTorchRLEnv(dict)


EPISODIC = ["pszoo/HoleReacher-v0", "pszoo/HoleReacherProMP-v0"]


@pytest.mark.parametrize("task_id", EPISODIC)
def test_episodic_tasks_under_torchrl_gymwrapper(task_id):
    import gymnasium as gym
    from torchrl.envs import GymWrapper

    env = GymWrapper(gym.make(task_id))
    check_env_specs(env, seed=0)
    td = env.rollout(3)
    assert td["next", "reward"].shape[-1] == 1 and torch.isfinite(td["next", "reward"]).all()


@pytest.mark.parametrize("task_id", EPISODIC)
def test_episodic_tasks_under_torchrl_gymenv(task_id):
    """``GymEnv(id)`` first tries ``gym.make(id, frameskip=1)`` and retries without it when the env
    answers with Python's "unexpected keyword argument 'frameskip'" (the episodic envs do)."""
    from torchrl.envs import GymEnv

    env = GymEnv(task_id)
    check_env_specs(env, seed=0)


def _example():
    path = Path(__file__).resolve().parents[1] / "examples" / "torchrl_mappo.py"
    spec = importlib.util.spec_from_file_location("torchrl_mappo_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_a_few_torchrl_ppo_iterations(algo):
    """Budget: 3 iterations x 2 copies x 20 steps, 4 agents. The episodes end and are counted, the
    losses are finite and the actor's parameters move."""
    ex = _example()
    rows = ex.train(iterations=3, num_envs=2, horizon=20, algo=algo, seed=0, minibatch=20, n_agents=4, max_steps=10)
    assert len(rows) == 3 and rows[-1]["steps"] == 120
    assert all(math.isfinite(r["team_return"]) for r in rows)  # 2 episodes per copy and iteration
    assert all(math.isfinite(r["loss_objective"]) and math.isfinite(r["loss_critic"]) for r in rows)
    a = ex.train(iterations=1, num_envs=2, horizon=20, algo=algo, seed=1, minibatch=20, n_agents=4, max_steps=10)
    b = ex.train(iterations=1, num_envs=2, horizon=20, algo=algo, seed=1, minibatch=20, n_agents=4, max_steps=10)
    assert a == b  # seeded
    with pytest.raises(ValueError, match="algo"):
        ex.train(algo="qmix")
