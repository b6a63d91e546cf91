"""Pursuit of one Voronoi evader on a torus (thesis 4.4.3, App. A.5.2)."""

from __future__ import annotations

import numpy as np

from swarm_envs import protocols
from swarm_envs.core import DEFAULT_MAX_STEPS
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import FeatureBlock, unit_block
from swarm_envs.tasks._pursuit_base import EVADER_SPEED, PursuitBase
from swarm_envs.world import WORLD_SIZE

CAPTURE_DISTANCE = 1.0  # the episode ends once the closest pursuer is nearer than this
PATH_CAP_FACTOR = 5.0  # shortest paths are capped and normalised at 5 d_c (original code)


def _extend(block: FeatureBlock, names: tuple[str, ...], signed: tuple[bool, ...]) -> FeatureBlock:
    extra = unit_block(names, signed)
    return FeatureBlock(block.names + extra.names, block.low + extra.low, block.high + extra.high)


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
    possible distance), evader_radius (None = obs_radius), evader_speed, capture_distance, obs_model,
    feature_set, max_steps, world_size, max_neighbors, neighbor_backend, own_velocity``.

    ## Example
    >>> import registry
    >>> env = registry.make("pszoo/PursuitGlobal-v0")
    >>> obs, infos = env.reset(seed=0)
    """

    def __init__(
        self,
        num_envs: int = 1,
        n_agents: int = 10,
        *,
        dynamics: str = "single",
        torus: bool = True,
        comm_radius: float | None = None,
        obs_radius: float | None = None,
        evader_radius: float | None = None,
        evader_speed: float = EVADER_SPEED,
        capture_distance: float = CAPTURE_DISTANCE,
        obs_model: str = "set",
        feature_set: str = "basic",
        max_steps: int = DEFAULT_MAX_STEPS,
        world_size: float = WORLD_SIZE,
        max_neighbors: int | None = None,
        neighbor_backend: str = "auto",
        own_velocity: bool = False,
    ) -> None:
        if not (isinstance(capture_distance, (int, float)) and np.isfinite(capture_distance) and capture_distance > 0):
            raise ValueError(f"capture_distance must be a positive finite number, got {capture_distance!r}")
        self.capture_distance = float(capture_distance)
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
        self._path_cache: np.ndarray | None = None

    # ------------------------------------------------------------- features
    def pair_block(self) -> FeatureBlock:
        base = super().pair_block()
        return _extend(base, ("path_to_evader",), (False,)) if self.feature_set == "comm" else base

    def local_block(self) -> FeatureBlock:
        base = _extend(super().local_block(), ("d_evader", "cos_evader", "sin_evader"), (False, True, True))
        return _extend(base, ("path_to_evader",), (False,)) if self.feature_set == "comm" else base

    def _invalidate(self) -> None:
        super()._invalidate()
        self._path_cache = None

    def path_lengths(self, nb: Neighborhood) -> np.ndarray:
        """Normalised shortest comm-graph path length from every pursuer to the evader ``(E, N)``."""
        if self._path_cache is None:
            dist = self.evader_geometry()[0]
            d_e = dist[..., 0]
            observes = (d_e <= self.obs_radius) & self.alive
            raw = protocols.evader_path_lengths(
                nb.dense(nb.dist, fill=0.0), nb.adjacency(), np.where(observes, d_e, 0.0), observes, self.alive
            )
            self._path_cache = protocols.normalise_path_lengths(raw, self.d_norm, cap_factor=PATH_CAP_FACTOR)
        return self._path_cache

    def _pair_features(self, nb: Neighborhood) -> list[np.ndarray]:
        cols = super()._pair_features(nb)
        if self.feature_set == "comm":
            cols.append(self.path_lengths(nb)[nb.env, nb.dst])
        return cols

    def _local_features(self, nb: Neighborhood) -> list[np.ndarray]:
        cols = super()._local_features(nb)
        d, cb, sb = (x[..., 0] for x in self.evader_geometry())
        seen = d <= self.obs_radius
        cols += [np.where(seen, d / self.obs_radius, 1.0), np.where(seen, cb, 0.0), np.where(seen, sb, 0.0)]
        if self.feature_set == "comm":
            cols.append(self.path_lengths(nb))
        return cols

    # ------------------------------------------------------ reward and end
    def min_distance(self) -> np.ndarray:
        """Distance of the closest active pursuer to the evader, ``(E,)``."""
        return self.evader_geometry()[0][..., 0].min(axis=1)

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        return -np.minimum(self.min_distance(), self.obs_radius) / self.obs_radius

    def _terminated(self, nb: Neighborhood) -> np.ndarray:
        return self.min_distance() < self.capture_distance
