"""The motion-model seam of the swarm core: the :class:`Dynamics` protocol and the unicycles.

The core (:class:`swarm_envs.core.SwarmTask`) owns the state layout every part of the pipeline
reads — ``pos (E, N, 2)``, ``theta (E, N)``, ``vel (E, N, 2)`` = (forward speed, turn rate) and
``alive (E, N)`` — and hands it to a :class:`Dynamics` object to advance. A motion model may keep
state of its own (a physics engine's bodies); the core tells it whenever it overwrites a copy
(:meth:`Dynamics.set_state`, on reset and on :meth:`~swarm_envs.core.SwarmTask.set_state`).

:class:`UnicycleDynamics` wraps :func:`swarm_envs.world.step_unicycle` (thesis App. A.1, single
and double integrators); :mod:`swarm_envs.physics` holds the pymunk differential-drive robots of
thesis ch. 3.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from swarm_envs.native import core_kernels
from swarm_envs.world import DYNAMICS, Geometry, UnicycleParams, step_unicycle


@runtime_checkable
class Dynamics(Protocol):
    """A batched motion model.

    Attributes: ``name`` (what the task's ``dynamics`` keyword selects), ``v_max`` and
    ``omega_max`` (normalisers of ``vel`` in observations and the global state), ``body_radius``
    (drawing radius in world units).
    """

    name: str
    v_max: float
    omega_max: float
    body_radius: float

    def bind(self, num_envs: int, n_agents: int, geom: Geometry) -> None:
        """Allocate what ``num_envs`` copies of ``n_agents`` slots in ``geom`` need (called once)."""
        ...

    def set_state(self, env_index: int, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, alive: np.ndarray) -> None:
        """Copy ``env_index`` now has this state (rows ``(N, ...)``; inactive slots are zero)."""
        ...

    def step(
        self, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, actions: np.ndarray, move: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """New ``(pos, theta, vel)`` after one env step of ``actions (E, N, 2)`` in [-1, 1].

        Rows where ``move (E, N)`` is False must come back unchanged (inactive agents and copies
        outside the step's env mask).
        """
        ...


class UnicycleDynamics:
    """Unicycle kinematics of thesis App. A.1 (``"single"``: velocity commands; ``"double"``:
    damped acceleration commands), 10 Euler sub-steps of 0.01 s; walls clip, the torus wraps."""

    body_radius = 1.5

    def __init__(self, dynamics: str = "single", omega_max: float = np.pi) -> None:
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {dynamics!r}")
        self.name = dynamics
        self.params = UnicycleParams(dynamics=dynamics, omega_max=omega_max)
        self.v_max = self.params.v_max
        self.omega_max = self.params.omega_max
        self.geom = Geometry()

    def bind(self, num_envs: int, n_agents: int, geom: Geometry) -> None:
        self.geom = geom

    def set_state(self, env_index: int, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, alive: np.ndarray) -> None:
        """Unicycles keep no state outside the core's arrays."""

    def step(
        self, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, actions: np.ndarray, move: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One env step; the native kernel (:func:`swarm_envs.native.core_kernels.unicycle_step`, the same
        numbers bit for bit) where it is available, else numpy (:func:`~swarm_envs.world.step_unicycle`)."""
        if core_kernels.available():
            p, g = self.params, self.geom
            return core_kernels.unicycle_step(pos, theta, vel, actions, move, p.dynamics, p.v_max, p.omega_max, p.dt,
                                              p.substeps, p.damping, g.size, g.torus)  # fmt: skip
        return self.step_numpy(pos, theta, vel, actions, move)

    def step_numpy(
        self, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, actions: np.ndarray, move: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`step` in numpy (the reference the kernel is tested against)."""
        new_pos, new_theta, new_vel = step_unicycle(pos, theta, vel, actions, self.params, self.geom)
        m = move[..., None]
        return np.where(m, new_pos, pos), np.where(move, new_theta, theta), np.where(m, new_vel, vel)
