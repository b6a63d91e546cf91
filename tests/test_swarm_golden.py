"""Dynamics, reward and observations against the original code's recordings (golden/README.md §2).

Tolerances: positions/headings/velocities 1e-9 (we match to ~1e-13; the reference is float64
Euler with the same operation order), rewards 1e-12, observations 2e-6 per normalised entry (ours
are float32). Convention differences that the comparison maps explicitly:

* bearings: the reference is clockwise-positive, ours counter-clockwise -> sin columns negated;
* distances: the reference divides rendezvous distances by the world size, ours by ``comm_radius``;
* headings: the reference does not wrap the double-integrator heading; we wrap into [0, 2 pi) ->
  compared modulo 2 pi;
* rendezvous wall features: the reference reports them only within 1 unit of a wall (else 1, 0, 0)
  and divides by 1; we always report ``d_wall / 50`` -> compared where the reference reports them;
* relative velocity (double integrator): the reference uses the heading *before* the last sub-step,
  we use the heading at the end of the step -> bounded by ``dt * omega_max * v_max / 20`` per entry
  and checked tightly against the reference rule reconstructed from the recorded states;
* rendezvous action penalty: the thesis uses ``beta * ||a||``, the reference ``-1e-3 * mean(a^2)``
  -> replayed with ``action_penalty="mean_sq"``; the thesis form is tested in test_swarm_dynamics.
"""

from __future__ import annotations

import numpy as np
import pytest
from swarm_testutil import golden

from swarm_envs.tasks.pursuit import Pursuit
from swarm_envs.tasks.rendezvous import Rendezvous
from swarm_envs.world import DT

STATE_TOL = 1e-9
REWARD_TOL = 1e-12
OBS_TOL = 2e-6
WORLD = 100.0

RENDEZVOUS = [
    ("unicycle_c141", "single", 100 * np.sqrt(2)),
    ("unicycle_c40", "single", 40.0),
    ("unicycle_acc_c141", "double", 100 * np.sqrt(2)),
    ("unicycle_acc_c141_v0nonzero", "double", 100 * np.sqrt(2)),
    ("unicycle_acc_c40", "double", 40.0),
    ("unicycle_acc_c40_v0nonzero", "double", 40.0),
]
PURSUIT = [("c283_interior", 200 * np.sqrt(2)), ("c283_corner", 200 * np.sqrt(2))]
PURSUIT += [("c40_interior", 40.0), ("c40_corner", 40.0)]


