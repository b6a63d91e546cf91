"""Reward terms of thesis App. B.5.2-B.5.4 on constructed cases (pure functions and built physics)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from episodic_envs.tasks.beerpong import beerpong_reward
from episodic_envs.tasks.hopper_jump import hopper_reward_terms
from episodic_envs.tasks.table_tennis import rho, table_tennis_reward

pytestmark = pytest.mark.mujoco


def a(*x: float | bool) -> np.ndarray:
    return np.array(x)


# ----------------------------------------------------------------------------- rho
def test_rho_values() -> None:
    assert rho(np.array(0.0)) == 1.0
    assert rho(np.array(1.0)) == pytest.approx(0.5)
    assert rho(np.array(3.0)) == pytest.approx(0.25)


@given(st.floats(0, 1e6), st.floats(0, 1e6))
def test_rho_is_decreasing_and_in_unit_interval(x: float, y: float) -> None:
    rx, ry = rho(np.array(x)), rho(np.array(y))
    assert 0.0 < rx <= 1.0
    assert (rx >= ry) == (x <= y) or rx == ry
    assert rx == pytest.approx(1.0 / (1.0 + x))


# ----------------------------------------------------------------------------- table tennis
def test_table_tennis_four_conditions() -> None:
    d_br, d_bg = a(1.0, 0.0, 3.0, 1.0), a(1.0, 1.0, 0.0, 2.0)
    hit = a(False, True, True, True).astype(bool)
    on_table = a(True, False, True, True).astype(bool)
    lx = a(-1.3, 0.0, -1.0, -1.3)
    reward, cond = table_tennis_reward(d_br, d_bg, hit, on_table, lx)
    assert cond.tolist() == [1, 2, 3, 4]
    assert reward[0] == pytest.approx(0.2 * 0.5)  # not hit: only the racket term counts
    assert reward[1] == pytest.approx(0.5 * 1.0 + 0.5)  # hit, floor: 0.5 rho(0) + rho(1)
    # landed at x = -1.0 >= -1.25: 2 rho(3) + 3 rho(|-1.0 + 1.3|)
    assert reward[2] == pytest.approx(2 * 0.25 + 3 / 1.3)
    assert reward[3] == pytest.approx(5 * 0.5 + 10 * 1.3)  # landed beyond -1.25


def test_table_tennis_cond_boundary_and_jump() -> None:
    hit, on = np.array([True, True]), np.array([True, True])
    reward, cond = table_tennis_reward(a(0.0, 0.0), a(0.0, 0.0), hit, on, a(-1.25, -1.2501))
    assert cond.tolist() == [3, 4]
    assert reward[1] - reward[0] > 10.0  # the reward jumps once the ball lands past -1.25


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.37, 1.37), st.floats(0, 3), st.floats(0, 3))
def test_table_tennis_landing_beats_missing(lx: float, d_br: float, d_bg: float) -> None:
    """Landing on the table (cond. 3/4) with a hit is never worse than not hitting (cond. 1)."""
    hit, on = np.array([True, False]), np.array([True, False])
    reward, _ = table_tennis_reward(a(d_br, d_br), a(d_bg, d_bg), hit, on, a(lx, 0.0))
    assert reward[0] >= reward[1]


# ----------------------------------------------------------------------------- beerpong
def test_beerpong_four_conditions() -> None:
    d_min, d_fin = a(1.0, 1.0, 0.0, 0.0), a(3.0, 3.0, 0.0, 1.0)
    in_cup = a(False, False, True, True).astype(bool)
    first_table = a(False, True, False, True).astype(bool)
    table_any = a(True, True, False, True).astype(bool)
    reward, cond = beerpong_reward(d_min, d_fin, in_cup, first_table, table_any)
    assert cond.tolist() == [1, 2, 3, 4]
    assert reward.tolist() == pytest.approx([0.2 * 0.5 + 0.1 * 0.25, 0.5 + 0.5 * 0.25, 1 + 2 + 1, 1 + 2 * 0.5 + 3])


def test_beerpong_cup_after_other_contact_but_table_later_is_cond4() -> None:
    """In the cup with a table contact at any time counts as cond. 4 even if the first contact was a wall."""
    _, cond = beerpong_reward(a(0.0), a(0.0), a(True).astype(bool), a(False).astype(bool), a(True).astype(bool))
    assert cond.tolist() == [4]


# ----------------------------------------------------------------------------- hopper
def _hopper(**kw: object) -> dict[str, np.ndarray]:
    base = dict(h_max=1.5, h_final=1.2, d_min=0.5, d_final=1.0, healthy=True, on_box=False, vx_final=0.0)
    base.update(kw)
    return hopper_reward_terms(**{k: np.atleast_1d(np.asarray(v)) for k, v in base.items()})


def test_hopper_low_jump_terms() -> None:
    r = _hopper(h_max=1.5, d_min=0.5, d_final=2.0)
    assert r["r_height"][0] == pytest.approx(7.5)
    assert r["r_dist"][0] == -5.0  # independent of the final distance below h_max = 2
    assert r["r_min_dist"][0] == pytest.approx(-1.0)
    assert r["r_healthy"][0] == 1.0 and r["r_box"][0] == 0.0 and r["r_box_vel"][0] == 0.0
    assert r["task_reward"][0] == pytest.approx(7.5 - 5.0 - 1.0 + 1.0)


def test_hopper_high_jump_landed_on_box() -> None:
    r = _hopper(h_max=2.2, h_final=1.7, d_min=0.1, d_final=0.2, on_box=True, vx_final=0.1)
    assert r["r_height"][0] == pytest.approx(10 + 1.7)  # cond. 1: did not fall
    assert r["r_dist"][0] == pytest.approx(-1.0)
    assert r["r_box"][0] == 5.0  # on the box with h_T > 1.6
    assert r["r_box_vel"][0] == pytest.approx(-0.1)  # -min(10 * 0.01, 1)
    assert r["is_success"][0]


def test_hopper_high_jump_falling_and_box_velocity_cap() -> None:
    r = _hopper(h_max=2.5, h_final=0.5, healthy=False, on_box=True, vx_final=2.0)
    assert r["r_height"][0] == pytest.approx(5.0)  # cond. 2: 2 h_max
    assert r["r_healthy"][0] == 0.0
    assert r["r_box"][0] == 0.0  # h_T <= 1.6
    assert r["r_box_vel"][0] == -1.0  # capped
    assert not r["is_success"][0]


def test_hopper_success_needs_box_and_health_but_not_the_bonus_height() -> None:
    low = _hopper(h_max=1.9, h_final=1.5, on_box=True)
    assert low["r_box"][0] == 0.0 and low["is_success"][0]  # standing on the box, below the bonus height
    fallen = _hopper(h_max=1.9, h_final=0.6, on_box=True, healthy=False)
    assert not fallen["is_success"][0]
    missed = _hopper(h_max=1.9, h_final=1.2, on_box=False)
    assert not missed["is_success"][0]


# ----------------------------------------------------------------------------- constructed physics
def test_hopper_standing_on_the_box_is_detected() -> None:
    from episodic_envs import mujoco_core as mc
    from episodic_envs.mujoco_envs import Episodes
    from episodic_envs.tasks import hopper_jump as hj

    task = hj.HopperJumpTask(noisy=False)
    sim = mc.BatchedSim(task.build_model("pd"), n_threads=1)
    eps = task.setup(sim, [np.random.default_rng(0)] * 2)
    init = eps.init_state.copy()
    qs = sim.slices["qpos"]
    init[0, qs.start] = hj.BOX_X_NOMINAL - 0.05  # row 0 starts standing on the box, row 1 on the floor
    init[0, qs.start + 1] = 1.25 + hj.BOX_HEIGHT_NOMINAL + 0.01
    rec = sim.run(init, np.zeros((2, task.n_steps * task.frame_skip, 3)), eps.models)  # hold the pose
    out = task.task_reward(sim, rec, Episodes(init, eps.models, eps.ctx))
    sim.close()
    assert out["on_box"].tolist() == [True, False] and out["healthy"].all()
    assert out["is_success"].tolist() == [True, False]
    assert out["min_box_distance"][0] < 0.05 < out["min_box_distance"][1]
    assert out["r_box"][0] == 0.0  # standing on a 0.275 m box: h_T = 1.48 < 1.6, no bonus
    assert out["r_height"][0] == pytest.approx(5 * out["max_height"][0])


def test_beerpong_contacts_classified() -> None:
    from episodic_envs import mujoco_core as mc
    from episodic_envs.tasks import beerpong as bp

    task = bp.BeerPongTask(noisy=False)
    sim = mc.BatchedSim(task.build_model("torque"), n_threads=1)
    eps = task.setup(sim, [np.random.default_rng(0)] * 3)
    init = eps.init_state.copy()
    adr = sim.slices["qpos"].start + sim.model.jnt_qposadr[sim.model.joint("ball_free").id]
    # row 0: dropped into the cup just above its rim (settles before the release step: no table contact)
    # row 1: dropped from high onto the table (first contact after the release is the table)
    # row 2: dropped from high onto the floor beside the table
    for k, pos in enumerate([(*bp.CUP_POS, bp.TABLE_HEIGHT + 0.15), (-1.0, 0.1, 3.0), (-1.0, 1.0, 3.0)]):
        init[k, adr : adr + 3] = pos
    control = np.zeros((3, task.n_steps * task.frame_skip, sim.model.nu + 1))  # grip off (eq_active = 0)
    rec = sim.run(init, control, None, task.control_spec)
    out = task.task_reward(sim, rec, eps)
    sim.close()
    assert out["condition"].tolist() == [3, 2, 1]
    assert out["in_cup"].tolist() == [True, False, False]
    assert out["first_contact_table"].tolist() == [False, True, False]
    assert out["final_cup_distance"][0] < 0.01
    assert not out["is_success"].any()


def test_table_tennis_resting_racket_returns_ball_short() -> None:
    import gymnasium as gym

    import registry  # noqa: F401

    env = gym.make("pszoo/TableTennisProMP-v0", noisy=False, n_threads=1).unwrapped
    out = env.evaluate(np.zeros((1, env.param_dim)), seeds=0)
    env.close()
    assert out["hit"][0] and out["landed_on_table"][0]
    assert out["condition"][0] == 3 and out["landing_x"][0] > 0  # bounced back onto the robot's half
    assert out["min_ball_racket_distance"][0] < 0.1
    expected = 2 * rho(out["min_ball_racket_distance"]) + 3 * rho(np.abs(out["landing_x"] + 1.3))
    assert out["return"][0] == pytest.approx(expected[0] - out["action_cost"][0])
