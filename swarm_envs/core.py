"""The batched swarm core that every task plugs into.

:class:`SwarmTask` holds the state of ``E`` env copies with ``N`` agent slots each
(``pos (E, N, 2)``, ``theta (E, N)``, ``vel (E, N, 2)`` = (v, omega), ``alive (E, N)``), steps
the shared dynamics, computes the neighbourhood once per step and builds observations through an
:class:`~swarm_envs.observations.ObservationModel`. A task subclass only states its constants,
reset distribution, reward, termination and features (hooks ``_spawn``, ``_pre_move``,
``_reward``, ``_terminated``, ``_pair_features``, ``_local_features``).

Seeding: each env copy owns a :class:`numpy.random.Generator`. ``reset(seed=s)`` seeds copy ``i``
with ``default_rng(s + i)`` (Gymnasium's vector-env convention), so copy ``i`` of a batch is
bitwise identical to a single env (``E = 1``) reset with ``seed = s + i``. Later resets without a
seed continue each copy's own generator.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from swarm_envs.neighbors import Neighborhood, compute_neighborhood
from swarm_envs.observations import FeatureBlock, ObservationModel, unit_block
from swarm_envs.world import DYNAMICS, V_MAX, WORLD_SIZE, Geometry, UnicycleParams, step_unicycle, world_velocity

DEFAULT_MAX_STEPS = 1024
FEATURE_SETS: tuple[str, ...] = ("basic", "extended", "comm")
ACTION_DIM = 2


def make_task(task_cls: type[SwarmTask], num_envs: int = 1, **kwargs: Any) -> SwarmTask:
    """Construct ``task_cls(num_envs, **kwargs)``; unknown kwargs raise ``TypeError`` naming them."""
    if not (isinstance(task_cls, type) and issubclass(task_cls, SwarmTask)):
        raise TypeError(f"task_cls must be a SwarmTask subclass, got {task_cls!r}")
    params = inspect.signature(task_cls.__init__).parameters
    allowed = sorted(n for n in params if n not in ("self", "num_envs"))
    bad = sorted(k for k in kwargs if k not in allowed)
    if bad:
        raise TypeError(f"{task_cls.__name__}: unknown keyword argument(s) {bad}; allowed: {allowed}")
    return task_cls(num_envs, **kwargs)


def team_reward(rewards: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Per-copy team reward ``(E,)``: the mean over the alive agents of the per-agent rewards ``(E, N)``."""
    return (rewards * alive).sum(axis=1) / np.maximum(alive.sum(axis=1), 1)


def child_seeds(seed: int, num_envs: int) -> list[int]:
    """Seeds of the env copies for ``reset(seed=seed)``: ``seed + i``."""
    return [int(seed) + i for i in range(num_envs)]


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return int(value)


def _positive_float_or_none(name: str, value: Any) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number or None, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive finite number or None, got {value!r}")
    return v


