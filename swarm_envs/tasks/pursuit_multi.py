"""Pursuit of several evaders with respawn (thesis 4.4.4, App. A.5.3)."""

from __future__ import annotations

import numpy as np

from swarm_envs.core import DEFAULT_MAX_STEPS
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import FeatureBlock, unit_block
from swarm_envs.tasks._pursuit_base import EVADER_SPEED, PursuitBase
from swarm_envs.world import WORLD_SIZE

CAPTURE_RADIUS = 3.0  # d_t of App. A.5.3 (the original code used 2)


class PursuitMulti(PursuitBase):
    """Many pursuers catch several Voronoi evaders; caught evaders respawn.

    ## Description
    ``N`` unicycle pursuers on a torus and ``n_evaders`` evaders, each following the Voronoi rule of
    :mod:`swarm_envs.evader` with respect to the pursuers. An evader is caught when a pursuer is
    within ``capture_radius``; it then respawns uniformly at random.

    ## Action Space
    Per agent ``Box(-1, 1, (2,), float32)`` as in :class:`~swarm_envs.tasks.pursuit.Pursuit`.

    ## Observation Space
    Two sets (thesis 4.4.4): pursuer pairs (``basic``: ``d, phi``; ``extended``: plus ``theta``)
    and evader rows ``(d_e / d_o, cos phi_e, sin phi_e)`` (mask: evader within ``d_o``); local
    features are the wall features (walls only) and optional own velocity. With ``obs_model="set"``
    the evaders are the ``evaders``/``evader_mask`` entries; flat models embed both sets.

    ## Rewards
    Shared: the number of evaders caught in this step.

    ## Starting State
    Pursuers and evaders uniform over the torus (walls: ``[5, 95]^2``), headings uniform.

    ## Episode End
    No termination; truncated after ``max_steps`` (1024).

    ## Arguments
    ``num_envs, n_agents, n_evaders, dynamics, torus, comm_radius, obs_radius, evader_radius,
    evader_speed, capture_radius, obs_model, feature_set ("basic"|"extended"), max_steps,
    world_size, max_neighbors, neighbor_backend, own_velocity``.

    ## Example
    >>> import registry
    >>> env = registry.make("pszoo/PursuitMulti-v0")
    >>> obs, infos = env.reset(seed=0)
    """

    def __init__(
        self,
        num_envs: int = 1,
        n_agents: int = 50,
        *,
        n_evaders: int = 5,
        dynamics: str = "single",
        torus: bool = True,
        comm_radius: float | None = None,
        obs_radius: float | None = None,
        evader_radius: float | None = None,
        evader_speed: float = EVADER_SPEED,
        capture_radius: float = CAPTURE_RADIUS,
        obs_model: str = "set",
        feature_set: str = "basic",
        max_steps: int = DEFAULT_MAX_STEPS,
        world_size: float = WORLD_SIZE,
        max_neighbors: int | None = None,
        neighbor_backend: str = "auto",
        own_velocity: bool = False,
    ) -> None:
        if isinstance(n_evaders, bool) or not isinstance(n_evaders, (int, np.integer)) or n_evaders < 1:
            raise ValueError(f"n_evaders must be a positive int, got {n_evaders!r}")
        if not (isinstance(capture_radius, (int, float)) and np.isfinite(capture_radius) and capture_radius > 0):
            raise ValueError(f"capture_radius must be a positive finite number, got {capture_radius!r}")
        if feature_set == "comm":
            raise ValueError(
                "feature_set='comm' is not defined for PursuitMulti (thesis 4.4.4); use 'basic' or 'extended'"
            )
        self.n_evaders = int(n_evaders)
        self.capture_radius = float(capture_radius)
        super().__init__(
            num_envs,
            n_agents,
            dynamics=dynamics,
            torus=torus,
            comm_radius=comm_radius,
            obs_model=obs_model,
            feature_set=feature_set,
            max_steps=max_steps,
            world_size=world_size,
            max_neighbors=max_neighbors,
            neighbor_backend=neighbor_backend,
            own_velocity=own_velocity,
        )
        self._init_evaders(obs_radius, evader_radius, evader_speed)
        self.last_caught = np.zeros((self.num_envs, self.n_evaders), dtype=bool)

    def evader_block(self) -> tuple[FeatureBlock | None, int]:
        return unit_block(("d_evader", "cos_evader", "sin_evader"), (False, True, True)), self.n_evaders

    def _evader_features(self, nb: Neighborhood) -> tuple[np.ndarray, np.ndarray]:
        dist, cb, sb = self.evader_geometry()
        seen = dist <= self.obs_radius
        rows = np.stack([np.where(seen, dist / self.obs_radius, 1.0), cb, sb], axis=-1)
        rows = np.where(seen[..., None], rows, np.array([1.0, 0.0, 0.0]))
        return rows, seen

    def caught(self) -> np.ndarray:
        """``(E, n_evaders)``: an active pursuer is within ``capture_radius`` (App. A.5.3: ``[0, d_t]``)."""
        return self.evader_geometry()[0].min(axis=1) <= self.capture_radius

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        self.last_caught = self.caught()
        return self.last_caught.sum(axis=1).astype(np.float64)

    def _post_step(self, nb: Neighborhood, env_mask: np.ndarray) -> Neighborhood:
        caught = self.last_caught & env_mask[:, None]
        if caught.any():
            low, high = (0.0, self.geom.size) if self.geom.torus else (self.spawn_low, self.spawn_high)
            for e in np.flatnonzero(caught.any(axis=1)):  # only copies with a capture this step
                idx = np.flatnonzero(caught[e])
                self.evaders[e, idx] = self._rngs[e].uniform(low, high, size=(idx.size, 2))
            self._invalidate()
        return nb
