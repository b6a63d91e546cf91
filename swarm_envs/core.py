"""The batched swarm core that every task plugs into.

:class:`SwarmTask` holds the state of ``E`` env copies with ``N`` agent slots each
(``pos (E, N, 2)``, ``theta (E, N)``, ``vel (E, N, 2)`` = (v, omega), ``alive (E, N)``), steps
them with a pluggable motion model (:class:`~swarm_envs.dynamics.Dynamics`; unicycles by
default), computes the neighbourhood once per step and builds observations through an
:class:`~swarm_envs.observations.ObservationModel`. A task subclass states its constants and
keywords (a :class:`SwarmConfig` subclass), reset distribution, reward, termination and features
(hooks ``_setup``, ``_spawn``, ``_pre_move``, ``_reward``, ``_terminated``, ``pair_features``,
``local_features``, ``evader_features``; ``_make_dynamics`` for another motion model).

Seeding: each env copy owns a :class:`numpy.random.Generator`. ``reset(seed=s)`` seeds copy ``i``
with ``default_rng(s + i)`` (Gymnasium's vector-env convention), so copy ``i`` of a batch is
bitwise identical to a single env (``E = 1``) reset with ``seed = s + i``. Later resets without a
seed continue each copy's own generator.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from swarm_envs.dynamics import Dynamics, UnicycleDynamics
from swarm_envs.native import core_kernels
from swarm_envs.neighbors import Neighborhood, compute_neighborhood
from swarm_envs.observations import Feature, FeatureBlock, ObservationModel, block_of, columns_of
from swarm_envs.world import DYNAMICS, V_MAX, WORLD_SIZE, Geometry

DEFAULT_MAX_STEPS = 1024
FEATURE_SETS: tuple[str, ...] = ("basic", "extended", "comm")
ACTION_DIM = 2


@dataclass(frozen=True)
class SwarmConfig:
    """The core's keyword arguments; a task subclasses it to add its own and change defaults.

    The fields are the only keywords a task accepts: :meth:`from_kwargs` raises ``TypeError``
    naming unknown ones and listing the allowed ones. Values are validated by the task.
    """

    n_agents: int = 20
    dynamics: str = "single"
    torus: bool = False
    comm_radius: float | None = None
    obs_model: str = "set"
    feature_set: str = "basic"
    max_steps: int = DEFAULT_MAX_STEPS
    world_size: float = WORLD_SIZE
    max_neighbors: int | None = None
    neighbor_backend: str = "auto"
    own_velocity: bool = False

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The allowed keyword names, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_kwargs(cls, owner: str, **kwargs: Any) -> SwarmConfig:
        """Build a config; unknown keywords raise ``TypeError`` naming them and the allowed ones."""
        allowed = cls.keys()
        bad = sorted(k for k in kwargs if k not in allowed)
        if bad:
            raise TypeError(f"{owner}: unknown keyword argument(s) {bad}; allowed: {sorted(allowed)}")
        return cls(**kwargs)


def make_task(task_cls: type[SwarmTask], num_envs: int = 1, **kwargs: Any) -> SwarmTask:
    """Construct ``task_cls(num_envs, **kwargs)``; unknown kwargs raise ``TypeError`` naming them."""
    if not (isinstance(task_cls, type) and issubclass(task_cls, SwarmTask)):
        raise TypeError(f"task_cls must be a SwarmTask subclass, got {task_cls!r}")
    return task_cls(num_envs, **kwargs)


def team_reward(rewards: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Per-copy team reward ``(E,)``: the mean over the alive agents of the per-agent rewards ``(E, N)``."""
    return (rewards * alive).sum(axis=1) / np.maximum(alive.sum(axis=1), 1)


def child_seeds(seed: int, num_envs: int) -> list[int]:
    """Seeds of the env copies for ``reset(seed=seed)``: ``seed + i``."""
    return [int(seed) + i for i in range(num_envs)]


