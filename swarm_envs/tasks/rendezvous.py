"""Rendezvous (thesis 4.4.2, App. A.5.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_envs import communication
from swarm_envs.core import SwarmConfig, SwarmTask
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import Feature

ACTION_PENALTY = -1e-3  # beta of App. A.5.1
ACTION_PENALTIES: tuple[str, ...] = ("norm", "mean_sq")


@dataclass(frozen=True)
class RendezvousConfig(SwarmConfig):
    """Keywords of :class:`Rendezvous`: the core's (double integrators by default) and
    ``action_penalty``."""

    dynamics: str = "double"
    action_penalty: str = "norm"


class Rendezvous(SwarmTask):
    """Agents gather at one point.

    ## Description
    ``N`` unicycles in a 100 x 100 world (walls by default) minimise their pairwise distances.
    Thesis presets: 20 double integrators with global observations, 20 single integrators with a
    Delta-disk neighbourhood ``d_c = 40``.

    ## Action Space
    Per agent ``Box(-1, 1, (2,), float32)``: (forward, turn) command, scaled by ``v_max = 10`` and
    ``omega_max = pi`` (velocities for single, accelerations for double integrators). Values
    outside [-1, 1] are clipped; non-finite values raise.

    ## Observation Space
    Built by ``obs_model`` from the feature set (``d`` is divided by ``comm_radius``, or by the
    world diagonal when global; bearings are CCW and encoded as cos/sin):

    * ``basic``: pairs ``(d, phi)``; local ``(d_wall, phi_wall)``.
    * ``extended``: pairs ``(d, phi, theta)`` plus ``Delta v`` for double integrators.
    * ``comm``: extended pairs plus ``|N(j)| / (n - 1)``; local plus ``|N(i)| / (n - 1)`` (``n`` active agents).

    ``own_velocity=True`` appends ``(v / v_max, omega / omega_max)`` to the local features.

    ## Rewards
    Shared by all agents: ``alpha * sum_{i<j} min(d_ij, d_c) + beta * ||a||`` with
    ``alpha = -(N (N - 1) / 2 * d_c)^-1``, ``beta = -1e-3``, ``d_c = comm_radius`` or the world size
    when global, ``||a||`` the norm of the joint (clipped) action. ``action_penalty="mean_sq"``
    uses the original code's ``-1e-3 * mean(a^2)`` over the actions as given (before clipping).

    ## Starting State
    Positions uniform in ``[5, 95]^2``, headings uniform in ``[0, 2 pi)``, velocities zero.

    ## Episode End
    No termination; truncation after ``max_steps`` (1024) steps.

    ## Arguments
    ``num_envs, n_agents, dynamics ("single"|"double"), torus, comm_radius (None = global),
    obs_model, feature_set, max_steps, world_size, max_neighbors, neighbor_backend, own_velocity,
    action_penalty``.

    ## Example
    >>> import registry
    >>> env = registry.make("pszoo/RendezvousGlobal-v0")
    >>> obs, infos = env.reset(seed=0)
    """

    task_name = "rendezvous"
    config_cls = RendezvousConfig
    omega_max = np.pi

    def _setup(self, cfg: RendezvousConfig) -> None:
        if cfg.action_penalty not in ACTION_PENALTIES:
            raise ValueError(f"action_penalty must be one of {ACTION_PENALTIES}, got {cfg.action_penalty!r}")
        self.action_penalty = cfg.action_penalty
        #: reward cut-off d_c of App. A.5.1
        self.reward_cutoff = self.comm_radius if self.comm_radius is not None else self.geom.size

    def pair_features(self) -> list[Feature]:
        feats = super().pair_features()
        if self.feature_set == "comm":
            feats.append(
                Feature.unit(("n_neighbors",), (False,), lambda nb: [self._neighborhood_sizes(nb)[nb.env, nb.dst]])
            )
        return feats

    def local_features(self) -> list[Feature]:
        feats = super().local_features()
        if self.feature_set == "comm":
            feats.append(Feature.unit(("n_neighbors",), (False,), lambda nb: [self._neighborhood_sizes(nb)]))
        return feats

    def _neighborhood_sizes(self, nb: Neighborhood) -> np.ndarray:
        """``|N(i)| / (n_active - 1)`` via the neighbourhood-size protocol (App. A.3)."""
        sizes = communication.neighbourhood_sizes(nb.adjacency(), self.alive)
        return communication.normalise_sizes(sizes, self.alive)

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        E = self.num_envs
        dc = self.reward_cutoff
        n = self.alive.sum(axis=1)
        pairs = n * (n - 1) / 2.0
        clipped = np.bincount(nb.env, weights=np.minimum(nb.dist, dc), minlength=E) / 2.0
        linked = np.bincount(nb.env, minlength=E) / 2.0
        dist_term = -(clipped + (pairs - linked) * dc) / (np.maximum(pairs, 1.0) * dc)
        if self.action_penalty == "norm":
            a = action * self.alive[..., None]
            act_term = ACTION_PENALTY * np.sqrt((a**2).sum(axis=(1, 2)))
        else:  # the original code penalises the actions before clipping
            a = self.last_raw_action * self.alive[..., None]
            act_term = ACTION_PENALTY * (a**2).sum(axis=(1, 2)) / np.maximum(2 * n, 1)
        return dist_term + act_term
