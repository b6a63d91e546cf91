"""Shared part of the pursuit tasks: evader state, Voronoi evader moves, evader geometry."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from swarm_envs.core import SwarmConfig, SwarmTask, positive_float_or_none
from swarm_envs.evader import voronoi_direction
from swarm_envs.neighbors import target_geometry
from swarm_envs.world import step_points

EVADER_SPEED = 2.0  # units per env step: twice the pursuers' v_max * 0.1 s (thesis 4.4.3)
EVADER_MAX_CONSIDERED = 10  # the evader reacts to at most its 10 nearest pursuers


@dataclass(frozen=True)
class PursuitBaseConfig(SwarmConfig):
    """Keywords shared by the pursuit tasks: the core's (torus by default) and the evaders'."""

    torus: bool = True
    obs_radius: float | None = None
    evader_radius: float | None = None
    evader_speed: float = EVADER_SPEED


class PursuitBase(SwarmTask):
    """Pursuers (unicycles, ``omega_max = 2 pi``) and ``n_evaders`` scripted Voronoi evaders."""

    task_name = "pursuit"
    omega_max = 2.0 * np.pi
    n_evaders = 1

    def _init_evaders(self, cfg: PursuitBaseConfig) -> None:
        obs_radius = positive_float_or_none("obs_radius", cfg.obs_radius)
        evader_radius = positive_float_or_none("evader_radius", cfg.evader_radius)
        evader_speed = cfg.evader_speed
        if not (isinstance(evader_speed, (int, float)) and np.isfinite(evader_speed) and evader_speed >= 0):
            raise ValueError(f"evader_speed must be a finite number >= 0, got {evader_speed!r}")
        #: d_o: pursuers observe evaders within it; None = the largest possible distance (global)
        self.obs_radius = float(obs_radius) if obs_radius is not None else self.geom.max_distance
        #: radius within which an evader reacts to pursuers. Default: d_o when given (the original code
        #: uses its d_o); global (d_o None): the original global preset's d_o = size * sqrt(2), so on the
        #: torus the evader also considers pursuer images beyond the minimal one, as the reference does
        self.evader_radius = (
            float(evader_radius)
            if evader_radius is not None
            else obs_radius
            if obs_radius is not None
            else self.geom.size * np.sqrt(2.0)
        )
        self.evader_speed = float(evader_speed)
        self.evaders = np.zeros((self.num_envs, self.n_evaders, 2))
        self._ev_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _spawn(self, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        L = self.geom.size
        low, high = (0.0, L) if self.geom.torus else (self.spawn_low, self.spawn_high)
        pos = rng.uniform(low, high, size=(n, 2))
        theta = rng.uniform(0.0, 2.0 * np.pi, size=n)
        evaders = rng.uniform(low, high, size=(self.n_evaders, 2))
        return {"pos": pos, "theta": theta, "evaders": evaders}

    def _set_extra_state(self, e: int, state: Mapping[str, np.ndarray]) -> None:
        extra = set(state) - {"pos", "theta", "vel", "evaders"}
        if extra or "evaders" not in state:
            raise ValueError(f"{type(self).__name__} state needs 'evaders' (and nothing else), got {sorted(state)}")
        ev = np.asarray(state["evaders"], dtype=np.float64)
        if ev.shape != (self.n_evaders, 2) or not np.isfinite(ev).all():
            raise ValueError(f"evaders must be finite with shape ({self.n_evaders}, 2), got {ev.shape}")
        if (ev < 0).any() or (ev > self.geom.size).any():
            raise ValueError(f"evaders must lie in [0, {self.geom.size}]^2")
        self.evaders[e] = ev

    def _pre_move(self, env_mask: np.ndarray) -> None:
        """Evaders move first, reacting to the pursuers' positions of the previous step."""
        d = voronoi_direction(
            self.evaders,
            self.pos[:, None],
            self.alive[:, None],
            obs_radius=self.evader_radius,
            world_size=self.geom.size,
            torus=self.geom.torus,
            max_considered=EVADER_MAX_CONSIDERED,
        )
        moved = step_points(self.evaders, d, self.evader_speed, self.geom)
        self.evaders = np.where(env_mask[:, None, None], moved, self.evaders)
        self._ev_cache = None

    def evader_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance, cos and sin of the CCW bearing ``(E, N, n_evaders)`` from every pursuer to every
        evader (distance ``inf`` for inactive pursuers)."""
        if self._ev_cache is None:
            dist, cos_bearing, sin_bearing, _ = target_geometry(self.geom, self.pos, self.theta, self.evaders)
            self._ev_cache = (np.where(self.alive[..., None], dist, np.inf), cos_bearing, sin_bearing)
        return self._ev_cache

    def _invalidate(self) -> None:
        self._ev_cache = None

    def _extra_state_size(self) -> int:
        return 2 * self.n_evaders

    def _extra_state(self) -> list[np.ndarray]:
        return [self.evaders.reshape(self.num_envs, -1) / self.geom.size]
