"""Shared part of the chapter-3 tasks (edge, link): Colias-like robots on pymunk, their sensors,
the histogram observation models and the history of (action, observation) pairs (thesis 3.2-3.3).

Per step ``k`` an agent's observation ``o_k`` is, by ``obs_model``:

* ``sensor``: the raw readings — 3 short-range front IR segments (bearings -45, 0, 45 deg, 45 deg
  wide, 5 cm range) and 6 long-range IR segments all around (60 deg wide, range ``d_c``);
* ``d`` / ``b``: the readings plus the histogram of the neighbours within ``d_c`` over distance
  (4 bins, Fig. 3.1b) / bearing (8 bins, Fig. 3.1c);
* ``1D``: readings plus both one-dimensional histograms; ``2D``: readings plus the joint 4 x 8
  histogram (Fig. 3.1d);
* ``2DSP`` (tasks with points of interest): readings plus, per point, the 4 x 8 shortest-path
  partition (:func:`swarm_envs.sensors.path_histogram`).

Tasks with points of interest append, per point, ``(d / d_c, cos phi, sin phi)`` when the point is
within ``d_c`` (else ``(1, 0, 0)``), for every model. The policy sees the last ``history`` (eta)
pairs ``(a_{k-1}, o_k)``, oldest first, flattened: ``history * (2 + dim o)`` floats; at a reset the
older pairs are zeros and ``a_{-1} = 0``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from swarm_envs import sensors
from swarm_envs.core import ACTION_DIM, SwarmConfig, SwarmTask, positive_float, positive_int
from swarm_envs.dynamics import Dynamics
from swarm_envs.native import core_kernels
from swarm_envs.neighbors import Neighborhood
from swarm_envs.observations import FeatureBlock, unit_block
from swarm_envs.physics import ROBOT_MASS, ROBOT_RADIUS, ColiasDynamics

ARENA = 1.0  # m
SENSING_RANGE = 0.2  # m, d_c: distance/bearing sensing and communication (3 d_c < 0.75 m, see link)
SHORT_IR_RANGE = 0.05  # m
SHORT_IR_DIRECTIONS = np.deg2rad([-45.0, 0.0, 45.0])
SHORT_IR_HALF_WIDTH = np.deg2rad(22.5)
LONG_IR_DIRECTIONS = np.deg2rad(np.arange(6) * 60.0 - 180.0)
LONG_IR_HALF_WIDTH = np.deg2rad(30.0)
DISTANCE_BINS = 4
BEARING_BINS = 8
HISTORY = 2
EPISODE_STEPS = 500
SPAWN_MARGIN = 0.03  # m between the spawn area and the walls
OBS_MODELS: tuple[str, ...] = ("sensor", "d", "b", "1D", "2D", "2DSP")


@dataclass(frozen=True)
class ColiasConfig(SwarmConfig):
    """Keywords of the chapter-3 tasks: the core's (10 robots, 1 m arena, ``d_c = 0.2`` m,
    500 steps, the ``2D`` histogram), ``history`` (eta) and ``robot_mass`` (kg, every robot's;
    the motors' force gain is fixed, so a heavier robot accelerates more slowly: see
    :mod:`swarm_envs.physics`)."""

    n_agents: int = 10
    dynamics: str = "colias"
    comm_radius: float | None = SENSING_RANGE
    obs_model: str = "2D"
    max_steps: int = EPISODE_STEPS
    world_size: float = ARENA
    history: int = HISTORY
    robot_mass: float = ROBOT_MASS


class ColiasObservation:
    """The observation model of the chapter-3 tasks (what :func:`~algos.policies.checkpoint.
    observation_settings` reads: ``model``, ``pair``, ``evaders``, ``local``, ``space``).

    ``local`` names one history record ``(a_{k-1}, o_k)``: the previous action, the sensor
    readings (and point features), then the histogram part; ``space`` is the Box of ``history``
    such records, oldest first. There are no per-neighbour rows (``pair`` is empty), so a flat
    policy's ``local_dim = local.size`` is the newest record and a history policy reads
    ``history = dim / local.size`` records."""

    evaders = None

    def __init__(self, model: str, history: int, readings: FeatureBlock, histograms: FeatureBlock) -> None:
        act = unit_block(("a_prev_left", "a_prev_right"), (True, True))
        self.model, self.history = model, history
        self.pair = FeatureBlock((), (), ())
        self.local = FeatureBlock(
            act.names + readings.names + histograms.names,
            act.low + readings.low + histograms.low,
            act.high + readings.high + histograms.high,
        )
        #: size of o_k (without the action)
        self.step_dim = readings.size + histograms.size
        low = np.tile(np.asarray(self.local.low, np.float32), history)
        high = np.tile(np.asarray(self.local.high, np.float32), history)
        self.space = spaces.Box(low, high, low.shape, np.float32)


class ColiasTask(SwarmTask):
    """Base of :class:`~swarm_envs.tasks.edge.Edge` and :class:`~swarm_envs.tasks.link.Link`."""

    task_name = "colias"
    config_cls = ColiasConfig
    n_points = 0  # points of interest (link: 2)

    # ------------------------------------------------------------ set-up
    def _make_dynamics(self, cfg: SwarmConfig) -> Dynamics:
        if cfg.dynamics != "colias":
            raise ValueError(f"dynamics must be 'colias' for {type(self).__name__}, got {cfg.dynamics!r}")
        if cfg.torus:
            raise ValueError(f"{type(self).__name__} has a walled arena; torus must be False")
        for key, default in (("feature_set", "basic"), ("own_velocity", False), ("max_neighbors", None)):
            if getattr(cfg, key) != default:
                raise ValueError(f"{key} is not used by {type(self).__name__} (its observations are obs_model)")
        return ColiasDynamics(mass=positive_float("robot_mass", cfg.robot_mass))

    def _setup(self, cfg: ColiasConfig) -> None:
        if self.comm_radius is None:
            raise ValueError(f"comm_radius (d_c) must be a positive number for {type(self).__name__}, got None")
        positive_float("comm_radius", self.comm_radius)
        self.history = positive_int("history", cfg.history)
        self.points = np.zeros((self.num_envs, self.n_points, 2))
        self._memos: dict[str, tuple] = {}  # see _memo

    def _make_observation_model(self, cfg: SwarmConfig, k: int) -> ColiasObservation:
        if cfg.obs_model not in OBS_MODELS:
            raise ValueError(f"obs_model must be one of {OBS_MODELS}, got {cfg.obs_model!r}")
        if cfg.obs_model == "2DSP" and self.n_points == 0:
            raise ValueError(f"obs_model '2DSP' needs points of interest; {type(self).__name__} has none")
        model = cfg.obs_model
        local_names = [f"ir_short_{i}" for i in range(len(SHORT_IR_DIRECTIONS))]
        local_names += [f"ir_long_{i}" for i in range(len(LONG_IR_DIRECTIONS))]
        local = unit_block(tuple(local_names), (False,) * len(local_names))
        for p in range(self.n_points):
            pt = unit_block((f"d_point{p}", f"cos_point{p}", f"sin_point{p}"), (False, True, True))
            local = FeatureBlock(local.names + pt.names, local.low + pt.low, local.high + pt.high)
        D, B = DISTANCE_BINS, BEARING_BINS
        names: list[str] = []
        if model in ("d", "1D"):
            names += [f"hist_d{i}" for i in range(D)]
        if model in ("b", "1D"):
            names += [f"hist_b{j}" for j in range(B)]
        if model == "2D":
            names += [f"hist_d{i}_b{j}" for i in range(D) for j in range(B)]
        if model == "2DSP":
            names += [f"sp{p}_d{i}_b{j}" for p in range(self.n_points) for i in range(D) for j in range(B)]
        hists = unit_block(tuple(names), (False,) * len(names))
        self._hist = np.zeros((self.num_envs, self.n_agents, self.history, ACTION_DIM + hists.size + local.size))
        return ColiasObservation(model, self.history, local, hists)

    def pair_features(self) -> list:
        return []  # the histograms are built by _step_observation

    def local_features(self) -> list:
        return []

    # ------------------------------------------------------------ spawn
    def _spawn(self, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        """``n`` robots uniformly in the arena (minus a margin), without overlaps; headings uniform."""
        lo, hi = SPAWN_MARGIN, self.geom.size - SPAWN_MARGIN
        pos = np.zeros((n, 2))
        placed = 0
        for _ in range(1000 * n):
            p = rng.uniform(lo, hi, size=2)
            if placed == 0 or np.hypot(*(pos[:placed] - p).T).min() > 2.2 * ROBOT_RADIUS:
                pos[placed] = p
                placed += 1
                if placed == n:
                    break
        if placed < n:
            raise ValueError(f"could not place {n} robots without overlap in a {self.geom.size} m arena")
        theta = rng.uniform(0.0, 2.0 * np.pi, size=n)
        state = {"pos": pos, "theta": theta}
        if self.n_points:
            state["points"] = self._spawn_points(rng)
        return state

    def _spawn_points(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def _set_extra_state(self, e: int, state: Any) -> None:
        allowed = {"pos", "theta", "vel"} | ({"points"} if self.n_points else set())
        extra = set(state) - allowed
        if extra or (self.n_points and "points" not in state):
            need = " (and 'points')" if self.n_points else ""
            raise ValueError(f"{type(self).__name__} state is pos, theta, vel{need}; got {sorted(state)}")
        if self.n_points:
            pts = np.asarray(state["points"], dtype=np.float64)
            if pts.shape != (self.n_points, 2) or not np.isfinite(pts).all():
                raise ValueError(f"points must be finite with shape ({self.n_points}, 2), got {pts.shape}")
            if (pts < 0).any() or (pts > self.geom.size).any():
                raise ValueError(f"points must lie in [0, {self.geom.size}]^2")
            self.points[e] = pts

    # ------------------------------------------------------- observations
    def _memo(self, name: str, nb: Neighborhood | None, compute: Callable[[], Any]) -> Any:
        """``compute()``, reused while ``nb`` is the same object and the state (positions, headings,
        points, alive) is equal to the one it was computed for: a step's reward and observation
        share the point geometry and the shortest paths instead of computing them twice. The
        arrays returned are read-only (a caller writing into them would change the cache)."""
        state = (self.pos, self.theta, self.points, self.alive)
        hit = self._memos.get(name)
        if hit is not None and hit[0] is nb and all(np.array_equal(a, b) for a, b in zip(hit[1], state)):
            return hit[2]
        value = compute()
        for arr in value if isinstance(value, tuple) else (value,):
            arr.setflags(write=False)
        self._memos[name] = (nb, tuple(a.copy() for a in state), value)
        return value

    def point_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance, cos and sin of the CCW bearing ``(E, N, P)`` from every robot to every point
        (read-only arrays)."""
        return self._memo("point_geometry", None, self._point_geometry)

    def _point_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        diff = self.points[:, None, :, :] - self.pos[:, :, None, :]
        d = np.hypot(diff[..., 0], diff[..., 1])
        phi = np.arctan2(diff[..., 1], diff[..., 0]) - self.theta[..., None]
        safe = d > 0
        return d, np.where(safe, np.cos(phi), 0.0), np.where(safe, np.sin(phi), 0.0)

    def path_lengths(self, nb: Neighborhood) -> np.ndarray:
        """Shortest comm-graph path length ``(E, N, P)`` from every robot to every point (``inf``:
        none); a robot links to a point within ``d_c``, robots link within ``d_c`` (thesis 3.2).
        Read-only; computed once per neighbourhood and state (the link reward and the 2DSP
        observation of a step share it)."""
        return self._memo("path_lengths", nb, lambda: self._path_lengths(nb))

    def _path_lengths(self, nb: Neighborhood) -> np.ndarray:
        from swarm_envs import communication

        d, _, _ = self.point_geometry()
        dist, adj = nb.dense(nb.dist, fill=0.0), nb.adjacency()
        out = np.empty((self.num_envs, self.n_agents, self.n_points))
        for p in range(self.n_points):
            sees = (d[..., p] <= self.comm_radius) & self.alive
            out[..., p] = communication.evader_path_lengths(dist, adj, np.where(sees, d[..., p], 0.0), sees, self.alive)
        return out

    def sensor_readings(self) -> np.ndarray:
        """``(E, N, 9)``: short-range then long-range IR readings."""
        native = core_kernels.available()  # the native readings compute their own pairs (swarm_envs.native)
        pairs = None if native else sensors.pair_geometry(self.pos, self.theta, self.alive, ROBOT_RADIUS)
        groups = (
            (SHORT_IR_DIRECTIONS, SHORT_IR_HALF_WIDTH, SHORT_IR_RANGE),
            (LONG_IR_DIRECTIONS, LONG_IR_HALF_WIDTH, self.comm_radius),
        )
        return np.concatenate(
            [
                sensors.proximity(self.pos, self.theta, self.alive, self.geom.size, d, w, r, ROBOT_RADIUS, pairs)
                for d, w, r in groups
            ],
            axis=-1,
        )

    def _step_observation(self, nb: Neighborhood) -> np.ndarray:
        """``o_k`` of every agent ``(E, N, dim o)``: local part (sensors, points), then histograms."""
        parts = [self.sensor_readings()]
        if self.n_points:
            d, c, s = self.point_geometry()
            seen = d <= self.comm_radius
            rows = np.stack(
                [np.where(seen, d / self.comm_radius, 1.0), np.where(seen, c, 0.0), np.where(seen, s, 0.0)], -1
            )
            parts.append(rows.reshape(self.num_envs, self.n_agents, -1))
        model, r, a = self.obs_model.model, self.comm_radius, self.alive
        if model in ("d", "1D"):
            parts.append(sensors.distance_histogram(nb, r, DISTANCE_BINS, a))
        if model in ("b", "1D"):
            parts.append(sensors.bearing_histogram(nb, BEARING_BINS, a))
        if model == "2D":
            parts.append(sensors.joint_histogram(nb, r, DISTANCE_BINS, BEARING_BINS, a))
        if model == "2DSP":
            sp = self.normalised_paths(nb)
            for p in range(self.n_points):
                parts.append(sensors.path_histogram(nb, r, DISTANCE_BINS, BEARING_BINS, sp[..., p]))
        o = np.concatenate(parts, axis=-1)
        return np.where(self.alive[..., None], o, 0.0)

    def normalised_paths(self, nb: Neighborhood) -> np.ndarray:
        """Path lengths divided by the arena's diagonal times 2, capped at 1 (1 = no path)."""
        return np.minimum(self.path_lengths(nb) / (2.0 * self.geom.max_distance), 1.0)

    def _record_reset(self, mask: np.ndarray) -> None:
        o = self._step_observation(self.nb)
        self._hist[mask] = 0.0
        self._hist[mask, :, -1, ACTION_DIM:] = o[mask]

    def _record_step(self, actions: np.ndarray, mask: np.ndarray) -> None:
        o = self._step_observation(self.nb)
        pair = np.concatenate([np.where(self.alive[..., None], actions, 0.0), o], axis=-1)
        rolled = np.concatenate([self._hist[:, :, 1:], pair[:, :, None]], axis=2)
        self._hist = np.where(mask[:, None, None, None], rolled, self._hist)

    def set_state(self, env_index: int, pos: Any, theta: Any, vel: Any = None, **extra: Any) -> None:
        """As :meth:`SwarmTask.set_state` (``points`` as extra state for the link task); the copy's
        observation history restarts from the new state."""
        super().set_state(env_index, pos, theta, vel, **extra)
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[int(env_index)] = True
        self._record_reset(mask)

    def observe(self, nb: Neighborhood | None = None) -> np.ndarray:
        """The history observation ``(E, N, history * (2 + dim o))`` float32."""
        flat = self._hist.reshape(self.num_envs, self.n_agents, -1).astype(np.float32)
        return np.clip(flat, self.obs_model.space.low, self.obs_model.space.high)

    # ----------------------------------------------------------- state
    def _extra_state_size(self) -> int:
        return 2 * self.n_points

    def _extra_state(self) -> list[np.ndarray]:
        return [self.points.reshape(self.num_envs, -1) / self.geom.size] if self.n_points else []

    # ----------------------------------------------------------- drawing
    def pair_distances(self) -> np.ndarray:
        """``(E, N, N)`` centre distances (``inf`` where either robot is inactive or on the diagonal)."""
        diff = self.pos[:, None] - self.pos[:, :, None]
        d = np.hypot(diff[..., 0], diff[..., 1])
        ok = self.alive[:, None, :] & self.alive[:, :, None] & ~np.eye(self.n_agents, dtype=bool)
        return np.where(ok, d, np.inf)

    def draw(self, pygame: Any, surf: Any, px: Any, scale: float, env_index: int) -> None:
        """Bodies, heading, short-range IR segments (rendering hook of :func:`swarm_envs.rendering.draw_frame`);
        tasks draw their edges / link first via :meth:`_draw_task`."""
        size = surf.get_width()
        pygame.draw.rect(surf, (60, 60, 60), pygame.Rect(0, 0, size, size), 2)
        self._draw_task(pygame, surf, px, scale, env_index)
        R = ROBOT_RADIUS
        for i in np.flatnonzero(self.alive[env_index]):
            p, th = self.pos[env_index, i], self.theta[env_index, i]
            for beta in SHORT_IR_DIRECTIONS:  # ring segments R .. R + range
                arc = np.linspace(th + beta - SHORT_IR_HALF_WIDTH, th + beta + SHORT_IR_HALF_WIDTH, 6)
                inner = [px(p + (R + 0.004) * np.array([np.cos(a), np.sin(a)])) for a in arc]
                outer = [px(p + (R + SHORT_IR_RANGE) * np.array([np.cos(a), np.sin(a)])) for a in arc[::-1]]
                pygame.draw.polygon(surf, (150, 215, 150), inner + outer, 1)
            pygame.draw.circle(surf, (40, 150, 60), px(p), max(2, int(round(R * scale))))
            tip = px(p + R * np.array([np.cos(th), np.sin(th)]))
            pygame.draw.line(surf, (10, 60, 20), px(p), tip, 2)

    def _draw_task(self, pygame: Any, surf: Any, px: Any, scale: float, env_index: int) -> None:
        pass
