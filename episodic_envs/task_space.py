"""Task-space ProMPs: the ProMP black-box wrapper for gymnasium-robotics' mocap-driven Fetch robot.

:class:`~episodic_envs.wrappers.ProMPWrapper` puts one ProMP DoF on each actuated *joint* of a
Gymnasium MuJoCo env. Fetch has no joint actuators: gymnasium-robotics moves its end effector with
a mocap body welded to the gripper, and the env's action is ``(dx, dy, dz, gripper)`` in ``[-1, 1]``
(``0.05 * (dx, dy, dz)`` m is added to the gripper body's current position to give the mocap
target; the gripper action moves both finger position servos). :class:`FetchTaskSpaceModel` is the
same machinery with the ProMP in task space:

* **DoFs:** the end effector's x, y, z (world frame, metres) and, where the task uses the gripper,
  a fourth DoF that is the gripper action itself. Weights are DoF-major (the
  :class:`~episodic_envs.promp.ProMP` contract), ``n_basis`` per DoF.
* **Zero start:** ``x_d(t) = x_0 + s * sum_i (phi_i(z_t) - phi_i(0)) w_i`` with ``x_0`` the gripper
  body's position after the env's reset, so every parameter vector starts where the robot is, and
  ``w = 0`` holds it there; the gripper DoF starts at action 0 (hold the fingers).
* **Tracking:** at each control step the env's own action ``a = clip((x_d(t) - x) / 0.05, -1, 1)``
  with ``x`` the gripper body's current position: the mocap target is ``x_d(t)``, moved at most
  5 cm per step per axis (gymnasium-robotics' limit); gripper action ``clip(g_d(t), -1, 1)``.
* **Episode:** the env's reset (``reset(seed=...)``: goal and object start as gymnasium-robotics
  draws them), then the env's 50 control steps of 20 physics steps of 2 ms. The control law,
  gymnasium-robotics' ``_set_action`` (mocap from the gripper body's pose, finger servo targets),
  ``mj_step`` and its ``_step_callback`` (blocked fingers held closed; its ``mj_forward`` is
  ``mj_kinematics`` here, whose positions are all that the next step reads of it) run directly on
  the env's ``model``/``data``, without observations, rewards or info per step; the reset is the
  env's own without its observation, and with a fixed reset seed the reset state is kept after the
  first episode and copied back (``mj_copyData``). The states are the same, bit for bit, as
  gymnasium-robotics' own ``env.step`` loop fed the same actions (``tests/test_fetch_tasks.py``
  checks it), and as before that speed work (``tests/test_fetch_golden.py``).

Contexts: ``reset_seed=None`` draws the env's reset seed from each episode's generator (random goals
and object starts; the context observed by contextual learners is the goal and, with an object,
its start x, y); an int fixes it (every episode has the same goal and object start).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from episodic_envs import fetch_compat
from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.model import EpisodicModel
from episodic_envs.mujoco_gl import ensure_backend
from episodic_envs.promp import ProMP

__all__ = ["FetchTaskSpaceModel", "MOCAP_STEP", "TaskSpaceProMPWrapper"]

#: gymnasium-robotics' per-step position scale of the Fetch action (metres per unit action)
MOCAP_STEP = 0.05
#: added to the gripper body's quaternion for the mocap target (gymnasium-robotics' fixed ``rot_ctrl``)
_ROT_CTRL = np.array([1.0, 0.0, 1.0, 0.0])
_RESET_SEED_HIGH = 2**31 - 1


def _islands_off_if_one_tree(model: mujoco.MjModel) -> None:
    """Skip constraint-island discovery where the model has one kinematic tree (FetchReach: the robot;
    the object tasks have a second tree, the object, and keep it). Islands group constraints by the
    trees they act on, so one tree means at most one island and finding it is pure cost: the results
    are bitwise the same (``tests/test_fetch_golden.py``; the hopper's argument in
    :mod:`episodic_envs.tasks.hopper_jump`), about 5 % less CPU per physics step."""
    if model.ntree == 1:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ISLAND)


class FetchTaskSpaceModel(EpisodicModel):
    """Episodic model of a gymnasium-robotics Fetch env with a task-space ProMP (see the module docstring).

    Args:
        env_id: the gymnasium-robotics id (``"FetchPush-v4"``, ...).
        gripper: whether the gripper is a ProMP DoF (otherwise its action is 0).
        n_basis: basis functions per DoF.
        duration_steps: control steps the ProMP phase takes; the final target is held afterwards.
        weight_scale: metres per unit weight of the position DoFs.
        gripper_scale: gripper action per unit weight.
        param_bound: bound of every weight.
        reset_seed: the env's reset seed of every episode, or ``None`` (drawn per episode).
        approach_weight: weight of the closest gripper-object distance in the return (object tasks).
        env_kwargs: constructor arguments of the env (e.g. ``reward_type``; not ``render_mode``).
    """

    n_steps = 50

    def __init__(
        self,
        env_id: str,
        *,
        gripper: bool,
        n_basis: int = 5,
        duration_steps: int = 40,
        weight_scale: float = 0.1,
        gripper_scale: float = 1.0,
        param_bound: float = 10.0,
        reset_seed: int | None = 0,
        approach_weight: float = 0.5,
        env_kwargs: dict[str, Any] | None = None,
    ) -> None:
        fetch_compat.install()
        self.env_kwargs = dict(env_kwargs or {})
        if "render_mode" in self.env_kwargs:
            raise ValueError("env_kwargs: render_mode is set by the black-box env (render_frames), not here")
        if reset_seed is not None and (
            isinstance(reset_seed, bool) or not isinstance(reset_seed, (int, np.integer)) or reset_seed < 0
        ):
            raise ValueError(f"reset_seed must be None or a non-negative int, got {reset_seed!r}")
        if not 1 <= int(duration_steps) <= self.n_steps:
            raise ValueError(f"duration_steps must lie in [1, {self.n_steps}], got {duration_steps!r}")
        for name, v in (("weight_scale", weight_scale), ("gripper_scale", gripper_scale),
                        ("param_bound", param_bound)):  # fmt: skip
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be a finite positive number, got {v!r}")
        self.env_id = env_id
        self._outer = gym.make(env_id, **self.env_kwargs)
        self.env = self._outer.unwrapped
        env = self.env
        self.has_object = bool(env.has_object)
        self.block_gripper = bool(env.block_gripper)
        if gripper and self.block_gripper:
            raise ValueError(f"{env_id}: the gripper is blocked in this task; it cannot be a ProMP DoF")
        self.gripper = bool(gripper)
        self.reset_seed = None if reset_seed is None else int(reset_seed)
        self.approach_weight = float(approach_weight)
        self.distance_threshold = float(env.distance_threshold)
        n_dof = 4 if gripper else 3
        self.control_dt = float(env.dt)
        self.promp = ProMP(n_dof, n_basis, self.n_steps, self.control_dt, zero_start=True,
                           duration=int(duration_steps) * self.control_dt)  # fmt: skip
        self.weight_scale, self.gripper_scale = float(weight_scale), float(gripper_scale)
        self._dof_scale = np.array([weight_scale] * 3 + ([gripper_scale] if gripper else []))
        self.param_dim = self.promp.param_dim
        self.param_bound = float(param_bound)
        self.render_fps = self.step_render_fps = round(1 / self.control_dt)
        if self.reset_seed is None:
            n_ctx = 5 if self.has_object else 3
            self.context_space = gym.spaces.Box(-5.0, 5.0, (n_ctx,), np.float64)
        _islands_off_if_one_tree(env.model)
        self._ids(env.model)
        self._reset_state: tuple[int, mujoco.MjData, np.ndarray] | None = None  # (seed, MjData, goal)

    def _ids(self, model: mujoco.MjModel) -> None:
        self._body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:gripper_link")
        self._grip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
        self._object = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "object0") if self.has_object else -1
        fingers = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"robot0:{s}_gripper_finger_joint")
                   for s in ("l", "r")]  # fmt: skip
        self._finger_qpos = np.array([model.jnt_qposadr[j] for j in fingers])
        # finger servos: gymnasium-robotics' ctrl_set_action (position actuators: target = q + action)
        self._servo = [(i, int(model.jnt_qposadr[model.actuator_trnid[i, 0]]), int(model.actuator_biastype[i]) != 0)
                       for i in range(model.nu)]  # fmt: skip

    # ------------------------------------------------------------------ contexts
    def _episode_reset_seed(self, rng: np.random.Generator) -> int:
        return self.reset_seed if self.reset_seed is not None else int(rng.integers(_RESET_SEED_HIGH))

    def _context(self, env: Any) -> np.ndarray:
        goal = np.asarray(env.goal, dtype=np.float64)
        if not self.has_object:
            return goal.copy()
        return np.concatenate([goal, env.data.site_xpos[self._object][:2]])

    def context_observation(self, seeds: np.ndarray) -> np.ndarray:
        if self.reset_seed is not None:
            raise NotImplementedError(f"{self.env_id} with a fixed reset seed is not contextual")
        out = []
        for s in seeds:
            self.env.reset(seed=self._episode_reset_seed(np.random.default_rng(int(s))))
            out.append(self._context(self.env))
        return np.array(out)

    # ------------------------------------------------------------------ episodes
    def desired(self, weights: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Desired ``(T, n_dof)`` targets of one weight vector from the start position ``x0`` (3,)."""
        w = weights.reshape(self.promp.n_dof, -1) * self._dof_scale[:, None]
        start = np.concatenate([x0, [0.0]]) if self.gripper else x0
        pos, _ = self.promp.trajectory(w.reshape(1, -1), start)
        return pos[0]

    def fit_weights(self, path: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Least-squares weights ``(param_dim,)`` whose targets follow ``path`` ``(T, n_dof)`` (absolute
        positions, and the gripper action) from the start position ``x0`` (3,), for hand-made
        trajectories and initial means; exact where the basis can express ``path``."""
        path = np.asarray(path, dtype=np.float64)
        if path.shape != (self.n_steps, self.promp.n_dof):
            raise ValueError(f"path must have shape ({self.n_steps}, {self.promp.n_dof}), got {path.shape}")
        start = np.concatenate([x0, [0.0]]) if self.gripper else np.asarray(x0, dtype=np.float64)
        w, *_ = np.linalg.lstsq(self.promp.position_basis, path - start, rcond=None)  # (n_basis, n_dof)
        return (w / self._dof_scale).T.reshape(-1)

    def action(self, env: Any, target: np.ndarray) -> np.ndarray:
        """The env action ``(4,)`` that tracks ``target`` (x, y, z[, gripper]) from the current state."""
        a = np.zeros(4)
        a[:3] = np.clip((target[:3] - env.data.xpos[self._body]) / MOCAP_STEP, -1.0, 1.0)
        if self.gripper:
            a[3] = min(max(target[3], -1.0), 1.0)
        return a

    def _reset(self, env: Any, seed: int) -> None:
        """gymnasium-robotics' ``env.reset(seed=seed)`` without its observation and its ``GoalEnv``
        space checks: the env's PRNG seeded, ``_reset_sim`` until it succeeds, ``goal`` sampled — the same
        calls in the same order, so the state and goal are its own bit for bit."""
        gym.Env.reset(env, seed=seed)
        while not env._reset_sim():
            pass
        env.goal = env._sample_goal().copy()

    def _reset_episode(self, env: Any, rng: np.random.Generator) -> None:
        """The episode's reset. With a fixed reset seed every episode starts from the same state, so the
        first reset of :attr:`env` is kept (``MjData`` and goal) and later ones copy it back
        (``mj_copyData``: every field, the warm start included, as that reset left it)."""
        seed = self._episode_reset_seed(rng)
        if env is not self.env or self.reset_seed is None:
            self._reset(env, seed)
            return
        if self._reset_state is None or self._reset_state[0] != seed:
            self._reset(env, seed)
            snapshot = mujoco.MjData(env.model)
            mujoco.mj_copyData(snapshot, env.model, env.data)
            self._reset_state = (seed, snapshot, np.array(env.goal, dtype=np.float64))
            return
        _, snapshot, goal = self._reset_state
        mujoco.mj_copyData(env.data, env.model, snapshot)
        env.goal = goal.copy()

    def _episode(self, env: Any, weights: np.ndarray, rng: np.random.Generator,
                 frames: list | None = None, every: int = 1) -> dict[str, Any]:  # fmt: skip
        """One episode: per control step :meth:`action` and gymnasium-robotics' ``_set_action``,
        ``mj_step`` (``n_substeps``) and ``_step_callback``, written with views into ``MjData`` and
        in-place ufuncs (the same floating-point operations in the same order as :meth:`action` and
        the env's own step; ``tests/test_fetch_golden.py`` holds the results to the bit)."""
        self._reset_episode(env, rng)
        m, d = env.model, env.data
        goal = np.asarray(env.goal, dtype=np.float64).copy()
        ctx = self._context(env)
        body_pos, body_quat = d.xpos[self._body], d.xquat[self._body]  # views: valid across mj_step
        grip_pos = d.site_xpos[self._grip]
        obj_pos = d.site_xpos[self._object] if self.has_object else None
        mocap_pos, mocap_quat = d.mocap_pos[0], d.mocap_quat[0]
        des = self.desired(weights, body_pos.copy())
        pos_des = des[:, :3]
        T, n_sub = self.n_steps, env.n_substeps
        grip, obj, act = np.empty((T, 3)), np.full((T, 3), np.nan), np.zeros((T, 4))
        if self.gripper:  # the gripper action does not depend on the state: all steps at once
            np.clip(des[:, 3], -1.0, 1.0, out=act[:, 3])
        servos = self._servo
        qpos, ctrl = d.qpos, d.ctrl
        fingers = [int(j) for j in self._finger_qpos]
        tmp = np.empty(3)
        if frames is not None:
            frames.append(env.render())
        for t in range(T):
            a = act[t]
            a3 = a[:3]
            np.subtract(pos_des[t], body_pos, out=tmp)  # action(): clip((x_d - x) / 0.05, -1, 1)
            np.divide(tmp, MOCAP_STEP, out=tmp)
            np.minimum(np.maximum(tmp, -1.0, out=a3), 1.0, out=a3)  # np.clip's result, cheaper
            g = 0.0 if self.block_gripper else a[3]  # _set_action: finger servo targets
            for i, adr, servo in servos:
                ctrl[i] = qpos[adr] + g if servo else g
            np.multiply(a3, MOCAP_STEP, out=tmp)  # mocap target: the gripper body's pose + the step
            np.add(body_pos, tmp, out=mocap_pos)
            np.add(body_quat, _ROT_CTRL, out=mocap_quat)
            mujoco.mj_step(m, d, nstep=n_sub)
            if self.block_gripper:  # _step_callback: fingers held closed; its mj_forward's only lasting
                for j in fingers:  # effect is the positions (xpos, site_xpos) the next step reads
                    qpos[j] = 0.0
                mujoco.mj_kinematics(m, d)
            grip[t] = grip_pos
            if obj_pos is not None:
                obj[t] = obj_pos
            if frames is not None and ((t + 1) % every == 0 or t + 1 == T):
                frames.append(env.render())
        achieved = obj[-1] if self.has_object else grip[-1]
        final = float(np.linalg.norm(achieved - goal))
        out: dict[str, Any] = {"final_distance": final, "is_success": final < self.distance_threshold, "length": T}
        ret = -final
        if self.has_object:
            approach = float(np.min(np.linalg.norm(grip - obj, axis=1)))
            out["min_gripper_object_distance"] = approach
            out["object_displacement"] = float(np.linalg.norm(obj[-1] - obj[0]))
            ret -= self.approach_weight * approach
        out["return"] = ret
        out["_traj"] = {"desired": des, "gripper_pos": grip, "object_pos": obj, "action": act,
                        "goal": goal, "context": ctx}  # fmt: skip
        return out

    def rollout(
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> dict[str, np.ndarray]:
        episodes = [self._episode(self.env, p, r) for p, r in zip(params, rngs)]
        out: dict[str, np.ndarray] = {}
        for key in episodes[0]:
            if key == "_traj":
                continue
            dtype = np.int64 if key == "length" else (np.bool_ if key == "is_success" else np.float64)
            out[key] = np.array([e[key] for e in episodes], dtype=dtype)
        if return_trajectories:
            out.update({k: np.stack([e["_traj"][k] for e in episodes]) for k in episodes[0]["_traj"]})
        return out

    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        ensure_backend()
        outer = gym.make(self.env_id, render_mode="rgb_array", width=int(size[0]), height=int(size[1]),
                         **self.env_kwargs)  # fmt: skip
        try:
            _islands_off_if_one_tree(outer.unwrapped.model)
            frames: list[np.ndarray] = []
            self._episode(outer.unwrapped, params, np.random.default_rng(seed), frames, every)
        finally:
            outer.close()
        return [np.asarray(f, dtype=np.uint8) for f in frames]

    def close(self) -> None:
        self._outer.close()


class TaskSpaceProMPWrapper(BlackBoxEnv):
    """Task-space ProMP black-box version of a gymnasium-robotics Fetch-family env (bring your own id):
    :class:`BlackBoxEnv` over a :class:`FetchTaskSpaceModel`, the task-space sibling of
    :class:`~episodic_envs.wrappers.ProMPWrapper`. Takes the model's arguments plus ``render_mode`` and
    ``return_trajectories``, e.g. ``TaskSpaceProMPWrapper("FetchPush-v4", gripper=False, reset_seed=None)``."""

    def __init__(
        self, env_id: str, *, render_mode: str | None = None, return_trajectories: bool = False, **kwargs: Any
    ) -> None:
        super().__init__(FetchTaskSpaceModel(env_id, **kwargs), render_mode=render_mode,
                         return_trajectories=return_trajectories)  # fmt: skip
