"""Hole reacher: a 5-link planar arm reaches into a narrow hole (thesis 5.5.2.1, App. B.5.1).

Two configurations share one vectorised model:

* ``config="thesis"`` (default): links of 1 m, the arm starts upright (q0 = [pi/2, 0, 0, 0, 0]),
  the hole (width 0.2 m, depth 1 m, ``noisy=True``: depth ~ U(0.98, 1.02)) is centred 2 m from the
  base, goal point (2, -0.1). Joints are velocity commanded (``q += dt * a``, |a| <= 2 pi, dt =
  0.01 s, 200 steps) and follow a ProMP with 3 basis functions per joint (15 parameters, exact
  zero start, analytic velocities). Reward App. B.5.1, ``dense`` or ``sparse``. Collisions are
  checked on the continuous links.
  ``control="torque"`` swaps in unit-inertia double integrators driven by a PD controller
  (kp = 100, kd = 20, |u| <= 100). It is not the default because with the literal App. B.5.1
  costs (0.01 / 0.001 * sum u^2) a torque-driven reach costs about as much as the largest sparse
  task reward (a minimum-energy reach of ~1.5 rad on three joints in 2 s already has sum u^2 ~
  1000, PD transients add more), so CMA-ES converges to standing still; with velocity commands
  (the thesis author's alr_envs hole reacher, fancy_gym's ancestor) both settings are solvable.
* ``config="fancy"``: fancy_gym 0.3.0's ``HoleReacher-v0`` and its ProMP (velocity-commanded
  joints ``q += dt * a`` with |a| <= 2 pi, random hole width U(0.15, 0.5) and position
  ``s * U(w/2, 3.5)`` unless ``hole_x``/``hole_width`` are given, depth 1, random first joint
  angle, 100 collision samples per link, goal (hole_x, -depth), fancy's "simple" reward; ProMP with
  5 basis per joint plus one zero-padding basis, weight scale 2, forward-difference velocities,
  25 parameters). Golden-tested against ``golden/holereacher_*``.

Any field of :class:`HoleReacherConfig` can be overridden by keyword.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from episodic_envs import planar
from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.controllers import Controller, PDController, VelocityController
from episodic_envs.model import EpisodicModel, StepEpisode
from episodic_envs.promp import ProMP
from episodic_envs.step_env import StepEnv

__all__ = [
    "FANCY",
    "THESIS",
    "HoleReacherConfig",
    "HoleReacherEnv",
    "HoleReacherEpisode",
    "HoleReacherModel",
    "HoleReacherProMPEnv",
    "make_config",
]

#: fancy_gym's action bound: 2*pi rounded to float32.
FANCY_MAX_VELOCITY = float(np.float32(2 * np.pi))
#: default command limits: joint velocity (rad/s) or unit-inertia torque (rad/s^2)
CONTROL_LIMITS = {"velocity": 2 * math.pi, "torque": 100.0}


@dataclass(frozen=True)
class HoleReacherConfig:
    """Every constant of the hole reacher (see the module docstring for the two presets)."""

    n_links: int = 5
    link_length: float = 1.0
    dt: float = 0.01
    n_steps: int = 200
    control: Literal["torque", "velocity"] = "velocity"
    kp: float = 100.0
    kd: float = 20.0
    max_action: float | None = None  # None: 2 pi (velocity) or 100 (torque)
    hole_x: float | None = 2.0
    hole_width: float | None = 0.2
    hole_depth: float = 1.0
    depth_noise: tuple[float, float] | None = None
    random_start: bool = False
    goal_y: float | None = -0.1
    reward: Literal["dense", "sparse", "fancy"] = "dense"
    collision_samples: int | None = None
    joint_limit: float = math.pi
    n_basis: int = 3
    n_zero_basis: int = 0
    zero_start: bool = True
    weight_scale: float = 1.0
    mp_velocity: Literal["analytic", "forward_difference"] = "analytic"
    param_bound: float = 2 * math.pi
    #: whether the step twin clips actions to ``±max_action`` (fancy_gym's HoleReacher does not)
    clip_actions: bool = True

    def __post_init__(self) -> None:
        if self.max_action is None and self.control in CONTROL_LIMITS:
            object.__setattr__(self, "max_action", CONTROL_LIMITS[self.control])
        _check_config(self)


def _check_config(c: HoleReacherConfig) -> None:
    def bad(name: str, expected: str) -> ValueError:
        return ValueError(f"hole reacher: {name} must be {expected}, got {getattr(c, name)!r}")

    for name in ("n_links", "n_steps", "n_basis"):
        v = getattr(c, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise bad(name, "a positive int")
    if isinstance(c.n_zero_basis, bool) or not isinstance(c.n_zero_basis, int) or c.n_zero_basis < 0:
        raise bad("n_zero_basis", "an int >= 0")
    for name in ("link_length", "dt", "max_action", "hole_depth", "joint_limit", "param_bound"):
        v = getattr(c, name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
            raise bad(name, "a finite positive number")
    for name in ("kp", "kd"):
        v = getattr(c, name)
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise bad(name, "a finite number >= 0")
    if c.control not in ("torque", "velocity"):
        raise bad("control", "'torque' or 'velocity'")
    if c.reward not in ("dense", "sparse", "fancy"):
        raise bad("reward", "'dense', 'sparse' or 'fancy'")
    if c.mp_velocity not in ("analytic", "forward_difference"):
        raise bad("mp_velocity", "'analytic' or 'forward_difference'")
    if c.hole_width is not None and not (math.isfinite(c.hole_width) and c.hole_width > 0):
        raise bad("hole_width", "None (random) or a finite positive number")
    if c.hole_x is not None and not math.isfinite(c.hole_x):
        raise bad("hole_x", "None (random) or a finite number")
    if c.goal_y is not None and not math.isfinite(c.goal_y):
        raise bad("goal_y", "None (the hole floor) or a finite number")
    if c.depth_noise is not None:
        lo, hi = c.depth_noise
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise bad("depth_noise", "None or (low, high) with 0 < low <= high")
    if c.collision_samples is not None and (not isinstance(c.collision_samples, int) or c.collision_samples < 2):
        raise bad("collision_samples", "None (continuous) or an int >= 2")
    for name in ("random_start", "zero_start", "clip_actions"):
        if not isinstance(getattr(c, name), bool):
            raise bad(name, "a bool")


THESIS = HoleReacherConfig()
FANCY = HoleReacherConfig(
    control="velocity",
    kp=0.0,
    kd=0.0,
    max_action=FANCY_MAX_VELOCITY,
    hole_x=None,
    hole_width=None,
    hole_depth=1.0,
    random_start=True,
    goal_y=None,
    reward="fancy",
    collision_samples=100,
    n_basis=5,
    n_zero_basis=1,
    zero_start=False,
    weight_scale=2.0,
    mp_velocity="forward_difference",
    param_bound=1e6,  # fancy_gym's bound is +-inf; ours must be finite
    clip_actions=False,  # fancy_gym's step env executes out-of-range velocities as given
)
_PRESETS = {"thesis": THESIS, "fancy": FANCY}
NOISY_DEPTH = (0.98, 1.02)


def make_config(
    config: str | HoleReacherConfig = "thesis", noisy: bool | None = None, **overrides: Any
) -> HoleReacherConfig:
    """A preset (``"thesis"``/``"fancy"`` or a config) with keyword overrides of its fields.

    ``noisy=True`` sets ``depth_noise=(0.98, 1.02)``; ``noisy=False`` removes the noise.
    Unknown keywords raise ``TypeError`` listing the allowed ones.
    """
    if isinstance(config, HoleReacherConfig):
        base = config
    elif config in _PRESETS:
        base = _PRESETS[config]
    else:
        raise ValueError(f"config must be one of {sorted(_PRESETS)} or a HoleReacherConfig, got {config!r}")
    fields = {f.name for f in dataclasses.fields(HoleReacherConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        said = ", ".join(f"unexpected keyword argument {u!r}" for u in unknown)  # Python's wording (torchrl)
        raise TypeError(f"hole reacher: {said}; allowed: {sorted(fields | {'config', 'noisy'})}")
    if noisy is not None:
        if not isinstance(noisy, bool):
            raise ValueError(f"noisy must be a bool, got {noisy!r}")
        overrides.setdefault("depth_noise", NOISY_DEPTH if noisy else None)
    if "control" in overrides and "max_action" not in overrides and base.max_action == CONTROL_LIMITS.get(base.control):
        overrides["max_action"] = None  # re-resolve the default limit for the new control mode
    if "depth_noise" in overrides and overrides["depth_noise"] is not None:
        overrides["depth_noise"] = tuple(float(v) for v in overrides["depth_noise"])
    return dataclasses.replace(base, **overrides)


Context = dict[str, np.ndarray]


class HoleReacherModel(EpisodicModel):
    """Vectorised physics, collisions, reward and rendering of the hole reacher (an :class:`EpisodicModel`).

    Batched arrays carry leading dims ``(...)`` (``(K, T)`` in ProMP rollouts, ``(1,)`` in the
    step twin); context entries are broadcast to them by :meth:`broadcast`. The multi-arm task
    subclasses it and overrides the task hooks — :meth:`sample_context`, :attr:`deterministic`,
    :meth:`joints`, :meth:`collisions`, :meth:`reward`, :meth:`ee_height`, :meth:`final_metrics`;
    the episode pipeline (:meth:`rollout`, the step twin, rendering) is shared.
    """

    def __init__(self, config: HoleReacherConfig, n_arms: int = 1) -> None:
        self.cfg = config
        self.n_arms = n_arms
        self.n_dof = config.n_links * n_arms
        self.link_lengths = np.full(config.n_links, float(config.link_length))
        self.reach = config.n_links * config.link_length
        self.promp = ProMP(
            self.n_dof,
            config.n_basis,
            config.n_steps,
            config.dt,
            zero_start=config.zero_start,
            n_zero_basis=config.n_zero_basis,
            weight_scale=config.weight_scale,
            velocity=config.mp_velocity,
        )
        self.controller: Controller
        if config.control == "torque":
            self.controller = PDController(config.kp, config.kd, limit=config.max_action)
        else:
            self.controller = VelocityController(limit=config.max_action)
        self.param_dim = self.promp.param_dim
        self.param_bound = config.param_bound
        self.n_steps = config.n_steps
        self.render_fps = round(1 / config.dt / 5)
        self.context_space = self._context_space()

    # ------------------------------------------------------------------ context
    def sample_context(self, rng: np.random.Generator) -> dict[str, Any]:
        """One episode's context, drawn in fancy_gym's order: width, sign, |x|, start angle, depth."""
        c = self.cfg
        width = rng.uniform(0.15, 0.5) if c.hole_width is None else c.hole_width
        if c.hole_x is None:
            sign = (-1, 1)[rng.integers(0, 2)]  # the same stream as rng.choice([-1, 1]), 5x cheaper
            hole_x = sign * rng.uniform(width / 2, 3.5)
        else:
            hole_x = c.hole_x
        q0 = np.zeros(c.n_links)
        q0[0] = rng.uniform(np.pi / 4, 3 * np.pi / 4) if c.random_start else np.pi / 2
        depth = c.hole_depth if c.depth_noise is None else rng.uniform(*c.depth_noise)
        goal_y = -depth if c.goal_y is None else c.goal_y
        return {
            "hole_x": float(hole_x),
            "hole_width": float(width),
            "hole_depth": float(depth),
            "goal": np.array([hole_x, goal_y], dtype=np.float64),
            "q0": q0,
        }

    @property
    def deterministic(self) -> bool:
        """Whether :meth:`sample_context` draws nothing (fixed hole and start, no depth noise)."""
        c = self.cfg
        return c.hole_x is not None and c.hole_width is not None and c.depth_noise is None and not c.random_start

    def contexts(self, rngs: Sequence[np.random.Generator]) -> Context:
        """Contexts of K episodes, stacked ``(K, ...)``; row k drawn from ``rngs[k]`` only."""
        if self.deterministic:
            one = self.sample_context(None)  # type: ignore[arg-type]
            return {k: np.repeat(np.asarray(v, dtype=np.float64)[None], len(rngs), axis=0) for k, v in one.items()}
        ctxs = [self.sample_context(r) for r in rngs]
        return {k: np.stack([np.asarray(c[k], dtype=np.float64) for c in ctxs]) for k in ctxs[0]}

    @staticmethod
    def broadcast(ctx: Context, n_extra: int) -> Context:
        """Insert ``n_extra`` singleton axes after the episode axis of every context entry."""
        return {k: v.reshape(v.shape[:1] + (1,) * n_extra + v.shape[1:]) for k, v in ctx.items()}

    # ------------------------------------------------------------------ physics
    def joints(self, q: np.ndarray, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions ``(..., n_links+1, 2)`` and absolute link angles ``(..., n_links)``."""
        return planar.forward_kinematics(q, self.link_lengths, return_angles=True)

    def collisions(self, joints: np.ndarray, angles: np.ndarray, q: np.ndarray, ctx: Context) -> dict[str, np.ndarray]:
        """Boolean ``(...)`` flags: soil (ground/hole walls), self-collision, joint limits."""
        c = self.cfg
        return {
            "soil_collision": planar.soil_collision(
                joints, ctx["hole_x"], ctx["hole_width"], ctx["hole_depth"], c.collision_samples
            ),
            "self_collision": planar.self_collision(joints, angles),
            "joint_limit": planar.joint_limit_violation(q, -c.joint_limit, c.joint_limit),
        }

    # ------------------------------------------------------------------ reward
    def reward(
        self, joints: np.ndarray, u: np.ndarray, u_prev: np.ndarray, collided: np.ndarray, terminal: np.ndarray,
        ctx: Context,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Per-step reward and success flag ``(...)`` (success only meaningful at terminal steps)."""
        c = self.cfg
        ee = joints[..., -1, :]
        gx, gy = ctx["goal"][..., 0], ctx["goal"][..., 1]
        dist_sq = (ee[..., 0] - gx) ** 2 + (ee[..., 1] - gy) ** 2
        dist = np.sqrt(dist_sq)
        if c.reward == "fancy":
            acc = (u - u_prev) / c.dt
            r = -5e-8 * planar.sum_sq(acc) + np.where(terminal, -dist_sq - 100.0 * collided, 0.0)
            success = terminal & ~collided & (dist < 0.005)
            return r, success
        y = ee[..., 1]
        near = np.exp(-dist)
        task = np.where(terminal, np.where(collided, 0.25, 1.0) * near, np.where(y >= 0, near, 1.0 - y))
        cost = planar.sum_sq(u)
        r = task - 0.01 * cost if c.reward == "dense" else np.where(terminal, task, 0.0) - 0.001 * cost
        inside = (np.abs(ee[..., 0] - ctx["hole_x"]) < 0.5 * ctx["hole_width"]) & (y < 0)
        return r, terminal & ~collided & inside

    def ee_height(self, joints: np.ndarray) -> np.ndarray:
        """End-effector height ``(...)`` (the mean over arms for several arms)."""
        return joints[..., -1, 1]

    def final_metrics(self, joints: np.ndarray, ctx: Context) -> dict[str, np.ndarray]:
        """Metrics of the final state, joints ``(K, n_links+1, 2)``."""
        ee = joints[..., -1, :]
        return {
            "final_goal_dist": np.linalg.norm(ee - ctx["goal"], axis=-1),
            "final_ee_x": ee[..., 0],
            "final_ee_y": ee[..., 1],
        }

    # ------------------------------------------------------------------ episodes
    #: time steps per kinematics/collision chunk of :meth:`rollout`
    chunk = 40

    def _checked_kinematics(self, q: np.ndarray, bctx: Context) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Joints ``(K, T, ...)`` and collision flags ``(K, T)``, skipping rows after their first collision."""
        k, t_max = q.shape[:2]
        joints: np.ndarray | None = None
        flags: dict[str, np.ndarray] = {}
        active = np.arange(k)
        for t0 in range(0, t_max, self.chunk):
            sl = slice(t0, min(t0 + self.chunk, t_max))
            rows: slice | np.ndarray = slice(None) if active.size == k else active  # views while all are active
            sub_ctx = bctx if active.size == k else {key: v[active] for key, v in bctx.items()}
            q_chunk = q[rows, sl]
            j, angles = self.joints(q_chunk, sub_ctx)
            f = self.collisions(j, angles, q_chunk, sub_ctx)
            if joints is None:
                joints = np.zeros((k, t_max) + j.shape[2:])
                flags = {name: np.zeros((k, t_max), dtype=bool) for name in f}
            joints[rows, sl] = j
            for name, v in f.items():
                flags[name][rows, sl] = v
            done = functools.reduce(np.logical_or, f.values()).any(axis=1)
            active = active[~done]
            if active.size == 0:
                break
        assert joints is not None
        return joints, flags

    def rollout(
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> dict[str, np.ndarray]:
        """K ProMP episodes at once, vectorised over K and time.

        The arm does not react to collisions, so the whole joint trajectory is computed first;
        kinematics and collision checks then run in time chunks over the rows that have not
        collided yet, and everything after a row's first collision is masked. Joint positions
        after the end of an episode are left at zero.
        """
        c = self.cfg
        k, t_max = params.shape[0], c.n_steps
        ctx = self.contexts(rngs)
        des_pos, des_vel = self.promp.trajectory(params, ctx["q0"])
        q, qd, u = planar.track(ctx["q0"], des_pos, des_vel, c.dt, c.control, self.controller)
        bctx = self.broadcast(ctx, 1)
        joints, flags = self._checked_kinematics(q, bctx)
        collided = functools.reduce(np.logical_or, flags.values())
        hit = collided.any(axis=1)
        length = np.where(hit, collided.argmax(axis=1) + 1, t_max)
        steps = np.arange(t_max)
        terminal = steps[None, :] == (length - 1)[:, None]
        alive = steps[None, :] < length[:, None]
        u_prev = np.concatenate((np.zeros((k, 1, self.n_dof)), u[:, :-1]), axis=1)
        r, success = self.reward(joints, u, u_prev, collided, terminal, bctx)
        r = np.where(alive, r, 0.0)
        rows, last = np.arange(k), length - 1
        out: dict[str, np.ndarray] = {
            "return": r.sum(axis=1),
            "is_success": success[rows, last],
            "length": length.astype(np.int64),
            "collision": hit,
        }
        out.update({name: f[rows, last] for name, f in flags.items()})
        out.update(self.final_metrics(joints[rows, last], ctx))
        out["max_depth"] = np.maximum(0.0, -np.min(np.where(alive, self.ee_height(joints), np.inf), axis=1))
        out["action_cost"] = np.where(alive, planar.sum_sq(u), 0.0).sum(axis=1)
        if return_trajectories:
            nan_after = ~alive
            out.update(
                des_pos=des_pos,
                des_vel=des_vel,
                pos=q,
                vel=qd,
                action=u,
                joints=joints,
                step_reward=np.where(nan_after, np.nan, r),
            )
        return out

    # ------------------------------------------------------------------ contexts (observed)
    def _context_space(self) -> gym.spaces.Box | None:
        """fancy_gym's tasks observe their context (even a fixed one); the thesis's fixed task does not."""
        c = self.cfg
        if not (c.reward == "fancy" or c.random_start or c.hole_x is None or c.hole_width is None):
            return None
        n = c.n_links
        lo: list[float] = []
        hi: list[float] = []
        if c.random_start:  # cos, sin of the start angles and the (zero) start velocities
            lo += [-1.0] * (2 * n) + [-np.inf] * n
            hi += [1.0] * (2 * n) + [np.inf] * n
        if c.hole_width is None:
            lo, hi = lo + [0.0], hi + [np.inf]
        lo, hi = lo + [-np.inf] * 2, hi + [np.inf] * 2  # end-effector minus goal
        return gym.spaces.Box(np.array(lo, np.float32), np.array(hi, np.float32), dtype=np.float32)

    def context_observation(self, seeds: np.ndarray) -> np.ndarray:
        """fancy_gym's context: its HoleReacher observation at reset under its MP wrapper's context mask.

        ``[cos q0, sin q0, qd0 (= 0)]`` if the start angle is random, the hole width if it is random,
        and the end-effector position minus the goal (which holds the hole's position) — in that order.
        """
        c = self.cfg
        ctx = self.contexts([np.random.default_rng(int(s)) for s in seeds])
        q0 = ctx["q0"]
        ee = self.joints(q0, ctx)[0][:, -1]
        parts = []
        if c.random_start:
            parts += [np.cos(q0), np.sin(q0), np.zeros_like(q0)]
        if c.hole_width is None:
            parts.append(ctx["hole_width"][:, None])
        parts.append(ee - ctx["goal"])
        return np.concatenate(parts, axis=1).astype(np.float32)

    # ------------------------------------------------------------------ rendering
    def renderer(self, ctx: dict[str, Any], size: tuple[int, int]) -> Any:
        """A :class:`~episodic_envs.rendering.PlanarArmRenderer` of one episode's context (unstacked)."""
        from episodic_envs.rendering import PlanarArmRenderer

        goals = np.asarray(ctx["goal"]).reshape(-1, 2)
        bases = np.asarray(ctx.get("bases", np.zeros((1, 2)))).reshape(-1, 2)
        return PlanarArmRenderer(ctx["hole_x"], ctx["hole_width"], ctx["hole_depth"], goals, bases, self.reach, size)

    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        out = self.rollout(params[None], [np.random.default_rng(seed)], return_trajectories=True)
        ctx = self.contexts([np.random.default_rng(seed)])
        renderer = self.renderer({k: v[0] for k, v in ctx.items()}, size)
        length = int(out["length"][0])
        q0_joints = self.joints(ctx["q0"], ctx)[0][0]
        frames = [renderer.frame(q0_joints, "t = 0")]
        steps = list(range(every - 1, length, every))
        if not steps or steps[-1] != length - 1:
            steps.append(length - 1)
        for i in steps:
            collided = bool(out["collision"][0]) and i == length - 1
            frames.append(renderer.frame(out["joints"][0, i], f"t = {i + 1}", collided))
        return frames

    # ------------------------------------------------------------------ step-based twin
    def step_spaces(self) -> tuple[gym.spaces.Box, gym.spaces.Box]:
        """Observation ``[q, qd, t / n_steps]`` (float32) and joint commands ``±max_action`` (float32)."""
        n, bound = self.n_dof, np.float32(self.cfg.max_action)
        high = np.concatenate((np.full(2 * n, np.inf), [1.0])).astype(np.float32)
        low = np.concatenate((np.full(2 * n, -np.inf), [0.0])).astype(np.float32)
        return gym.spaces.Box(low, high, dtype=np.float32), gym.spaces.Box(-bound, bound, (n,), np.float32)

    def start_episode(self, rng: np.random.Generator) -> HoleReacherEpisode:
        return HoleReacherEpisode(self, rng)


class HoleReacherEpisode(StepEpisode):
    """One step-based episode of a :class:`HoleReacherModel`: the arm state ``q``, ``qd`` ``(1, n_dof)``,
    the previous command, the step count ``t`` and the context (drawn from ``rng`` in fancy_gym's order)."""

    def __init__(self, model: HoleReacherModel, rng: np.random.Generator) -> None:
        self.model = model
        self.ctx = model.contexts([rng])
        self.q = self.ctx["q0"].copy()
        self.qd = np.zeros_like(self.q)
        self.u_prev = np.zeros_like(self.q)
        self.t = 0
        self.renderer: Any = None

    def observation(self) -> np.ndarray:
        return np.concatenate((self.q[0], self.qd[0], [self.t / self.model.cfg.n_steps])).astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[float, bool, bool, dict[str, Any]]:
        model, c = self.model, self.model.cfg
        u = (np.clip(action, -c.max_action, c.max_action) if c.clip_actions else action)[None]
        self.q, self.qd = planar.integrate(self.q, self.qd, u, c.dt, c.control)
        joints, angles = model.joints(self.q, self.ctx)
        flags = model.collisions(joints, angles, self.q, self.ctx)
        collided = functools.reduce(np.logical_or, flags.values())
        self.t += 1
        last = self.t >= c.n_steps
        terminal = collided | last
        r, success = model.reward(joints, u, self.u_prev, collided, terminal, self.ctx)
        self.u_prev = u
        info: dict[str, Any] = {"is_success": bool(success[0]), "collision": bool(collided[0])}
        info.update({k: bool(v[0]) for k, v in flags.items()})
        return float(r[0]), bool(collided[0]), bool(last and not collided[0]), info

    def render(self, size: tuple[int, int]) -> np.ndarray:
        if self.renderer is None:
            self.renderer = self.model.renderer({k: v[0] for k, v in self.ctx.items()}, size)
        joints = self.model.joints(self.q, self.ctx)[0][0]
        return self.renderer.frame(joints, f"t = {self.t}")


class HoleReacherProMPEnv(BlackBoxEnv):
    """Hole reacher as a black-box ProMP task: one ``step`` = one 200-step episode.

    ## Description
    A planar arm of ``n_links`` links (1 m each, base at the origin) starts upright and must reach
    into a hole in the ground without touching the ground, the hole's walls or itself. The action is
    the ProMP weight vector; a controller executes the resulting joint trajectory.

    ## Action Space
    ``Box(-B, B, (n_links * n_basis,), float64)`` with ``B = param_bound`` (thesis: 2 pi, 15
    parameters; fancy: 1e6, 25 parameters). Layout DoF-major: ``params[d*n_basis:(d+1)*n_basis]``
    are the weights of joint ``d`` (joint angle offsets in rad, times ``weight_scale``). Values
    beyond ``±B`` are clipped.

    ## Observation Space
    ``Box(-1, 1, (1,))``, always 0, when the hole and the start are fixed (``thesis``; depth noise
    is not observed). With a random context (random start angle, hole width or position) or the
    ``fancy`` reward, the context is observed as fancy_gym's black-box wrapper does (its
    HoleReacher observation at reset, under its MP wrapper's context mask): ``[cos q0, sin q0,
    qd0]`` (``random_start``), the hole width (random width), and the end-effector minus the goal,
    float32 (``fancy``: 18 values; with hole and start fixed: 2). ``reset`` draws the episode and
    observes it; ``step`` then runs that episode; ``context_observation(seeds)`` gives the
    observations of ``evaluate``'s episodes.

    ## Rewards
    ``thesis`` (App. B.5.1), with d_g the distance of the end-effector to the goal and
    tau_t = sum of squared commands: R_task = c exp(-d_g) at the final or colliding step
    (c = 0.25 after a collision, else 1), exp(-d_g) above ground, 1 + |y_ee| below ground.
    ``dense``: r_t = R_task - 0.01 tau_t; ``sparse``: r_t = -0.001 tau_t plus R_task at the final step.
    ``fancy``: -5e-8 sum(acc^2) per step and -|ee - goal|^2 - 100 [collision] at the final step.
    The return is the sum over executed steps.

    ## Starting State
    Upright (q0 = [pi/2, 0, ...], at rest); ``random_start``: q0[0] ~ U(pi/4, 3 pi/4).

    ## Episode End
    After ``n_steps`` steps or at the first collision (soil, self, or a joint beyond ±pi — a
    physically invalid pose is treated as a collision and gets the collision penalty).

    ## Arguments
    ``config="thesis"|"fancy"``, ``reward="dense"|"sparse"|"fancy"``, ``noisy`` (depth ~ U(0.98,
    1.02)), any :class:`HoleReacherConfig` field, ``render_mode="rgb_array"``,
    ``return_trajectories`` (``info["trajectories"]``).

    Info / ``evaluate`` keys: ``return``, ``is_success`` (thesis: no collision and the end-effector
    inside the hole below ground at the end; fancy: within 5 mm of the goal), ``length``,
    ``collision``, ``soil_collision``, ``self_collision``, ``joint_limit``, ``final_goal_dist``,
    ``final_ee_x``, ``final_ee_y``, ``max_depth``, ``action_cost``, ``episode_seed``.

    ## Example
    >>> import gymnasium as gym, numpy as np, registry
    >>> env = gym.make("pszoo/HoleReacherProMP-v0", reward="sparse", noisy=True)
    >>> out = env.unwrapped.evaluate(np.zeros((64, 15)), seeds=0)
    >>> out["return"].shape
    (64,)
    """

    def __init__(
        self,
        config: str | HoleReacherConfig = "thesis",
        noisy: bool | None = None,
        render_mode: str | None = None,
        return_trajectories: bool = False,
        **overrides: Any,
    ) -> None:
        model = HoleReacherModel(make_config(config, noisy=noisy, **overrides))
        super().__init__(model, render_mode=render_mode, return_trajectories=return_trajectories)


class HoleReacherEnv(StepEnv):
    """Step-based twin of :class:`HoleReacherProMPEnv`: one control step per ``step``.

    ## Description
    The same arm, hole, physics, collisions and reward as the ProMP version; the agent outputs the
    joint command directly (thesis 5.5.2: step-based RL with proprioceptive observations).

    ## Action Space
    ``Box(-max_action, max_action, (n_links,), float32)``: joint velocity commands (|a| <= 2 pi;
    with ``control="torque"`` joint torques, |u| <= 100). Actions are clipped to the bounds
    (``clip_actions=True``), except under ``config="fancy"``, which executes them as given, as
    fancy_gym's HoleReacher does (its reward then sees the out-of-range command too).

    ## Observation Space
    ``Box((2 n_links + 1,), float32)``: joint angles, joint velocities, normalised time t / n_steps.

    ## Rewards
    The per-step reward of the ProMP version (the final-step terms at collision or the last step).

    ## Starting State
    As the ProMP version (context drawn from ``np_random`` in the same order).

    ## Episode End
    ``terminated`` at a collision (soil, self, joint limit); ``truncated`` after ``n_steps`` steps.

    ## Arguments
    Same as :class:`HoleReacherProMPEnv` (ProMP fields are ignored).

    ## Example
    >>> import gymnasium as gym, registry
    >>> env = gym.make("pszoo/HoleReacher-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (11,)
    """

    def __init__(
        self,
        config: str | HoleReacherConfig = "thesis",
        noisy: bool | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        super().__init__(HoleReacherModel(make_config(config, noisy=noisy, **overrides)), render_mode=render_mode)
