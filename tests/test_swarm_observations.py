"""Observation models and feature sets (thesis 4.4.2-4.4.4, App. A.2, A.3, A.6)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from swarm_envs.observations import OBS_MODELS
from swarm_envs.tasks.pursuit import Pursuit
from swarm_envs.tasks.pursuit_multi import PursuitMulti
from swarm_envs.tasks.rendezvous import Rendezvous

CONFIGS = [
    (Rendezvous, dict(dynamics="double")),
    (Rendezvous, dict(dynamics="single", comm_radius=40.0)),
    (Rendezvous, dict(dynamics="double", torus=True, own_velocity=True)),
    (Pursuit, dict()),
    (Pursuit, dict(n_agents=12, comm_radius=40.0, obs_radius=20.0)),
    (Pursuit, dict(torus=False, dynamics="double")),
    (PursuitMulti, dict(n_agents=15)),
]


def _agent_obs(obs, e, i):
    return {k: v[e, i] for k, v in obs.items()} if isinstance(obs, dict) else obs[e, i]


@pytest.mark.parametrize("obs_model", OBS_MODELS)
@pytest.mark.parametrize("cls,kw", CONFIGS)
def test_spaces_are_finite_float32_and_contain_obs(cls, kw, obs_model):
    sets = ("basic", "extended") if cls is PursuitMulti else ("basic", "extended", "comm")
    rng = np.random.default_rng(0)
    for fs in sets:
        task = cls(3, obs_model=obs_model, feature_set=fs, **kw)
        space = task.observation_space
        subspaces = space.spaces.values() if hasattr(space, "spaces") else [space]
        for sp in subspaces:
            assert sp.dtype == np.float32 and np.isfinite(sp.low).all() and np.isfinite(sp.high).all()
        obs, _ = task.reset(seed=1, options={"n_agents": [task.n_agents, 3, 5]})
        for _ in range(3):
            for e in range(3):
                for i in range(task.n_agents):
                    assert space.contains(_agent_obs(obs, e, i)), (fs, e, i)
            obs, *_ = task.step(rng.uniform(-1, 1, task.action_shape))


def test_feature_sets_follow_the_thesis():
    names = lambda t: (t.obs_model.pair.names, t.obs_model.local.names)  # noqa: E731
    wall = ("d_wall", "cos_wall", "sin_wall")
    basic = ("d", "cos_bearing", "sin_bearing")
    ext = basic + ("cos_rel_orient", "sin_rel_orient")
    assert names(Rendezvous(feature_set="basic")) == (basic, wall)
    assert names(Rendezvous(dynamics="double", feature_set="extended")) == (ext + ("rel_vel_x", "rel_vel_y"), wall)
    assert names(Rendezvous(dynamics="single", feature_set="extended")) == (ext, wall)
    assert names(Rendezvous(dynamics="single", feature_set="comm")) == (ext + ("n_neighbors",), wall + ("n_neighbors",))
    ev = ("d_evader", "cos_evader", "sin_evader")
    assert names(Pursuit(feature_set="extended")) == (ext, ev)
    assert names(Pursuit(feature_set="comm", comm_radius=40.0)) == (
        ext + ("path_to_evader",),
        ev + ("path_to_evader",),
    )
    multi = PursuitMulti(feature_set="extended")
    assert names(multi) == (ext, ()) and multi.obs_model.evaders.names == ev


def _two_agent(obs_model, pos, theta, **kw):
    task = Rendezvous(1, len(pos), dynamics="single", obs_model=obs_model, **kw)
    task.reset(seed=0)
    task.set_state(0, pos, theta)
    return task, task.observe()


def test_hist2d_bins_and_normalisation():
    # agent 0 at the centre facing +x; agent 1 at distance 0.3 d_norm straight ahead; agent 2 behind-left
    dn = 100 * np.sqrt(2)
    pos = [[50.0, 50.0], [50.0 + 0.3 * dn, 50.0], [40.0, 55.0]]
    task, obs = _two_agent("hist2d", pos, [0.0, 1.0, 2.0])
    h = obs[0, 0, :64].reshape(8, 8)
    assert h.sum() == pytest.approx(1.0) and h[2, 4] == pytest.approx(0.5)  # d bin 2, bearing bin [0, pi/4)
    d2 = np.hypot(10, 5) / dn
    b2 = np.arctan2(5, -10)
    assert h[int(d2 * 8), int((b2 + np.pi) / (2 * np.pi) * 8)] == pytest.approx(0.5)
    _, st = _two_agent("set", pos, [0.0, 1.0, 2.0])  # the local part is the set model's local features
    assert obs.shape[-1] == 64 + st["local"].shape[-1] and np.ptp(st["local"][0], axis=0).max() > 0.1
    np.testing.assert_array_equal(obs[0, :, 64:], st["local"][0])
    iso = Rendezvous(1, 3, dynamics="single", obs_model="hist2d", comm_radius=5.0)
    iso.reset(seed=0)
    iso.set_state(0, [[10.0, 10.0], [50.0, 50.0], [90.0, 90.0]], [0.0, 0.0, 0.0])
    assert not iso.observe()[0, :, :64].any()  # nobody in range: all-zero histogram


def test_rbf_peaks_at_its_centre():
    dn = 100 * np.sqrt(2)
    d = 3 / 7  # the 4th distance centre
    b = -np.pi + 2 * np.pi / 8 * 5.5  # the 6th bearing centre
    pos = [[20.0, 20.0], [20.0 + d * dn * np.cos(b), 20.0 + d * dn * np.sin(b)]]
    _, obs = _two_agent("rbf", pos, [0.0, 0.0])
    act = obs[0, 0, :64].reshape(8, 8)
    assert act[3, 5] == pytest.approx(1.0, abs=1e-6) and np.argmax(act) == 3 * 8 + 5
    assert act[3, 4] == pytest.approx(np.exp(-0.5), rel=1e-5)  # one bearing width away


def test_moments_match_scipy():
    rng = np.random.default_rng(5)
    task = Rendezvous(1, 9, dynamics="single", obs_model="moments", feature_set="extended")
    task.reset(seed=0)
    task.set_state(0, rng.uniform(5, 95, (9, 2)), rng.uniform(0, 6, 9))
    mom = task.observe()[0, 0]
    setobs = Rendezvous(1, 9, dynamics="single", feature_set="extended")
    setobs.reset(seed=0)
    setobs.set_state(0, task.pos[0], task.theta[0])
    rows = setobs.observe()["neighbors"][0, 0].astype(np.float64)
    F = rows.shape[1]
    np.testing.assert_allclose(mom[:F], rows.mean(0), atol=1e-6)
    np.testing.assert_allclose(mom[F : 2 * F], rows.std(0), atol=1e-6)
    np.testing.assert_allclose(mom[2 * F : 3 * F], stats.skew(rows, axis=0), atol=1e-4)
    np.testing.assert_allclose(mom[3 * F : 4 * F], stats.kurtosis(rows, axis=0), atol=1e-4)


def test_concat_is_sorted_by_distance_and_set_by_index():
    rng = np.random.default_rng(2)
    pos, theta = rng.uniform(5, 95, (6, 2)), rng.uniform(0, 6, 6)
    _, cat = _two_agent("concat", pos, theta, comm_radius=50.0)
    _, st = _two_agent("set", pos, theta, comm_radius=50.0)
    k, f = 5, 3
    rows, mask = cat[0, 0, : k * f].reshape(k, f), cat[0, 0, k * f : k * f + k]
    n = int(st["mask"][0, 0].sum())
    assert mask.tolist() == [1.0] * n + [0.0] * (k - n)
    assert np.all(np.diff(rows[:n, 0]) >= 0)
    valid = st["neighbors"][0, 0][:n]
    np.testing.assert_array_equal(np.sort(valid[:, 0]), rows[:n, 0])


def test_rendezvous_comm_sizes_and_pursuit_paths():
    pos = [[10.0, 10.0], [30.0, 10.0], [60.0, 10.0], [90.0, 90.0]]
    task, obs = _two_agent("set", pos, [0.0] * 4, comm_radius=35.0, feature_set="comm")
    # graph: 0-1, 1-2; agent 3 isolated. |N| = 1, 2, 1, 0 normalised by n - 1 = 3
    np.testing.assert_allclose(obs["local"][0, :, -1], [1 / 3, 2 / 3, 1 / 3, 0.0], atol=1e-7)
    np.testing.assert_allclose(obs["neighbors"][0, 1, :2, -1], [1 / 3, 1 / 3], atol=1e-7)
    p = Pursuit(1, 4, comm_radius=35.0, obs_radius=15.0, feature_set="comm", torus=False)
    p.reset(seed=0)
    p.set_state(0, pos, [0.0] * 4, evaders=[[10.0, 20.0]])
    local = p.observe()["local"][0]
    cap = 5 * 35.0
    # agent 0 sees the evader (10 away); 1 reaches it via 0 (20 + 10); 2 via 1, 0 (30 + 20 + 10); 3: none
    np.testing.assert_allclose(local[:, -1], [10 / cap, 30 / cap, 60 / cap, 1.0], atol=1e-6)
    np.testing.assert_allclose(local[0, 3:6], [10 / 15, 0.0, 1.0], atol=1e-6)  # evader at +90 deg (CCW)
    np.testing.assert_allclose(local[1, 3:6], [1.0, 0.0, 0.0])  # not observed


def test_multi_evader_set():
    task = PursuitMulti(1, 3, n_evaders=2, obs_radius=30.0)
    task.reset(seed=0)
    task.set_state(0, [[10.0, 10.0], [50.0, 50.0], [90.0, 90.0]], [0.0] * 3, evaders=[[20.0, 10.0], [50.0, 10.0]])
    obs = task.observe()
    np.testing.assert_array_equal(obs["evader_mask"][0], [[1, 0], [0, 0], [0, 0]])
    np.testing.assert_allclose(obs["evaders"][0, 0, 0], [10 / 30, 1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(obs["evaders"][0, 1, 0], [1.0, 0.0, 0.0])
