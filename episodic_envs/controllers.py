"""Trajectory-tracking controllers turning desired joint states into commands.

Every controller is a callable ``controller(q, qd, q_des, qd_des) -> u`` on arrays with any
leading batch dimensions (``(..., n_dof)``); gains broadcast (scalar or per joint). An optional
symmetric ``limit`` clips the command.

* :class:`PDController` — ``u = kp (q_des - q) + kd (qd_des - qd)`` (torques for PD tracking).
* :class:`VelocityController` — ``u = qd_des`` (velocity-commanded joints, e.g. fancy_gym's
  HoleReacher).
* :class:`PositionController` — ``u = q_des`` (position servos, e.g. MuJoCo position actuators).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Controller", "PDController", "PositionController", "VelocityController"]


def _gain(name: str, value: float | np.ndarray) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be a finite non-negative scalar or 1-D per-joint array, got {value!r}")
    return arr


class Controller:
    """Base class: holds the optional output ``limit`` and applies it."""

    def __init__(self, limit: float | np.ndarray | None = None) -> None:
        if limit is not None:
            limit = _gain("limit", limit)
            if np.any(limit == 0):
                raise ValueError(f"limit must be positive, got {limit!r}")
        self.limit = limit

    def _clip(self, u: np.ndarray) -> np.ndarray:
        return u if self.limit is None else np.clip(u, -self.limit, self.limit)

    def __call__(self, q: np.ndarray, qd: np.ndarray, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class PDController(Controller):
    """PD tracking: ``u = kp (q_des - q) + kd (qd_des - qd)``, optionally clipped to ``±limit``."""

    def __init__(self, kp: float | np.ndarray, kd: float | np.ndarray, limit: float | np.ndarray | None = None) -> None:
        super().__init__(limit)
        self.kp = _gain("kp", kp)
        self.kd = _gain("kd", kd)

    def __call__(self, q: np.ndarray, qd: np.ndarray, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        return self._clip(self.kp * (q_des - q) + self.kd * (qd_des - qd))


class VelocityController(Controller):
    """Velocity command: ``u = qd_des`` (clipped to ``±limit`` if given)."""

    def __call__(self, q: np.ndarray, qd: np.ndarray, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        return self._clip(np.asarray(qd_des, dtype=np.float64))


class PositionController(Controller):
    """Position command: ``u = q_des`` (clipped to ``±limit`` if given)."""

    def __call__(self, q: np.ndarray, qd: np.ndarray, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        return self._clip(np.asarray(q_des, dtype=np.float64))
