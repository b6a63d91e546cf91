"""The swarm core's native kernels (swarm_envs/native) against the numpy core: bit for bit.

Each kernel against the numpy expression it replaces on seeded random states (walls and torus, single
and double integrators, agents on the walls, masked moves), whole batched-env trajectories of every
chapter-3/4 task with the kernels on and off (``PSZOO_SWARM_NATIVE``), and a TRPO learning curve with
and without them. Tolerance: none — the kernels compute the same IEEE operations in the same order
(no FMA contraction, glibc's sin/cos as numpy), so every comparison is of the raw bytes.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from system_deps import require_cxx

import registry
from swarm_envs import native
from swarm_envs.dynamics import UnicycleDynamics
from swarm_envs.native import core_kernels
from swarm_envs.neighbors import compute_neighborhood
from swarm_envs.world import Geometry


@pytest.fixture(autouse=True)
def _kernels_built():
    require_cxx()
    assert core_kernels.available()


def _same(a, b) -> bool:
    """The same dtype, shape and bytes (so also the same signed zeros and NaN payloads)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and np.ascontiguousarray(a).tobytes() == b.tobytes()


def _state(rng, E, N):
    pos = rng.uniform(0.0, 100.0, (E, N, 2))
    pos[0, :4] = [[0.0, 0.0], [100.0, 50.0], [1e-3, 100.0], [50.0, 0.0]]  # on the walls and corners
    theta = rng.uniform(0.0, 2.0 * np.pi, (E, N))
    theta[0, :2] = [0.0, np.pi]
    return pos, theta


@pytest.mark.parametrize("dynamics", ["single", "double"])
@pytest.mark.parametrize("torus", [False, True])
@pytest.mark.parametrize("omega_max", [np.pi, 2.0 * np.pi])
def test_unicycle_kernel_is_the_numpy_step(dynamics, torus, omega_max):
    rng = np.random.default_rng(hash((dynamics, torus, omega_max)) % 2**32)
    E, N = 4, 9
    d = UnicycleDynamics(dynamics, omega_max=omega_max)
    d.bind(E, N, Geometry(torus=torus))
    pos, theta = _state(rng, E, N)
    vel = rng.uniform(-12.0, 12.0, (E, N, 2))
    for _ in range(200):
        a = np.clip(rng.normal(0.0, 1.5, (E, N, 2)), -1.0, 1.0)  # many at the bounds
        move = rng.uniform(size=(E, N)) < 0.85
        before = [x.copy() for x in (pos, theta, vel)]
        got = d.step(pos, theta, vel, a, move)
        want = d.step_numpy(pos, theta, vel, a, move)
        assert all(_same(g, w) for g, w in zip(got, want))
        assert all(_same(x, y) for x, y in zip(before, (pos, theta, vel)))  # inputs untouched
        pos, theta, vel = want


@pytest.mark.parametrize("torus", [False, True])
@pytest.mark.parametrize("rel", [True, False])
def test_complete_graph_kernel_is_the_numpy_neighbourhood(monkeypatch, torus, rel):
    rng = np.random.default_rng(7)
    geom = Geometry(torus=torus)
    pos, theta = _state(rng, 3, 11)
    pos[1, 1] = pos[1, 0]  # coincident agents: no direction
    alive = np.ones((3, 11), bool)
    fast = compute_neighborhood(geom, pos, theta, alive, None, with_rel_orient=rel)
    monkeypatch.setenv("PSZOO_SWARM_NATIVE", "0")
    ref = compute_neighborhood(geom, pos, theta, alive, None, with_rel_orient=rel)
    for name in ("env", "src", "dst", "dx", "dy", "dist", "cos_bearing", "sin_bearing", "count", "mask", "idx"):
        assert _same(getattr(fast, name), getattr(ref, name)), name
    if rel:
        assert _same(fast.cos_rel, ref.cos_rel) and _same(fast.sin_rel, ref.sin_rel)
    else:
        assert fast.cos_rel is None and ref.cos_rel is None
    assert fast.slot is None and ref.slot is None and fast.keep is None and ref.keep is None


def test_wall_kernel_is_the_numpy_wall_features():
    task = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=3, n_agents=12).task
    rng = np.random.default_rng(3)
    for _ in range(20):
        pos, theta = _state(rng, 3, 12)
        pos[1, :3] = [[50.0, 50.0], [30.0, 30.0], [0.0, 100.0]]  # ties between walls: the first wall
        task.pos, task.theta = pos, theta
        got, want = task._wall_columns(None), task._wall_columns_numpy(None)
        assert all(_same(g, w) for g, w in zip(got, want, strict=True))


TASKS = [
    ("pszoo/RendezvousGlobal-v0", dict(feature_set="extended")),
    ("pszoo/RendezvousGlobal-v0", dict(feature_set="basic", torus=True, dynamics="single")),
    ("pszoo/RendezvousLocal-v0", dict(feature_set="comm")),
    ("pszoo/PursuitGlobal-v0", dict(feature_set="extended")),
    ("pszoo/PursuitLocal-v0", dict()),
    ("pszoo/Edge-v0", dict(obs_model="2D", history=2)),
    ("pszoo/Link-v0", dict(obs_model="2DSP", history=2)),
]