def positive_int(name: str, value: Any) -> int:
    """``value`` as an int >= 1, else ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return int(value)


def positive_float_or_none(name: str, value: Any) -> float | None:
    """``value`` as a positive finite float (or None), else ``ValueError`` naming ``name``."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number or None, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be a positive finite number or None, got {value!r}")
    return v


def positive_float(name: str, value: Any) -> float:
    """``value`` as a positive finite float, else ``ValueError`` naming ``name``."""
    v = positive_float_or_none(name, value)
    if v is None:
        raise ValueError(f"{name} must be a positive number, got None")
    return v


def bool_flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool (or numpy bool), else ``ValueError`` naming ``name`` (``"no"`` is not False)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


#: largest ``num_envs * n_agents * (n_agents - 1)``: the pairwise arrays (distances, features) have that
#: many entries per quantity (2**28 float32 = 1 GiB each); beyond it the core refuses before allocating
MAX_PAIR_ENTRIES = 2**28


def check_size(num_envs: int, n_agents: int) -> None:
    """Refuse swarm sizes whose pairwise arrays would not fit (see :data:`MAX_PAIR_ENTRIES`)."""
    pairs = num_envs * n_agents * (n_agents - 1)
    if pairs > MAX_PAIR_ENTRIES:
        raise ValueError(
            f"n_agents={n_agents} with num_envs={num_envs} needs {pairs:,} pairwise entries per quantity "
            f"(~{pairs * 4 / 2**30:.1f} GiB each as float32), more than the limit {MAX_PAIR_ENTRIES:,}; "
            "use fewer agents or env copies"
        )


