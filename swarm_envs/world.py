"""Batched swarm world: geometry (walls or torus) and unicycle / point dynamics.

All state is held in arrays with a leading ``(E, N)`` (env copies, agent capacity); nothing here
loops over agents or env copies. Constants follow thesis App. A.1 and the original code
(``dt = 0.01`` s, 10 sub-steps per env step, ``v_max = 10``; ``omega_max = pi`` for rendezvous
agents, ``2 pi`` for pursuers, double-integrator damping 0.01 per sub-step).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Dynamics = Literal["single", "double"]
DYNAMICS: tuple[str, ...] = ("single", "double")

WORLD_SIZE = 100.0
DT = 0.01
SUBSTEPS = 10
V_MAX = 10.0
DAMPING = 0.01


@dataclass(frozen=True)
class Geometry:
    """A square world ``[0, size]^2`` with walls (positions clipped) or a torus (wrapped)."""

    size: float = WORLD_SIZE
    torus: bool = False

    @property
    def max_distance(self) -> float:
        """Largest possible distance between two points (half the diagonal on a torus)."""
        return float(np.hypot(self.size, self.size) * (0.5 if self.torus else 1.0))

    def bound(self, pos: np.ndarray) -> np.ndarray:
        """Clip to the walls, or wrap once into ``[0, size)`` on the torus (moves are < size)."""
        L = self.size
        if not self.torus:
            return np.minimum(np.maximum(pos, 0.0), L)  # np.clip is slower on small arrays
        pos = np.where(pos < 0.0, pos + L, pos)
        return np.where(pos >= L, pos - L, pos)

    def bound_(self, pos: np.ndarray) -> np.ndarray:
        """:meth:`bound` in place (the same numbers, no temporaries); returns ``pos``."""
        L = self.size
        if not self.torus:
            np.maximum(pos, 0.0, out=pos)
            return np.minimum(pos, L, out=pos)
        np.add(pos, L, out=pos, where=pos < 0.0)
        return np.subtract(pos, L, out=pos, where=pos >= L)

    def displacement(self, diff: np.ndarray) -> np.ndarray:
        """Minimal-image displacement on the torus (identity with walls)."""
        if not self.torus:
            return diff
        return diff - self.size * np.round(diff / self.size)

    def wall_features(self, pos: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the closest wall and its CCW bearing in the agent frame (App. A.2).

        Walls are ordered x=0, y=0, x=size, y=size; their outward directions have world angles
        pi, -pi/2, 0, pi/2. Ties pick the first wall in this order.
        """
        L = self.size
        gaps = np.stack([pos[..., 0], pos[..., 1], L - pos[..., 0], L - pos[..., 1]], axis=-1)
        k = np.argmin(gaps, axis=-1)
        dist = np.take_along_axis(gaps, k[..., None], axis=-1)[..., 0]
        angle = np.array([np.pi, -0.5 * np.pi, 0.0, 0.5 * np.pi])[k]
        return dist, wrap_angle(angle - theta)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles into ``[-pi, pi)``."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class UnicycleParams:
    """Unicycle constants; ``omega_max`` is ``pi`` (rendezvous) or ``2 pi`` (pursuers)."""

    dynamics: Dynamics = "single"
    v_max: float = V_MAX
    omega_max: float = np.pi
    dt: float = DT
    substeps: int = SUBSTEPS
    damping: float = DAMPING


def step_unicycle(
    pos: np.ndarray,
    theta: np.ndarray,
    vel: np.ndarray,
    action: np.ndarray,
    params: UnicycleParams,
    geom: Geometry,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Advance unicycles by one env step (``substeps`` Euler sub-steps); returns new (pos, theta, vel).

    ``pos`` (..., 2), ``theta`` (...), ``vel`` (..., 2) = (v, omega), ``action`` (..., 2) in [-1, 1].
    Single integrator: (v, omega) = (a0 v_max, a1 omega_max). Double integrator: per sub-step
    (v, omega) <- (v, omega)(1 - damping) + dt (a0 v_max, a1 omega_max), clipped to the maxima.
    Each sub-step then moves along the old heading, turns, wraps the heading into [0, 2 pi) and
    applies the walls / torus.
    """
    cmd_v = action[..., 0] * params.v_max
    cmd_w = action[..., 1] * params.omega_max
    # x and y move together: one array (..., 2) updated in place, the same operations per element
    xy = np.array(pos, dtype=np.float64)
    trig = np.empty_like(xy)
    th = theta.copy()
    if params.dynamics == "single":
        v, w = cmd_v, cmd_w
    else:
        v, w = vel[..., 0].copy(), vel[..., 1].copy()
        keep = 1.0 - params.damping
        acc_v, acc_w = params.dt * cmd_v, params.dt * cmd_w
    two_pi = 2.0 * np.pi
    for _ in range(params.substeps):
        if params.dynamics == "double":
            v = np.minimum(np.maximum(v * keep + acc_v, -params.v_max), params.v_max)
            w = np.minimum(np.maximum(w * keep + acc_w, -params.omega_max), params.omega_max)
        step = params.dt * v
        np.cos(th, out=trig[..., 0])
        np.sin(th, out=trig[..., 1])
        trig *= step[..., None]  # = step * cos / step * sin
        xy += trig
        geom.bound_(xy)
        th = (th + params.dt * w) % two_pi
    return xy, th, np.stack([v, w], axis=-1)


def step_points(pos: np.ndarray, direction: np.ndarray, distance: float, geom: Geometry) -> np.ndarray:
    """Holonomic points (evaders): move ``distance`` along ``direction`` (unit or zero vectors)."""
    return geom.bound(pos + distance * direction)


def world_velocity(theta: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """World-frame velocity vector ``v (cos theta, sin theta)``."""
    v = vel[..., 0]
    return np.stack([v * np.cos(theta), v * np.sin(theta)], axis=-1)
