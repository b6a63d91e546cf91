"""ProMP math and the tracking controllers."""

from __future__ import annotations

import numpy as np
import pytest
from golden_data import require_golden
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from episodic_envs.controllers import PDController, PositionController, VelocityController
from episodic_envs.promp import ProMP


@pytest.mark.parametrize("n_basis,n_zero", [(1, 0), (3, 0), (5, 1), (4, 2)])
def test_basis_normalised_and_shapes(n_basis: int, n_zero: int) -> None:
    mp = ProMP(3, n_basis, 50, 0.02, n_zero_basis=n_zero)
    assert mp.basis.shape == (50, n_basis)
    assert mp.full_basis.shape == (50, n_basis + n_zero)
    np.testing.assert_allclose(mp.full_basis.sum(axis=1), 1.0, atol=1e-12)
    if n_zero == 0:
        np.testing.assert_allclose(mp.basis.sum(axis=1), 1.0, atol=1e-12)
    pos, vel = mp.trajectory(np.ones((4, mp.param_dim)))
    assert pos.shape == vel.shape == (4, 50, 3)
    assert mp.param_dim == 3 * n_basis


def test_constant_weights_give_constant_trajectory() -> None:
    mp = ProMP(2, 4, 30, 0.01)
    pos, vel = mp.trajectory(np.full((1, 8), 0.7), start_pos=np.array([1.0, -1.0]))
    np.testing.assert_allclose(pos[0], np.array([1.7, -0.3]) + 0 * pos[0], atol=1e-12)
    np.testing.assert_allclose(vel, 0.0, atol=1e-9)


def test_layout_is_dof_major() -> None:
    mp = ProMP(3, 4, 40, 0.01)
    w = np.zeros((1, 12))
    w[0, 4:8] = [1.0, -2.0, 0.5, 3.0]  # DoF 1 only
    pos, vel = mp.trajectory(w)
    assert np.all(pos[0, :, [0, 2]] == 0) and np.all(vel[0, :, [0, 2]] == 0)
    np.testing.assert_allclose(pos[0, :, 1], mp.basis @ w[0, 4:8], atol=1e-12)


def test_zero_start_starts_exactly_at_start_pos() -> None:
    mp = ProMP(2, 3, 100, 0.01, zero_start=True)
    w = np.random.default_rng(0).normal(size=(5, 6))
    start = np.array([0.3, -0.2])
    pos, _ = mp.trajectory(w, start)
    # times start at dt (t = 0 excluded); with a delay of dt the first sample is at phase 0
    mp0 = ProMP(2, 3, 100, 0.01, zero_start=True, delay=0.01)  # phase 0 at the first sample
    pos0, _ = mp0.trajectory(w, start)
    np.testing.assert_allclose(pos0[:, 0], np.broadcast_to(start, (5, 2)), atol=1e-12)
    assert np.abs(pos[:, 0] - start).max() < 0.1 * np.abs(w).max()
    assert not np.allclose(pos[:, -1], start)
    plain, _ = ProMP(2, 3, 100, 0.01, delay=0.01).trajectory(w, start)
    assert not np.allclose(plain[:, 0], start)


def test_analytic_velocity_matches_finite_difference() -> None:
    mp = ProMP(2, 5, 400, 0.005, duration=1.5, delay=0.2)
    w = np.random.default_rng(1).normal(size=(3, 10))
    pos, vel = mp.trajectory(w)
    fd = np.gradient(pos, mp.dt, axis=1)
    inner = slice(60, 330)  # away from the phase kinks at delay and delay + duration
    np.testing.assert_allclose(vel[:, inner], fd[:, inner], atol=2e-3 * np.abs(vel).max())
    assert np.all(vel[:, : int(0.2 / 0.005) - 1] == 0)  # before the delay the phase stands still


def test_forward_difference_velocity_repeats_last_row() -> None:
    mp = ProMP(1, 3, 20, 0.1, velocity="forward_difference")
    pos, vel = mp.trajectory(np.array([[1.0, -1.0, 2.0]]))
    np.testing.assert_allclose(vel[0, :-1], np.diff(pos[0], axis=0) / 0.1)
    np.testing.assert_array_equal(vel[0, -1], vel[0, -2])


def test_matches_fancy_gym_golden_basis() -> None:
    g = np.load(require_golden() / "holereacher_promp_v0_s03.npz")
    mp = ProMP(5, 5, 200, 0.01, n_zero_basis=1, weight_scale=2.0, velocity="forward_difference")
    np.testing.assert_allclose(mp.times, g["times"], atol=1e-7)
    np.testing.assert_allclose(mp.full_basis, g["basis"], atol=1e-6)
    pos, vel = mp.trajectory(g["params"].astype(np.float32), g["init_joint_angles"])
    np.testing.assert_allclose(pos, g["des_pos"], atol=2e-6)
    np.testing.assert_allclose(vel, g["des_vel"], atol=2e-4)


@settings(max_examples=30, deadline=None)
@given(
    arrays(np.float64, (2, 6), elements=st.floats(-5, 5)),
    arrays(np.float64, (2, 6), elements=st.floats(-5, 5)),
    st.floats(-3, 3),
)
def test_trajectory_is_linear_in_weights(w1: np.ndarray, w2: np.ndarray, a: float) -> None:
    mp = ProMP(2, 3, 25, 0.04, zero_start=True)
    p1, v1 = mp.trajectory(w1)
    p2, v2 = mp.trajectory(w2)
    p, v = mp.trajectory(a * w1 + w2)
    np.testing.assert_allclose(p, a * p1 + p2, atol=1e-9)
    np.testing.assert_allclose(v, a * v1 + v2, atol=1e-8)


def test_bad_inputs_raise() -> None:
    mp = ProMP(2, 3, 10, 0.1)
    with pytest.raises(ValueError, match=r"\(K, 6\)"):
        mp.trajectory(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        mp.trajectory(np.full((1, 6), np.nan))
    with pytest.raises(ValueError, match="start_pos"):
        mp.trajectory(np.zeros((1, 6)), start_pos=np.zeros(3))
    for kwargs, word in [
        (dict(n_dof=0), "n_dof"),
        (dict(dt=-1.0), "dt"),
        (dict(basis_width=0.0), "basis_width"),
        (dict(velocity="spline"), "velocity"),
        (dict(delay=np.inf), "delay"),
    ]:
        args = dict(n_dof=2, n_basis=3, n_steps=10, dt=0.1) | kwargs
        with pytest.raises(ValueError, match=word):
            ProMP(**args)


def test_controllers() -> None:
    q, qd = np.zeros((4, 3)), np.ones((4, 3))
    q_des, qd_des = np.full((4, 3), 2.0), np.full((4, 3), 3.0)
    pd = PDController(kp=np.array([1.0, 2.0, 3.0]), kd=0.5)
    np.testing.assert_allclose(pd(q, qd, q_des, qd_des), [[3.0, 5.0, 7.0]] * 4)
    assert np.all(PDController(10.0, 0.0, limit=4.0)(q, qd, q_des, qd_des) == 4.0)
    np.testing.assert_array_equal(VelocityController(limit=2.5)(q, qd, q_des, qd_des), 2.5)
    np.testing.assert_array_equal(PositionController()(q, qd, q_des, qd_des), q_des)
    with pytest.raises(ValueError, match="kp"):
        PDController(kp=-1.0, kd=1.0)
    with pytest.raises(ValueError, match="kd"):
        PDController(kp=1.0, kd=np.nan)
    with pytest.raises(ValueError, match="limit"):
        VelocityController(limit=0.0)
