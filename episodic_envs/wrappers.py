"""Turn a Gymnasium MuJoCo env into its ProMP black-box version (bring your own env).

:class:`ProMPWrapper` takes any Gymnasium env whose unwrapped object exposes MuJoCo ``model`` and
``data`` (every ``gymnasium.envs.mujoco`` env does). Per episode it resets the inner env with a
seed drawn from the episode's generator, reads the start position of the controlled joints,
builds the ProMP trajectory relative to it (exact zero start), and tracks it with a controller
whose output is clipped to the inner env's action space; the return is the sum of the inner
rewards and the episode ends at the inner env's ``terminated`` or after ``n_steps`` steps.
Episodes run one after the other on one inner env (the physics is MuJoCo's, so there is nothing
to vectorise in numpy), which keeps ``evaluate`` row k identical to ``step``.

``make_reacher_promp`` is the registered ``pszoo/ReacherProMP-v0``: Gymnasium's Reacher-v5 with
a 2-DoF ProMP (5 basis per joint, 10 parameters) and PD tracking.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.controllers import Controller, PDController, PositionController, VelocityController
from episodic_envs.model import EpisodicModel
from episodic_envs.mujoco_gl import ensure_backend
from episodic_envs.promp import ProMP

__all__ = ["GymnasiumEnvModel", "ProMPWrapper", "make_reacher_promp"]

SuccessFn = Callable[[gym.Env, Mapping[str, Any]], bool]
MetricsFn = Callable[[gym.Env, Mapping[str, Any]], Mapping[str, float]]


class GymnasiumEnvModel(EpisodicModel):
    """A Gymnasium MuJoCo env as an episodic model: ProMP tracking on the inner env (no step twin).

    Args:
        env_id: Gymnasium id of the inner env (made with ``env_kwargs``).
        joints: names of the controlled joints (default: the joints the actuators drive, in
            actuator order); one ProMP DoF per joint.
        n_basis: basis functions per joint; ``param_dim = n_basis * len(joints)``, DoF-major.
        controller: ``"pd"`` (torque actuators), ``"position"`` or ``"velocity"``.
        kp, kd: PD gains (scalar or per joint).
        n_steps: episode length (default: the inner env's ``max_episode_steps``).
        param_bound: bound of every weight (joint-angle offsets in rad).
        success_fn, metrics_fn: ``f(inner_env, last_info)`` at the end of an episode.

    Rendering uses the inner env's own renderer (its size from ``env_kwargs``, e.g. ``width``/``height``).
    """

    def __init__(
        self,
        env_id: str,
        joints: Sequence[str] | None = None,
        n_basis: int = 5,
        controller: Literal["pd", "position", "velocity"] = "pd",
        kp: float | np.ndarray = 1.0,
        kd: float | np.ndarray = 0.1,
        n_steps: int | None = None,
        param_bound: float = np.pi,
        success_fn: SuccessFn | None = None,
        metrics_fn: MetricsFn | None = None,
        env_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self._env = gym.make(env_id, **self.env_kwargs)
        inner = self._env.unwrapped
        if not hasattr(inner, "model") or not hasattr(inner, "data"):
            raise ValueError(f"{env_id!r} is not a MuJoCo env (its unwrapped env has no model/data)")
        model = inner.model
        if joints is None:
            joint_ids = [int(j) for j in model.actuator_trnid[:, 0]]
        else:
            names = [model.joint(i).name for i in range(model.njnt)]
            unknown = [j for j in joints if j not in names]
            if unknown:
                raise ValueError(f"{env_id!r}: unknown joint(s) {unknown}; known: {names}")
            joint_ids = [names.index(j) for j in joints]
        self.joint_names = [model.joint(i).name for i in joint_ids]
        self._qpos_adr = np.array([model.jnt_qposadr[i] for i in joint_ids])
        self._qvel_adr = np.array([model.jnt_dofadr[i] for i in joint_ids])
        space = self._env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (len(joint_ids),):
            raise ValueError(
                f"{env_id!r}: the action space must be a Box with one entry per controlled joint "
                f"({len(joint_ids)}), got {space}"
            )
        self._low, self._high = space.low.astype(np.float64), space.high.astype(np.float64)
        if n_steps is None:
            n_steps = self._env.spec.max_episode_steps if self._env.spec is not None else None
        if n_steps is None:
            raise ValueError(f"{env_id!r} has no max_episode_steps; pass n_steps")
        self.n_steps = int(n_steps)
        self.dt = float(inner.dt)
        self.promp = ProMP(len(joint_ids), n_basis, self.n_steps, self.dt, zero_start=True)
        controllers: dict[str, Callable[[], Controller]] = {
            "pd": lambda: PDController(kp, kd),
            "position": PositionController,
            "velocity": VelocityController,
        }
        if controller not in controllers:
            raise ValueError(f"controller must be one of {sorted(controllers)}, got {controller!r}")
        self.controller = controllers[controller]()
        self.success_fn = success_fn
        self.metrics_fn = metrics_fn
        self.render_fps = round(1 / self.dt)
        self.param_dim = self.promp.param_dim
        self.param_bound = param_bound

    def _episode(
        self, env: gym.Env, weights: np.ndarray, rng: np.random.Generator, frames: list | None = None, every: int = 1
    ) -> dict[str, Any]:
        inner = env.unwrapped
        env.reset(seed=int(rng.integers(2**31 - 1)))
        q0 = inner.data.qpos[self._qpos_adr].copy()
        des_pos, des_vel = self.promp.trajectory(weights[None], q0)
        n = len(q0)
        pos, vel, act = (np.full((self.n_steps, n), np.nan) for _ in range(3))
        total, info, length, terminated = 0.0, {}, 0, False
        if frames is not None:
            frames.append(env.render())
        for t in range(self.n_steps):
            q, qd = inner.data.qpos[self._qpos_adr], inner.data.qvel[self._qvel_adr]
            u = np.clip(self.controller(q, qd, des_pos[0, t], des_vel[0, t]), self._low, self._high)
            _, r, terminated, _, info = inner.step(u)
            total += float(r)
            length = t + 1
            pos[t], vel[t], act[t] = inner.data.qpos[self._qpos_adr], inner.data.qvel[self._qvel_adr], u
            if frames is not None and (length % every == 0 or terminated or length == self.n_steps):
                frames.append(env.render())
            if terminated:
                break
        if not np.isfinite(total):  # simulator blow-up: documented penalty instead of NaN
            total = -1e6
        out: dict[str, Any] = {
            "return": total,
            "length": length,
            "is_success": bool(self.success_fn(inner, info)) if self.success_fn else False,
            "terminated": bool(terminated),
        }
        if self.metrics_fn is not None:
            out.update({k: float(v) for k, v in self.metrics_fn(inner, info).items()})
        out["_traj"] = {"des_pos": des_pos[0], "des_vel": des_vel[0], "pos": pos, "vel": vel, "action": act}
        return out

    def rollout(
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> dict[str, np.ndarray]:
        episodes = [self._episode(self._env, p, r) for p, r in zip(params, rngs)]
        out = {
            k: np.array([e[k] for e in episodes], dtype=np.int64 if k == "length" else None)
            for k in episodes[0]
            if k != "_traj"
        }
        if return_trajectories:
            out.update({k: np.stack([e["_traj"][k] for e in episodes]) for k in episodes[0]["_traj"]})
        return out

    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        ensure_backend()  # Gymnasium's MuJoCo renderer reads MUJOCO_GL when it creates its context
        env = gym.make(self.env_id, render_mode="rgb_array", **self.env_kwargs)
        try:
            frames: list[np.ndarray] = []
            self._episode(env, params, np.random.default_rng(seed), frames, every)
        finally:
            env.close()
        return [np.asarray(f, dtype=np.uint8) for f in frames]

    def close(self) -> None:
        self._env.close()


class ProMPWrapper(BlackBoxEnv):
    """ProMP black-box version of a Gymnasium MuJoCo env: :class:`BlackBoxEnv` over a :class:`GymnasiumEnvModel`.

    Takes the model's arguments (``env_id, joints, n_basis, controller, kp, kd, n_steps, param_bound,
    success_fn, metrics_fn, env_kwargs``) plus ``render_mode`` and ``return_trajectories``.
    """

    def __init__(
        self, env_id: str, *args: Any, render_mode: str | None = None, return_trajectories: bool = False, **kwargs: Any
    ) -> None:
        model = GymnasiumEnvModel(env_id, *args, **kwargs)
        super().__init__(model, render_mode=render_mode, return_trajectories=return_trajectories)


def _reacher_distance(env: gym.Env, info: Mapping[str, Any]) -> float:
    return float(np.linalg.norm(env.get_body_com("fingertip") - env.get_body_com("target")))


#: Reacher success radius in metres (the target sphere's size is 0.009 m).
REACHER_SUCCESS_RADIUS = 0.02


def make_reacher_promp(**kwargs: Any) -> ProMPWrapper:
    """``pszoo/ReacherProMP-v0``: Reacher-v5 behind :class:`ProMPWrapper` (10 parameters).

    Success: fingertip within 2 cm of the target at the end. Metric ``final_distance``. Keyword
    arguments override the wrapper's (e.g. ``n_basis``, ``kp``, ``kd``, ``env_kwargs``).
    """
    defaults: dict[str, Any] = dict(
        n_basis=5,
        controller="pd",
        kp=2.0,
        kd=0.1,
        param_bound=np.pi,
        success_fn=lambda env, info: _reacher_distance(env, info) < REACHER_SUCCESS_RADIUS,
        metrics_fn=lambda env, info: {"final_distance": _reacher_distance(env, info)},
    )
    allowed = set(inspect.signature(GymnasiumEnvModel.__init__).parameters) - {"self", "env_id"}
    allowed |= {"render_mode", "return_trajectories"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise TypeError(f"make_reacher_promp: unknown keyword argument(s) {unknown}; allowed: {sorted(allowed)}")
    return ProMPWrapper("Reacher-v5", **{**defaults, **kwargs})
