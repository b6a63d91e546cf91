"""Pursuit of several evaders with respawn (thesis 4.4.4, App. A.5.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_envs.core import positive_float, positive_int
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import Feature
from swarm_envs.tasks._pursuit_base import PursuitBase, PursuitBaseConfig

CAPTURE_RADIUS = 3.0  # d_t of App. A.5.3; the original code used 2 (README: deviations)


@dataclass(frozen=True)
class PursuitMultiConfig(PursuitBaseConfig):
    """Keywords of :class:`PursuitMulti`: the pursuit ones (50 pursuers), ``n_evaders`` and
    ``capture_radius``."""

    n_agents: int = 50
    n_evaders: int = 5
    capture_radius: float = CAPTURE_RADIUS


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
    Shared: the number of evaders caught at the start of this step. As in the original code, a step
    first counts the evaders within ``capture_radius`` of a pursuer in the state it starts from
    (so a capture is rewarded in the step after the one that brought a pursuer close), respawns
    them, then moves evaders and pursuers.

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

    config_cls = PursuitMultiConfig

    def _setup(self, cfg: PursuitMultiConfig) -> None:
        self.n_evaders = positive_int("n_evaders", cfg.n_evaders)
        self.capture_radius = positive_float("capture_radius", cfg.capture_radius)
        if cfg.feature_set == "comm":
            raise ValueError(
                "feature_set='comm' is not defined for PursuitMulti (thesis 4.4.4); use 'basic' or 'extended'"
            )
        self._init_evaders(cfg)
        self.last_caught = np.zeros((self.num_envs, self.n_evaders), dtype=bool)

    def evader_features(self) -> tuple[Feature, int]:
        return Feature.unit(
            ("d_evader", "cos_evader", "sin_evader"), (False, True, True), self._evader_rows
        ), self.n_evaders

    def _evader_rows(self, nb: Neighborhood) -> tuple[np.ndarray, np.ndarray]:
        dist, cos_bearing, sin_bearing = self.evader_geometry()
        seen = dist <= self.obs_radius
        rows = np.stack([np.where(seen, dist / self.obs_radius, 1.0), cos_bearing, sin_bearing], axis=-1)
        rows = np.where(seen[..., None], rows, np.array([1.0, 0.0, 0.0]))
        return rows, seen

    def caught(self) -> np.ndarray:
        """``(E, n_evaders)``: an active pursuer is within ``capture_radius`` (App. A.5.3: ``[0, d_t]``)."""
        return self.evader_geometry()[0].min(axis=1) <= self.capture_radius

    def _pre_move(self, env_mask: np.ndarray) -> None:
        """As the original code: evaders caught in the state the step starts from are counted and
        respawned first (uniformly, from the copy's generator), then every evader moves."""
        caught = self.caught() & env_mask[:, None]
        if caught.any():
            low, high = (0.0, self.geom.size) if self.geom.torus else (self.spawn_low, self.spawn_high)
            for e in np.flatnonzero(caught.any(axis=1)):  # only copies with a capture this step
                idx = np.flatnonzero(caught[e])
                self.evaders[e, idx] = self._rngs[e].uniform(low, high, size=(idx.size, 2))
            self._invalidate()
        self.last_caught = caught
        super()._pre_move(env_mask)

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        return self.last_caught.sum(axis=1).astype(np.float64)