def _angle_err(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.mark.parametrize("name,dynamics,comm", RENDEZVOUS)
def test_rendezvous_replay(name, dynamics, comm):
    z = golden(f"swarm_rendezvous_{name}")
    task = Rendezvous(1, 20, dynamics=dynamics, comm_radius=comm, action_penalty="mean_sq", feature_set="extended")
    task.reset(seed=0)
    vel = z["init_vel"] if dynamics == "double" else None
    task.set_state(0, z["init_state"][:, :2], z["init_state"][:, 2], vel)
    for t in range(50):
        obs, rew, term, trunc, _ = task.step(z["actions"][t][None])
        s = z["states"][t + 1]
        np.testing.assert_allclose(task.pos[0], s[:, :2], atol=STATE_TOL, rtol=0)
        assert _angle_err(task.theta[0], s[:, 2]).max() < STATE_TOL
        if dynamics == "double":
            np.testing.assert_allclose(task.vel[0], s[:, 3:5], atol=STATE_TOL, rtol=0)
        np.testing.assert_allclose(rew[0], z["reward"][t + 1], atol=REWARD_TOL, rtol=0)
        assert not term.any() and not trunc.any() and not z["done"][t + 1]
        for row, agent in enumerate(z["obs_agents"]):
            ref = z["obs"][t + 1, row]
            block, local = ref[:133].reshape(19, 7), ref[133:]
            n = int(block[:, 5].sum())
            ours = obs["neighbors"][0, agent]
            assert obs["mask"][0, agent].sum() == n
            assert np.all(obs["mask"][0, agent, :n] == 1.0)
            np.testing.assert_allclose(ours[:n, 0] * comm / WORLD, block[:n, 0], atol=OBS_TOL)
            np.testing.assert_allclose(ours[:n, 1], block[:n, 1], atol=OBS_TOL)
            np.testing.assert_allclose(-ours[:n, 2], block[:n, 2], atol=OBS_TOL)
            if dynamics == "double":
                # reference rule: heading before the last sub-step
                v, th = s[:, 3], s[:, 2] - DT * s[:, 4]
                wv = v[:, None] * np.stack([np.cos(th), np.sin(th)], axis=-1)
                nbrs = obs_nbr_indices(task, agent)[:n]
                np.testing.assert_allclose((wv[agent] - wv[nbrs]) / 20.0, block[:n, 3:5], atol=1e-9)
                bound = DT * np.pi * 10.0 / 20.0 * 1.01
                assert np.abs(ours[:n, 5:7] - block[:n, 3:5]).max() <= bound
            if local[2] < 1.0:  # within one unit of a wall
                np.testing.assert_allclose(obs["local"][0, agent, 0] * WORLD / 2, local[2], atol=1e-5)
                np.testing.assert_allclose(obs["local"][0, agent, 1:3], local[3:5], atol=OBS_TOL)


def obs_nbr_indices(task, agent):
    return task.nb.idx[0, agent][task.nb.mask[0, agent]]


@pytest.mark.parametrize("name,comm", PURSUIT)
def test_pursuit_replay(name, comm):
    z = golden(f"swarm_pursuit_{name}")
    task = Pursuit(1, 10, comm_radius=comm, obs_radius=comm / 2, feature_set="extended")
    task.reset(seed=0)
    task.set_state(0, z["init_pursuers"][:, :2], z["init_pursuers"][:, 2], evaders=z["init_evader"][None])
    np.testing.assert_allclose(task._reward(task.nb, None)[0], z["reward"][0], atol=REWARD_TOL, rtol=0)
    for t in range(50):
        obs, rew, term, trunc, _ = task.step(z["actions"][t][None])
        s = z["states"][t + 1]
        np.testing.assert_allclose(task.pos[0], s[:, :2], atol=STATE_TOL, rtol=0)
        assert _angle_err(task.theta[0], s[:, 2]).max() < STATE_TOL
        np.testing.assert_allclose(task.evaders[0, 0], z["evader"][t + 1], atol=STATE_TOL, rtol=0)
        np.testing.assert_allclose(rew[0], z["reward"][t + 1], atol=REWARD_TOL, rtol=0)
        assert bool(term[0, 0]) == bool(z["done"][t + 1])
        for row, agent in enumerate(z["obs_agents"]):
            ref = z["obs"][t + 1, row]
            block, ev = ref[:700].reshape(100, 7), ref[700:]
            n = int(block[:, 5].sum())
            ours = obs["neighbors"][0, agent]
            assert obs["mask"][0, agent].sum() == n
            sign = np.array([1.0, 1.0, -1.0, 1.0, -1.0])  # d, cos/sin my bearing, cos/sin their bearing
            np.testing.assert_allclose(ours[:n] * sign, block[:n, :5], atol=OBS_TOL)
            np.testing.assert_allclose(obs["local"][0, agent] * sign[:3], ev, atol=OBS_TOL)


def test_golden_meta_matches_settings():
    """The recorded settings are the ones the replays above assume."""
    import json

    from golden_data import require_golden

    path = require_golden() / "swarm_meta.json"
    if not path.exists():
        from system_deps import missing

        missing(f"golden file {path} not available")
    meta = json.loads(path.read_text())["cases"]
    for name, dynamics, comm in RENDEZVOUS:
        kw = meta[name]["kwargs"]
        assert kw["comm_radius"] == pytest.approx(comm) and kw["nr_agents"] == 20 and kw["torus"] is False
        assert kw["dynamics"] == ("unicycle_acc" if dynamics == "double" else "unicycle")
    for name, comm in PURSUIT:
        assert meta[name]["kwargs"]["comm_radius"] == pytest.approx(comm)
        assert meta[name]["obs_radius"] == pytest.approx(comm / 2)