class SwarmTask:
    """Batched swarm task core; subclasses are the tasks (see :mod:`swarm_envs.tasks`)."""

    #: used for agent names and rendering
    task_name = "swarm"
    omega_max = np.pi
    spawn_low, spawn_high = 5.0, 95.0

    def __init__(
        self,
        num_envs: int = 1,
        n_agents: int = 20,
        *,
        dynamics: str = "single",
        torus: bool = False,
        comm_radius: float | None = None,
        obs_model: str = "set",
        feature_set: str = "basic",
        max_steps: int = DEFAULT_MAX_STEPS,
        world_size: float = WORLD_SIZE,
        max_neighbors: int | None = None,
        neighbor_backend: str = "auto",
        own_velocity: bool = False,
    ) -> None:
        self.num_envs = _positive_int("num_envs", num_envs)
        self.n_agents = _positive_int("n_agents", n_agents)
        if self.n_agents < 2:
            raise ValueError(f"n_agents must be at least 2, got {n_agents!r}")
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {dynamics!r}")
        if feature_set not in FEATURE_SETS:
            raise ValueError(f"feature_set must be one of {FEATURE_SETS}, got {feature_set!r}")
        self.max_steps = _positive_int("max_steps", max_steps)
        size = _positive_float_or_none("world_size", world_size)
        if size is None:
            raise ValueError("world_size must be a positive number, got None")
        self.geom = Geometry(size=size, torus=bool(torus))
        self.comm_radius = _positive_float_or_none("comm_radius", comm_radius)
        if max_neighbors is not None:
            max_neighbors = _positive_int("max_neighbors", max_neighbors)
        self.max_neighbors = max_neighbors
        self.neighbor_backend = neighbor_backend
        self.dynamics = dynamics
        self.feature_set = feature_set
        self.own_velocity = bool(own_velocity)
        self.unicycle = UnicycleParams(dynamics=dynamics, omega_max=self.omega_max)
        #: distance normaliser of the pair features
        self.d_norm = self.comm_radius if self.comm_radius is not None else self.geom.max_distance
        E, N = self.num_envs, self.n_agents
        self.pos = np.zeros((E, N, 2))
        self.theta = np.zeros((E, N))
        self.vel = np.zeros((E, N, 2))
        self.alive = np.zeros((E, N), dtype=bool)
        self.t = np.zeros(E, dtype=np.int64)
        self._rngs = [np.random.default_rng() for _ in range(E)]
        self.nb: Neighborhood | None = None
        self.last_reward = np.zeros(E)
        k = max(N - 1, 1) if max_neighbors is None else max(min(max_neighbors, N - 1), 1)
        self.obs_model = ObservationModel(obs_model, k, self.pair_block(), self.local_block(), *self.evader_block())
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)

    # ------------------------------------------------------------ task hooks
    def pair_block(self) -> FeatureBlock:
        """Pair features of the feature set (thesis 4.4.2-4.4.4); tasks add their comm column."""
        names = ["d", "cos_bearing", "sin_bearing"]
        signed = [False, True, True]
        if self.feature_set != "basic":
            names += ["cos_rel_orient", "sin_rel_orient"]
            signed += [True, True]
            if self.dynamics == "double":
                names += ["rel_vel_x", "rel_vel_y"]
                signed += [True, True]
        return unit_block(tuple(names), tuple(signed))

    def local_block(self) -> FeatureBlock:
        names: list[str] = []
        signed: list[bool] = []
        if not self.geom.torus:
            names += ["d_wall", "cos_wall", "sin_wall"]
            signed += [False, True, True]
        if self.own_velocity:
            names += ["v", "omega"]
            signed += [True, True]
        return unit_block(tuple(names), tuple(signed))

    def evader_block(self) -> tuple[FeatureBlock | None, int]:
        return None, 0

    def _spawn(self, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        """Initial state of one env copy with ``n`` active agents (default: App. A spawn)."""
        pos = rng.uniform(self.spawn_low, self.spawn_high, size=(n, 2))
        theta = rng.uniform(0.0, 2.0 * np.pi, size=n)
        return {"pos": pos, "theta": theta}

    def _set_extra_state(self, e: int, state: Mapping[str, np.ndarray]) -> None:
        """Store task-specific parts of a spawned state (evaders) for env copy ``e``."""
        extra = set(state) - {"pos", "theta", "vel"}
        if extra:
            raise ValueError(f"{type(self).__name__} has no state {sorted(extra)}")

    def _invalidate(self) -> None:
        """Called whenever positions changed (tasks drop cached geometry here)."""

    def _pre_move(self, env_mask: np.ndarray) -> None:
        """Called before the agents move (scripted evaders move here)."""

    def _reward(self, nb: Neighborhood, action: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _terminated(self, nb: Neighborhood) -> np.ndarray:
        return np.zeros(self.num_envs, dtype=bool)

    def _post_step(self, nb: Neighborhood, env_mask: np.ndarray) -> Neighborhood:
        """After the reward (e.g. respawn caught evaders); may return a new neighbourhood."""
        return nb

    def _pair_features(self, nb: Neighborhood) -> list[np.ndarray]:
        """Per-edge feature columns (M,) matching :meth:`pair_block`."""
        cols = [nb.dist / self.d_norm, nb.cos_bearing, nb.sin_bearing]
        if self.feature_set != "basic":
            cols += [nb.cos_rel, nb.sin_rel]
            if self.dynamics == "double":
                wv = world_velocity(self.theta, self.vel)
                dv = (wv[nb.env, nb.src] - wv[nb.env, nb.dst]) / (2.0 * V_MAX)
                cols += [dv[:, 0], dv[:, 1]]
        return cols

    def _local_features(self, nb: Neighborhood) -> list[np.ndarray]:
        cols: list[np.ndarray] = []
        if not self.geom.torus:
            d, phi = self.geom.wall_features(self.pos, self.theta)
            cols += [d / (0.5 * self.geom.size), np.cos(phi), np.sin(phi)]
        if self.own_velocity:
            cols += [self.vel[..., 0] / self.unicycle.v_max, self.vel[..., 1] / self.unicycle.omega_max]
        return cols

    def _evader_features(self, nb: Neighborhood) -> tuple[np.ndarray | None, np.ndarray | None]:
        return None, None

    # ------------------------------------------------------------- batched API
    @property
    def can_terminate(self) -> bool:
        """Whether episodes can end before the time limit (the task overrides ``_terminated``)."""
        return type(self)._terminated is not SwarmTask._terminated

    @property
    def observation_space(self) -> spaces.Space:
        """Per-agent observation space."""
        return self.obs_model.space

    def compute_neighborhood(self) -> Neighborhood:
        return compute_neighborhood(
            self.geom,
            self.pos,
            self.theta,
            self.alive,
            self.comm_radius,
            self.max_neighbors,
            self.neighbor_backend,
            with_rel_orient=self.feature_set != "basic",
        )

    def observe(self, nb: Neighborhood | None = None) -> np.ndarray | dict[str, np.ndarray]:
        """Observations of all agents ``(E, N, ...)``; rows of inactive agents are zero."""
        nb = self.nb if nb is None else nb
        E, N = self.num_envs, self.n_agents
        pair = self._pair_features(nb)
        local = self._local_features(nb)
        local_arr = np.stack(local, axis=-1) if local else np.zeros((E, N, 0))
        ev, ev_mask = self._evader_features(nb)
        obs = self.obs_model.build(nb, pair, local_arr, ev, ev_mask)
        dead = ~self.alive
        if dead.any():
            if isinstance(obs, dict):
                for v in obs.values():
                    v[dead] = 0.0
            else:
                obs[dead] = 0.0
        return obs

    def _seed(self, seed: int | Sequence[int] | None) -> None:
        if seed is None:
            return
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = child_seeds(int(seed), self.num_envs)
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected an int or {self.num_envs} ints, got {len(seeds)}")
        self._rngs = [np.random.default_rng(s) for s in seeds]

    def _resolve_counts(self, options: Mapping[str, Any]) -> np.ndarray:
        n = options.get("n_agents", None)
        counts = np.full(self.num_envs, self.n_agents, dtype=np.int64)
        if n is None:
            return counts
        arr = np.asarray(n)
        if arr.dtype.kind not in "iu" or arr.ndim > 1 or (arr.ndim == 1 and arr.size != self.num_envs):
            raise ValueError(f"options['n_agents'] must be an int or {self.num_envs} ints, got {n!r}")
        if np.any(arr < 2) or np.any(arr > self.n_agents):
            raise ValueError(f"options['n_agents'] must lie in [2, {self.n_agents}] (the capacity), got {n!r}")
        return counts * 0 + arr

    def reset(
        self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray | dict[str, np.ndarray], dict[str, Any]]:
        """Reset all env copies (or those in ``options['reset_mask']``); returns (obs, info).

        ``options``: ``n_agents`` (int or one per copy; active agents, at most the capacity) and
        ``reset_mask`` (E,) bool. Other keys are ignored.
        """
        options = dict(options or {})  # other keys are ignored (PettingZoo's API test passes some)
        counts = self._resolve_counts(options)
        mask = options.get("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != bool:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        self._seed(seed)
        for e in np.flatnonzero(mask):  # resets only; not the per-step path
            n = int(counts[e])
            state = self._spawn(self._rngs[e], n)
            self.pos[e] = 0.0
            self.theta[e] = 0.0
            self.vel[e] = 0.0
            self.alive[e] = False
            self.pos[e, :n] = state["pos"]
            self.theta[e, :n] = state["theta"]
            if "vel" in state:
                self.vel[e, :n] = state["vel"]
            self.alive[e, :n] = True
            self.t[e] = 0
            self._set_extra_state(e, state)
        self.last_reward[mask] = 0.0
        self._invalidate()
        self.nb = self.compute_neighborhood()
        return self.observe(), {"alive": self.alive.copy()}

    def set_state(
        self,
        env_index: int,
        pos: Any,
        theta: Any,
        vel: Any = None,
        **extra: Any,
    ) -> None:
        """Overwrite env copy ``env_index`` with ``n = len(pos)`` active agents (scripted scenarios,
        replays). ``vel`` (n, 2) = (v, omega) defaults to zero; ``extra`` are task state (e.g.
        ``evaders (n_evaders, 2)``). Headings are wrapped into [0, 2 pi). The step counter is kept;
        neighbours are recomputed. Everything is validated before anything changes."""
        e = int(env_index)
        if not 0 <= e < self.num_envs:
            raise IndexError(f"env_index must lie in [0, {self.num_envs}), got {env_index!r}")
        p = np.asarray(pos, dtype=np.float64)
        n = p.shape[0] if p.ndim == 2 else -1
        if p.ndim != 2 or p.shape[1] != 2 or not 1 <= n <= self.n_agents:
            raise ValueError(f"pos must have shape (n, 2) with 1 <= n <= {self.n_agents}, got {p.shape}")
        th = np.asarray(theta, dtype=np.float64)
        v = np.zeros((n, 2)) if vel is None else np.asarray(vel, dtype=np.float64)
        if th.shape != (n,) or v.shape != (n, 2):
            raise ValueError(f"theta must have shape ({n},) and vel ({n}, 2), got {th.shape} and {v.shape}")
        if not (np.isfinite(p).all() and np.isfinite(th).all() and np.isfinite(v).all()):
            raise ValueError("pos, theta and vel must be finite")
        if (p < 0).any() or (p > self.geom.size).any():
            raise ValueError(f"pos must lie in [0, {self.geom.size}]^2")
        self._set_extra_state(e, {k: np.asarray(x, dtype=np.float64) for k, x in extra.items()})
        self.pos[e], self.theta[e], self.vel[e], self.alive[e] = 0.0, 0.0, 0.0, False
        self.pos[e, :n], self.theta[e, :n], self.vel[e, :n], self.alive[e, :n] = p, th % (2 * np.pi), v, True
        self._invalidate()
        self.nb = self.compute_neighborhood()

    def check_actions(self, actions: Any) -> np.ndarray:
        """Validate a batched action array ``(E, N, 2)``; raises naming the offending entries."""
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be a numeric array of shape {self.action_shape}") from None
        if a.shape != self.action_shape:
            raise ValueError(f"actions must have shape {self.action_shape} (E, N, {ACTION_DIM}), got {a.shape}")
        bad = ~np.isfinite(a).all(axis=-1) & self.alive
        if bad.any():
            e, i = np.argwhere(bad)[0]
            raise ValueError(f"non-finite action for env copy {e}, agent {i}: {a[e, i]}; expected finite values")
        return np.where(self.alive[..., None], np.clip(a, -1.0, 1.0), 0.0)

    @property
    def action_shape(self) -> tuple[int, int, int]:
        return (self.num_envs, self.n_agents, ACTION_DIM)

    def step(self, actions: Any, env_mask: np.ndarray | None = None):
        """Advance the copies in ``env_mask`` (default all) by one step.

        Returns ``obs (E, N, ...)``, ``rewards (E, N)``, ``terminated (E, N)``, ``truncated (E, N)``
        and an info dict. Copies outside ``env_mask`` keep their state and get zero reward and
        False flags. Actions are clipped to [-1, 1]; non-finite actions raise before any change.
        """
        a = self.check_actions(actions)
        m = np.ones(self.num_envs, dtype=bool) if env_mask is None else np.asarray(env_mask)
        if m.shape != (self.num_envs,) or m.dtype != bool:
            raise ValueError(f"env_mask must be a bool array of shape ({self.num_envs},), got {m.dtype} {m.shape}")
        self._pre_move(m)
        pos, theta, vel = step_unicycle(self.pos, self.theta, self.vel, a, self.unicycle, self.geom)
        move = (self.alive & m[:, None])[..., None]
        self.pos = np.where(move, pos, self.pos)
        self.theta = np.where(move[..., 0], theta, self.theta)
        self.vel = np.where(move, vel, self.vel)
        self.t = self.t + m
        self._invalidate()
        nb = self.compute_neighborhood()
        reward = np.where(m, self._reward(nb, a), 0.0)
        term = self._terminated(nb) & m
        trunc = (self.t >= self.max_steps) & ~term & m
        self.nb = self._post_step(nb, m)
        self.last_reward = reward
        obs = self.observe()
        rewards = np.where(self.alive, reward[:, None], 0.0)
        terminated = np.broadcast_to(term[:, None], self.alive.shape).copy()
        truncated = np.broadcast_to(trunc[:, None], self.alive.shape).copy()
        return obs, rewards, terminated, truncated, {"alive": self.alive.copy()}

    # ----------------------------------------------------------------- state
    def state_block(self) -> int:
        """Length of :meth:`global_state` per env copy."""
        return self.n_agents * 7 + self._extra_state_size()

    def _extra_state_size(self) -> int:
        return 0

    def _extra_state(self) -> list[np.ndarray]:
        return []

    @property
    def state_space(self) -> spaces.Box:
        n = self.state_block()
        return spaces.Box(-1.0, 1.0, (n,), np.float32)

    def global_state(self) -> np.ndarray:
        """Global state ``(E, S)`` in [-1, 1]: per agent x, y (/ size), cos, sin heading,
        v / v_max, omega / omega_max, alive; then task extras (evaders)."""
        u = self.unicycle
        per_agent = np.stack(
            [
                self.pos[..., 0] / self.geom.size,
                self.pos[..., 1] / self.geom.size,
                np.cos(self.theta),
                np.sin(self.theta),
                self.vel[..., 0] / u.v_max,
                self.vel[..., 1] / u.omega_max,
                self.alive.astype(np.float64),
            ],
            axis=-1,
        )
        parts = [per_agent.reshape(self.num_envs, -1), *self._extra_state()]
        return np.clip(np.concatenate(parts, axis=-1), -1.0, 1.0).astype(np.float32)