def _trajectory(task_id, kwargs, steps=150):
    env = registry.make_vec(task_id, num_envs=3, max_steps=60, **kwargs)  # autoresets inside the run
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(steps):
        out += list(env.step(rng.normal(0.0, 1.2, env.action_space.shape))[:4])
    return out


def _flat(x) -> bytes:
    if isinstance(x, dict):
        return b"".join(k.encode() + np.ascontiguousarray(v).tobytes() for k, v in sorted(x.items()))
    return np.ascontiguousarray(x).tobytes()


@pytest.mark.parametrize(("task_id", "kwargs"), TASKS, ids=lambda v: str(v))
def test_trajectories_are_bitwise_those_of_the_numpy_core(monkeypatch, task_id, kwargs):
    fast = _trajectory(task_id, kwargs)
    monkeypatch.setenv("PSZOO_SWARM_NATIVE", "0")
    assert not core_kernels.available()
    ref = _trajectory(task_id, kwargs)
    assert len(fast) == len(ref)
    assert all(_flat(a) == _flat(b) for a, b in zip(fast, ref))


def _curve(iterations=3):
    torch.set_num_threads(1)
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=2, n_agents=8, max_steps=96,
                            feature_set="extended")  # fmt: skip
    learner = registry.make_learner("trpo", seed=3, policy="nn_mean", horizon=64, sub_agents=4)
    rows = []
    learner.learn(env, 2 * 64 * iterations, lambda info: rows.append(dict(info)))
    params = torch.cat([p.detach().reshape(-1) for p in learner.policy.parameters()])
    return rows, params


def test_trpo_learning_curve_is_bitwise_that_of_the_numpy_core(monkeypatch):
    """The env kernels change no number of a training run: the same logged rows (returns, KL, losses)
    and the same parameters after three iterations (with episode ends), bit for bit."""
    n = torch.get_num_threads()
    try:
        fast_rows, fast_params = _curve()
        monkeypatch.setenv("PSZOO_SWARM_NATIVE", "0")
        ref_rows, ref_params = _curve()
    finally:
        torch.set_num_threads(n)
    timing = {"sample_time", "update_time", "wall_time"}
    strip = [{k: v for k, v in r.items() if k not in timing} for r in (*fast_rows, *ref_rows)]
    assert len(fast_rows) == len(ref_rows) == 3 and strip[:3] == strip[3:]
    assert sum(len(r["episode_returns"]) for r in fast_rows) > 0  # episodes ended (autoreset) inside the run
    assert torch.equal(fast_params, ref_params)


def test_without_a_compiler_the_core_falls_back_to_numpy_with_a_warning(monkeypatch, tmp_path):
    monkeypatch.setattr(core_kernels, "_LIB", None)
    monkeypatch.setattr(native, "_LOADED", {})
    monkeypatch.setitem(core_kernels._STATE, "ok", None)
    monkeypatch.setenv("PSZOO_NATIVE_CACHE", str(tmp_path))
    monkeypatch.delenv("CXX", raising=False)
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    with pytest.warns(UserWarning, match=r"swarm core kernels unavailable, using numpy .*no C\+\+ compiler"):
        assert not core_kernels.available()
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=2, n_agents=4)
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(env.action_space.shape))
    assert np.isfinite(obs["neighbors"]).all()
    with pytest.raises(native.NativeBuildError, match=r"no C\+\+ compiler found on PATH"):
        native.load("swarm_core")


def test_proximity_kernel_is_the_numpy_sensor_model(monkeypatch):
    """Crowded robots (many within every segment and range), some inactive, some at the walls."""
    from swarm_envs import sensors

    rng = np.random.default_rng(5)
    size, br = 1.0, 0.02
    dirs = np.array([0.0, 0.7, -0.7, np.pi, 2.5, -2.5])
    for _ in range(20):
        pos = rng.uniform(0.0, size, (3, 12, 2))
        pos[0, :2] = [[0.0, 0.5], [size, size]]
        theta = rng.uniform(0.0, 2.0 * np.pi, (3, 12))
        alive = rng.uniform(size=(3, 12)) < 0.85
        for half_width, max_range in ((0.4, 0.1), (1.2, 0.5)):
            fast = sensors.proximity(pos, theta, alive, size, dirs, half_width, max_range, br)
            monkeypatch.setenv("PSZOO_SWARM_NATIVE", "0")
            ref = sensors.proximity(pos, theta, alive, size, dirs, half_width, max_range, br)
            monkeypatch.delenv("PSZOO_SWARM_NATIVE")
            assert _same(fast, ref)
            assert 0.0 < ref.mean() < 1.0  # neither all empty nor all saturated