class SwarmTask:
    """Batched swarm task core; subclasses are the tasks (see :mod:`swarm_envs.tasks`).

    A task declares its keyword arguments as a :class:`SwarmConfig` subclass (``config_cls``),
    validates its own ones in :meth:`_setup`, lists its features once (:meth:`pair_features`,
    :meth:`local_features`, :meth:`evader_features`) and implements spawn, reward and termination.
    ``SwarmTask(num_envs, n_agents, **kwargs)`` or ``SwarmTask(num_envs, config=cfg)``.
    """

    #: used for agent names and rendering
    task_name = "swarm"
    config_cls: ClassVar[type[SwarmConfig]] = SwarmConfig
    omega_max = np.pi
    spawn_low, spawn_high = 5.0, 95.0
    #: attributes built once from the config (feature lists, observation model, spaces): the same in every
    #: task made with the same arguments, so :meth:`snapshot` leaves them out; every other attribute is state
    STRUCTURE: ClassVar[frozenset[str]] = frozenset(
        {"config", "_pair", "_local", "_evader", "obs_model", "action_space"}
    )

    def __init__(
        self, num_envs: int = 1, n_agents: int | None = None, *, config: SwarmConfig | None = None, **kwargs: Any
    ) -> None:
        if n_agents is not None:
            kwargs["n_agents"] = n_agents
        if config is None:
            config = self.config_cls.from_kwargs(type(self).__name__, **kwargs)
        elif kwargs:
            raise TypeError(f"{type(self).__name__}: pass either config or keyword arguments, not both")
        elif not isinstance(config, self.config_cls):
            raise TypeError(f"{type(self).__name__}: config must be a {self.config_cls.__name__}, got {config!r}")
        self.config = config
        cfg = config
        self.num_envs = positive_int("num_envs", num_envs)
        self.n_agents = positive_int("n_agents", cfg.n_agents)
        if self.n_agents < 2:
            raise ValueError(f"n_agents must be at least 2, got {cfg.n_agents!r}")
        check_size(self.num_envs, self.n_agents)
        if cfg.feature_set not in FEATURE_SETS:
            raise ValueError(f"feature_set must be one of {FEATURE_SETS}, got {cfg.feature_set!r}")
        self.max_steps = positive_int("max_steps", cfg.max_steps)
        self.geom = Geometry(size=positive_float("world_size", cfg.world_size), torus=bool_flag("torus", cfg.torus))
        self.comm_radius = positive_float_or_none("comm_radius", cfg.comm_radius)
        self.max_neighbors = None if cfg.max_neighbors is None else positive_int("max_neighbors", cfg.max_neighbors)
        self.neighbor_backend = cfg.neighbor_backend
        self.dynamics = cfg.dynamics
        self.feature_set = cfg.feature_set
        self.own_velocity = bool_flag("own_velocity", cfg.own_velocity)
        #: the motion model (the dynamics seam)
        self.motion: Dynamics = self._make_dynamics(cfg)
        self.motion.bind(self.num_envs, self.n_agents, self.geom)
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
        #: the validated actions of the last step before clipping (original-code penalties use them)
        self.last_raw_action = np.zeros((E, N, ACTION_DIM))
        self._setup(cfg)
        self._pair = list(self.pair_features())
        self._local = list(self.local_features())
        ev = self.evader_features()
        self._evader = ev
        k = max(N - 1, 1) if self.max_neighbors is None else max(min(self.max_neighbors, N - 1), 1)
        self.obs_model = self._make_observation_model(cfg, k)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)

    # ------------------------------------------------------------ task hooks
    def _setup(self, cfg: SwarmConfig) -> None:
        """Validate and store the task's own config fields (geometry and motion are set up)."""

    def _make_dynamics(self, cfg: SwarmConfig) -> Dynamics:
        """The motion model (default: the unicycles of App. A.1 with the task's ``omega_max``)."""
        if cfg.dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {cfg.dynamics!r}")
        return UnicycleDynamics(cfg.dynamics, omega_max=self.omega_max)

    def _make_observation_model(self, cfg: SwarmConfig, k: int) -> ObservationModel:
        ev = self._evader
        return ObservationModel(
            cfg.obs_model, k, self.pair_block(), self.local_block(), *((block_of([ev[0]]), ev[1]) if ev else (None, 0))
        )

    @property
    def unicycle(self) -> Any:
        """The unicycle constants (``dynamics``, ``v_max``, ``omega_max``, ...) of a unicycle task."""
        params = getattr(self.motion, "params", None)
        if params is None:
            raise AttributeError(f"{type(self).__name__} does not use unicycle dynamics ({self.motion.name})")
        return params

    def pair_features(self) -> list[Feature]:
        """Pair features of the feature set (thesis 4.4.2-4.4.4); tasks append theirs."""
        feats = [
            Feature.unit(
                ("d", "cos_bearing", "sin_bearing"),
                (False, True, True),
                lambda nb: [nb.dist / self.d_norm, nb.cos_bearing, nb.sin_bearing],
            )
        ]
        if self.feature_set != "basic":
            feats.append(
                Feature.unit(("cos_rel_orient", "sin_rel_orient"), (True, True), lambda nb: [nb.cos_rel, nb.sin_rel])
            )
            if self.dynamics == "double":
                feats.append(Feature.unit(("rel_vel_x", "rel_vel_y"), (True, True), self._relative_velocity))
        return feats

    def local_features(self) -> list[Feature]:
        """Local features of every agent: wall distance/bearing (walls only), own velocity."""
        feats: list[Feature] = []
        if not self.geom.torus:
            feats.append(Feature.unit(("d_wall", "cos_wall", "sin_wall"), (False, True, True), self._wall_columns))
        if self.own_velocity:
            feats.append(
                Feature.unit(
                    ("v", "omega"),
                    (True, True),
                    lambda nb: [self.vel[..., 0] / self.motion.v_max, self.vel[..., 1] / self.motion.omega_max],
                )
            )
        return feats

    def evader_features(self) -> tuple[Feature, int] | None:
        """A second observed set (evaders) and its size; ``compute(nb)`` returns ``(rows (E, N, M, G),
        mask (E, N, M))``. None: no second set."""
        return None

    def pair_block(self) -> FeatureBlock:
        """Names and bounds of the pair rows."""
        return block_of(self._pair)

    def local_block(self) -> FeatureBlock:
        """Names and bounds of the local features."""
        return block_of(self._local)

    def _relative_velocity(self, nb: Neighborhood) -> list[np.ndarray]:
        # the x and y columns of world_velocity(theta, vel), gathered by flat (env, agent) index
        theta, v = self.theta.reshape(-1), self.vel[..., 0].reshape(-1)
        wx, wy = v * np.cos(theta), v * np.sin(theta)
        base = nb.env * self.n_agents
        src, dst = base + nb.src, base + nb.dst
        scale = 2.0 * V_MAX
        return [(wx.take(src) - wx.take(dst)) / scale, (wy.take(src) - wy.take(dst)) / scale]

    def _wall_columns(self, nb: Neighborhood) -> list[np.ndarray]:
        if core_kernels.available():  # the same numbers (tests/test_swarm_native.py)
            return core_kernels.wall_columns(self.pos, self.theta, self.geom.size)
        return self._wall_columns_numpy(nb)

    def _wall_columns_numpy(self, nb: Neighborhood) -> list[np.ndarray]:
        d, phi = self.geom.wall_features(self.pos, self.theta)
        return [d / (0.5 * self.geom.size), np.cos(phi), np.sin(phi)]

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

    def _record_reset(self, mask: np.ndarray) -> None:
        """After the copies in ``mask`` were reset (observation histories start here)."""

    def _record_step(self, actions: np.ndarray, env_mask: np.ndarray) -> None:
        """After a step of the copies in ``env_mask`` with the clipped ``actions`` (histories grow here)."""

    def _post_step(self, nb: Neighborhood, env_mask: np.ndarray) -> Neighborhood:
        """After the reward (e.g. respawn caught evaders); may return a new neighbourhood."""
        return nb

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
        pair = columns_of(self._pair, nb)
        local = columns_of(self._local, nb)
        local_arr = np.stack(local, axis=-1) if local else np.zeros((E, N, 0))
        ev, ev_mask = self._evader[0].compute(nb) if self._evader else (None, None)
        obs = self.obs_model.build(nb, pair, local_arr, ev, ev_mask)
        dead = ~self.alive
        if dead.any():
            if isinstance(obs, dict):
                for v in obs.values():
                    v[dead] = 0.0
            else:
                obs[dead] = 0.0
        return obs

    def _seed(self, seed: int | Sequence[int | None] | None) -> None:
        if seed is None:
            return
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = child_seeds(int(seed), self.num_envs)
        else:
            seeds = [None if s is None else int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed: expected an int or {self.num_envs} ints (None: fresh entropy), got {len(seeds)}"
                )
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
        mask = self._reset_mask(options)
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
            self.motion.set_state(e, self.pos[e], self.theta[e], self.vel[e], self.alive[e])
        self.last_reward[mask] = 0.0
        self._invalidate()
        self.nb = self.compute_neighborhood()
        self._record_reset(mask)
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
        p = np.array(pos, dtype=np.float64)  # copies: the arguments may be views of this task's state
        n = p.shape[0] if p.ndim == 2 else -1
        if p.ndim != 2 or p.shape[1] != 2 or not 1 <= n <= self.n_agents:
            raise ValueError(f"pos must have shape (n, 2) with 1 <= n <= {self.n_agents}, got {p.shape}")
        th = np.array(theta, dtype=np.float64)
        v = np.zeros((n, 2)) if vel is None else np.array(vel, dtype=np.float64)
        if th.shape != (n,) or v.shape != (n, 2):
            raise ValueError(f"theta must have shape ({n},) and vel ({n}, 2), got {th.shape} and {v.shape}")
        if not (np.isfinite(p).all() and np.isfinite(th).all() and np.isfinite(v).all()):
            raise ValueError("pos, theta and vel must be finite")
        if (p < 0).any() or (p > self.geom.size).any():
            raise ValueError(f"pos must lie in [0, {self.geom.size}]^2")
        self._set_extra_state(e, {k: np.array(x, dtype=np.float64) for k, x in extra.items()})
        self.pos[e], self.theta[e], self.vel[e], self.alive[e] = 0.0, 0.0, 0.0, False
        self.pos[e, :n], self.theta[e, :n], self.vel[e, :n], self.alive[e, :n] = p, th % (2 * np.pi), v, True
        self.motion.set_state(e, self.pos[e], self.theta[e], self.vel[e], self.alive[e])
        self._invalidate()
        self.nb = self.compute_neighborhood()

    def validate_actions(self, actions: Any) -> np.ndarray:
        """A batched action array ``(E, N, 2)`` as float64, zero for inactive slots, not clipped;
        raises ``ValueError`` naming the offending entries (wrong shape, non-finite values)."""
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
        return np.where(self.alive[..., None], a, 0.0)

    @property
    def action_shape(self) -> tuple[int, int, int]:
        return (self.num_envs, self.n_agents, ACTION_DIM)

    def step(self, actions: Any, env_mask: np.ndarray | None = None):
        """Advance the copies in ``env_mask`` (default all) by one step.

        Returns ``obs (E, N, ...)``, ``rewards (E, N)``, ``terminated (E, N)``, ``truncated (E, N)``
        and an info dict. Copies outside ``env_mask`` keep their state and get zero reward and
        False flags. Actions are clipped to [-1, 1]; non-finite actions raise before any change.
        """
        a, m = self._move(actions, env_mask)
        nb = self.compute_neighborhood()
        reward = np.where(m, self._reward(nb, a), 0.0)
        term = self._terminated(nb) & m
        trunc = (self.t >= self.max_steps) & ~term & m
        self.nb = self._post_step(nb, m)
        self._record_step(a, m)
        self.last_reward = reward
        obs = self.observe()
        rewards = np.where(self.alive, reward[:, None], 0.0)
        terminated = np.broadcast_to(term[:, None], self.alive.shape).copy()
        truncated = np.broadcast_to(trunc[:, None], self.alive.shape).copy()
        return obs, rewards, terminated, truncated, {"alive": self.alive.copy()}

    def _move(self, actions: Any, env_mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The motion part of a step: validated and clipped actions and the env mask ``(a, m)``."""
        raw = self.validate_actions(actions)
        a = np.clip(raw, -1.0, 1.0)
        m = np.ones(self.num_envs, dtype=bool) if env_mask is None else np.asarray(env_mask)
        if m.shape != (self.num_envs,) or m.dtype != bool:
            raise ValueError(f"env_mask must be a bool array of shape ({self.num_envs},), got {m.dtype} {m.shape}")
        self._pre_move(m)
        self.pos, self.theta, self.vel = self.motion.step(self.pos, self.theta, self.vel, a, self.alive & m[:, None])
        self.last_raw_action = raw
        self.t = self.t + m
        self._invalidate()
        return a, m

    @property
    def can_advance(self) -> bool:
        """Whether :meth:`advance` may stand in for :meth:`step`: no early ends, nothing done after the reward
        (respawns) and no recorded history (which may read the neighbourhood)."""
        cls = type(self)
        return (
            not self.can_terminate
            and cls._post_step is SwarmTask._post_step
            and cls._record_step is SwarmTask._record_step
        )

    def advance(self, actions: Any, env_mask: np.ndarray | None = None) -> np.ndarray:
        """Move the copies in ``env_mask`` one step *without* neighbourhood, reward or observation.

        For evaluation code that computes what it reads from the state itself (the float32 dense
        observations of :mod:`swarm_envs.dense`): validation, clipping, the motion, the step counter
        and the task's pre-move hook run as in :meth:`step`, so the state afterwards is
        bitwise the state :meth:`step` leaves. ``nb`` becomes None and ``last_reward`` is not
        updated; :meth:`refresh` recomputes the neighbourhood. Tasks for which this would not be
        the state :meth:`step` leaves raise ``NotImplementedError`` (:attr:`can_advance`).
        Returns the truncation flags ``(E,)``.
        """
        if not self.can_advance:
            raise NotImplementedError(
                f"{type(self).__name__} ends episodes early, changes state after the reward or records a "
                "history; use step()"
            )
        _, m = self._move(actions, env_mask)
        self.nb = None
        return (self.t >= self.max_steps) & m

    def refresh(self) -> None:
        """Recompute the neighbourhood of the current state (after :meth:`advance`)."""
        self.nb = self.compute_neighborhood()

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
        u = self.motion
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

    # -------------------------------------------------------------- snapshot
    def snapshot(self) -> dict[str, Any]:
        """The task's complete dynamic state, a deep copy that pickles: every attribute except the
        :attr:`STRUCTURE` built from the config (positions, headings, velocities, step counters, the
        per-copy random generators, the motion model, task state such as evaders, and the caches
        derived from them). :meth:`restore` on a task of the same class and config continues
        bitwise as this one would (a resumable training run saves it with the learner). Dynamics
        that keep state in a physics engine (``colias``, pymunk) raise ``NotImplementedError``."""
        if not getattr(self.motion, "snapshot_supported", True):
            raise NotImplementedError(
                f"{type(self).__name__}.snapshot: {self.motion.name!r} dynamics keep state inside the physics "
                "engine (contact caches) that cannot be saved and restored bitwise"
            )
        state = {k: v for k, v in vars(self).items() if k not in self.STRUCTURE}
        for k, v in state.items():
            try:
                pickle.dumps(v)
            except Exception as exc:
                raise TypeError(
                    f"{type(self).__name__}.snapshot: attribute {k!r} ({type(v).__name__}) does not pickle ({exc}); "
                    "add it to STRUCTURE if __init__ builds it from the config"
                ) from None
        return {"task_class": self._class_name(), "config": dataclasses.asdict(self.config),
                "num_envs": self.num_envs, "state": copy.deepcopy(state)}  # fmt: skip

    def restore(self, snapshot: Mapping[str, Any]) -> None:
        """Put this task into the state of :meth:`snapshot` (taken from a task of the same class,
        config and number of copies; anything else raises ``ValueError`` and changes nothing)."""
        self.check_snapshot(snapshot)
        vars(self).update(copy.deepcopy(dict(snapshot["state"])))

    def _reset_mask(self, options: Mapping[str, Any]) -> np.ndarray:
        """``options['reset_mask']`` checked as an (E,) bool array; all copies when it is absent."""
        mask = options.get("reset_mask")
        if mask is None:
            return np.ones(self.num_envs, dtype=bool)
        mask = np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != bool:
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        return mask

    def _check_snapshot_header(self, snapshot: Mapping[str, Any], maker: str) -> None:
        """Raise ``ValueError`` unless ``snapshot`` is a snapshot dict of this task class, config and copies."""
        if not isinstance(snapshot, Mapping) or not {"task_class", "config", "num_envs", "state"} <= set(snapshot):
            raise ValueError(f"restore: expected a dict made by {maker}.snapshot()")
        want = {"task_class": self._class_name(), "config": dataclasses.asdict(self.config), "num_envs": self.num_envs}
        diff = [f"{k}: snapshot {snapshot[k]!r}, this task {v!r}" for k, v in want.items() if snapshot[k] != v]
        if diff:
            raise ValueError(f"restore: the snapshot is of another task ({'; '.join(diff)})")

    def check_snapshot(self, snapshot: Mapping[str, Any]) -> None:
        """Raise ``ValueError`` unless :meth:`restore` can apply ``snapshot`` to this task."""
        self._check_snapshot_header(snapshot, "SwarmTask")
        state = snapshot["state"]
        missing = sorted(set(vars(self)) - self.STRUCTURE - set(state))
        if missing:
            raise ValueError(f"restore: the snapshot lacks the state attribute(s) {missing}")

    def _class_name(self) -> str:
        return f"{type(self).__module__}.{type(self).__qualname__}"
