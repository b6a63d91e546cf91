"""Pursuit of one Voronoi evader on a torus (thesis 4.4.3, App. A.5.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_envs import communication
from swarm_envs.core import positive_float
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import Feature
from swarm_envs.tasks._pursuit_base import PursuitBase, PursuitBaseConfig

CAPTURE_DISTANCE = 1.0  # the episode ends once the closest pursuer is nearer than this
PATH_CAP_FACTOR = 5.0  # shortest paths are capped and normalised at 5 d_c (original code)


@dataclass(frozen=True)
class PursuitConfig(PursuitBaseConfig):
    """Keywords of :class:`Pursuit`: the pursuit ones (10 pursuers) and ``capture_distance``."""

    n_agents: int = 10
    capture_distance: float = CAPTURE_DISTANCE


class Pursuit(PursuitBase):
    """Pursuers catch one evader that flees at twice their speed.

    ## Description
    ``N`` unicycle pursuers (single integrators, ``omega_max = 2 pi``) on a 100 x 100 torus chase
    one evader that follows the Voronoi strategy of Zhou et al. (2016) (:mod:`swarm_envs.evader`),
    moving 2 units per step (pursuers: at most 1) and reacting to its 10 nearest pursuers within
    ``evader_radius``; it stands still when none is in range. The evader moves first each step.

    ## Action Space
    Per agent ``Box(-1, 1, (2,), float32)``: (forward, turn) command scaled by ``v_max = 10`` and
    ``omega_max = 2 pi``.

    ## Observation Space
    Pair features as in rendezvous (``basic``: ``d, phi``; ``extended``: plus ``theta``; ``comm``:
    plus the neighbour's normalised shortest comm-graph path length to the evader). Local features:
    wall distance/bearing (walls only), then ``(d_e / d_o, cos phi_e, sin phi_e)`` when the evader is
    within ``d_o`` (else ``(1, 0, 0)``), and for ``comm`` the own path length
    ``min(d_min^{i,e} / (5 d_c), 1)`` (1 when no path exists).

    ## Rewards
    Shared: ``-min(d_min, d_o) / d_o`` with ``d_min`` the distance of the closest pursuer.

    ## Starting State
    Pursuers and evader uniform over the torus (walls: ``[5, 95]^2``), headings uniform.

    ## Episode End
    Terminated when ``d_min < capture_distance`` (1); truncated after ``max_steps`` (1024).

    ## Arguments
    ``num_envs, n_agents, dynamics, torus, comm_radius (None = global), obs_radius (None = largest
    possible distance), evader_radius (None = obs_radius, or size * sqrt(2) when global: the
    original's d_o), evader_speed, capture_distance, obs_model, feature_set, max_steps, world_size,
    max_neighbors, neighbor_backend, own_velocity`` (:class:`PursuitConfig`).

    ## Example
    >>> import registry
    >>> env = registry.make("pszoo/PursuitGlobal-v0")
    >>> obs, infos = env.reset(seed=0)
    """

    config_cls = PursuitConfig

    def _setup(self, cfg: PursuitConfig) -> None:
        self.capture_distance = positive_float("capture_distance", cfg.capture_distance)
        self._init_evaders(cfg)
        self._path_cache: np.ndarray | None = None

    # ------------------------------------------------------------- features
    def pair_features(self) -> list[Feature]:
        feats = super().pair_features()
        if self.feature_set == "comm":
            feats.append(
                Feature.unit(("path_to_evader",), (False,), lambda nb: [self.path_lengths(nb)[nb.env, nb.dst]])
            )
        return feats

    def local_features(self) -> list[Feature]:
        feats = super().local_features()
        feats.append(Feature.unit(("d_evader", "cos_evader", "sin_evader"), (False, True, True), self._evader_columns))
        if self.feature_set == "comm":
            feats.append(Feature.unit(("path_to_evader",), (False,), lambda nb: [self.path_lengths(nb)]))
        return feats

    def _evader_columns(self, nb: Neighborhood) -> list[np.ndarray]:
        d, cos_bearing, sin_bearing = (x[..., 0] for x in self.evader_geometry())
        seen = d <= self.obs_radius
        return [
            np.where(seen, d / self.obs_radius, 1.0),
            np.where(seen, cos_bearing, 0.0),
            np.where(seen, sin_bearing, 0.0),
        ]

    def _invalidate(self) -> None:
        super()._invalidate()
        self._path_cache = None

    def path_lengths(self, nb: Neighborhood) -> np.ndarray:
        """Normalised shortest comm-graph path length from every pursuer to the evader ``(E, N)``."""
        if self._path_cache is None:
            dist = self.evader_geometry()[0]
            d_e = dist[..., 0]
            observes = (d_e <= self.obs_radius) & self.alive
            raw = communication.evader_path_lengths(
                nb.dense(nb.dist, fill=0.0), nb.adjacency(), np.where(observes, d_e, 0.0), observes, self.alive
            )
            self._path_cache = communication.normalise_path_lengths(raw, self.d_norm, cap_factor=PATH_CAP_FACTOR)
        return self._path_cache

    # ------------------------------------------------------ reward and end
    def min_distance(self) -> np.ndarray:
        """Distance of the closest active pursuer to the evader, ``(E,)``."""
        return self.evader_geometry()[0][..., 0].min(axis=1)

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        return -np.minimum(self.min_distance(), self.obs_radius) / self.obs_radius

    def _terminated(self, nb: Neighborhood) -> np.ndarray:
        return self.min_distance() < self.capture_distance
