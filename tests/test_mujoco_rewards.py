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


def test_hopper_on_box_but_low_is_not_success() -> None:
    r = _hopper(h_max=1.9, h_final=1.55, on_box=True)
    assert r["r_box"][0] == 0.0 and not r["is_success"][0]
