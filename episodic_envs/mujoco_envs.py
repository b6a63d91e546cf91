"""Env façades shared by the MuJoCo tasks: the ProMP black-box env and its step-based twin.

A task (table tennis, beerpong, hopper jump) is a :class:`MujocoTask`: it builds its MJCF model
(with PD actuators for the ProMP env, plain torque motors for the step twin), draws the per-episode
context (noise) from the episode's generator, and computes its task reward from a recorded
episode. Everything else lives here once:

* :meth:`MujocoTask.rollout` — the batched ProMP episode: desired trajectories of all K parameter
  rows (:class:`episodic_envs.promp.ProMP`), joint-limit check, PD controls, one
  :meth:`BatchedSim.run <episodic_envs.mujoco_core.BatchedSim.run>` per phase (``events`` split an
  episode, e.g. the beerpong ball release), action cost, instability check, penalties.
* :class:`MujocoProMPEnv` — the :class:`~episodic_envs.blackbox.BlackBoxEnv` subclass (``step`` =
  one episode, ``evaluate`` = K episodes at once).
* :class:`MujocoStepEnv` — the step-based twin: action = normalised joint torques, one control step
  (``frame_skip`` physics steps) per ``step``, observation = joint positions, joint velocities and
  normalised time (thesis 5.5.2); reward ``-c * tau_t`` each step plus the task reward of the same
  recorded episode at the last step.

Action cost (thesis App. B.5): ``tau_t = sum_i a_{t,i}^2`` with ``a`` the *normalised* actuator force
(torque / torque limit, in [-1, 1]) averaged (as ``a^2``) over the control step's physics steps.

Invalid episodes end at the first offending control step ``t_end`` with return
``-invalid_penalty - excess - c * sum_{t <= t_end} tau_t`` and ``is_success=False``, where
``excess`` is the time integral (rad s) of the desired trajectory's joint-limit excess (0 otherwise).
Invalid: a desired joint position outside the joint range (tasks with ``check_joint_limits``), a
simulator instability (:func:`~episodic_envs.mujoco_core.first_unstable_step`) or a contact the task
forbids (:meth:`MujocoTask.forbidden_contact`, e.g. the arm on the table).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import mujoco
import numpy as np

from episodic_envs import mujoco_core as mc
from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.promp import ProMP

Control = Literal["pd", "torque"]


@dataclass
class Episodes:
    """Per-row setup of K episodes: initial states, optional per-row models, context arrays ``(K, ...)``."""

    init_state: np.ndarray
    models: list[mujoco.MjModel] | None = None
    ctx: dict[str, np.ndarray] = field(default_factory=dict)

    def model(self, sim: mc.BatchedSim, k: int) -> mujoco.MjModel:
        """Model of row ``k``."""
        return sim.model if self.models is None else self.models[k]


class MujocoTask(ABC):
    """Physics, context and reward of one MuJoCo episodic task (no Gymnasium here).

    Subclasses set the class constants below and, in ``__init__``, ``joints`` (names of the MP-driven
    joints, in parameter order), ``kp``/``kd`` (normalised PD gains), ``torque_limit`` and call
    :meth:`_finish_init` after building their model once.
    """

    #: control steps per episode, physics steps per control step
    n_steps: int
    frame_skip: int
    #: basis functions per DoF and ProMP options
    n_basis: int
    promp_kwargs: dict[str, Any] = {}
    #: weight ``c`` of the action cost ``c * tau_t`` (thesis App. B.5)
    action_cost_weight: float
    #: base penalty of an invalid episode
    invalid_penalty: float
    #: whether desired positions outside the joint range make an episode invalid
    check_joint_limits: bool = True
    #: control steps before which :meth:`apply_event` is called (ascending, in (0, n_steps))
    events: tuple[int, ...] = ()
    #: what a control row holds (``mjtState`` bits); extra entries after ``ctrl`` come from :meth:`extra_controls`
    control_spec: int = mc.CTRL_SPEC
    #: camera used for rendering (name or -1 for the free camera)
    camera: str | int = -1

    joints: tuple[str, ...]
    kp: np.ndarray
    kd: np.ndarray

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def build_model(self, control: Control) -> mujoco.MjModel:
        """The task model with PD actuators (``"pd"``) or torque motors (``"torque"``)."""

    @abstractmethod
    def setup(self, sim: mc.BatchedSim, rngs: list[np.random.Generator]) -> Episodes:
        """Initial states (and context) of one episode per generator; row k uses ``rngs[k]`` only."""

    @abstractmethod
    def task_reward(self, sim: mc.BatchedSim, rec: mc.Recording, eps: Episodes) -> dict[str, np.ndarray]:
        """``"task_reward"`` (K,), ``"is_success"`` (K,) bool and task metrics of recorded episodes."""

    def apply_event(self, sim: mc.BatchedSim, index: int, states: np.ndarray, eps: Episodes) -> np.ndarray:
        """Modify the states ``(K, nstate)`` before control step ``events[index]`` (default: none)."""
        return states

    def forbidden_contact(self, sim: mc.BatchedSim, rec: mc.Recording) -> np.ndarray:
        """Bool ``(K, nstep)``: physics steps with a contact the task forbids (default: none).

        Such a contact makes the episode invalid from its control step on (e.g. the arm touching the
        table in table tennis).
        """
        return np.zeros(rec.state.shape[:2], dtype=bool)

    def interaction_over(self, sim: mc.BatchedSim, rec: mc.Recording, eps: Episodes) -> bool:
        """Step twin: whether the agent's part of the episode is over (the rest runs without it)."""
        return False

    def extra_controls(self, phase: int) -> np.ndarray:
        """Non-``ctrl`` control entries (e.g. ``eq_active``) during phase ``phase`` (between events)."""
        return np.zeros(0)

    def trajectories(self, sim: mc.BatchedSim, rec: mc.Recording, eps: Episodes) -> dict[str, np.ndarray]:
        """Task-specific trajectories ``(K, T, ...)`` for ``return_trajectories`` (default: none)."""
        return {}

    # ------------------------------------------------------------------ shared set-up
    def _finish_init(self, model: mujoco.MjModel) -> None:
        self.dt = float(model.opt.timestep) * self.frame_skip
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in self.joints]
        if min(jids) < 0:
            raise ValueError(f"model lacks one of the joints {self.joints}")
        self.qadr = np.array([model.jnt_qposadr[j] for j in jids])
        self.dadr = np.array([model.jnt_dofadr[j] for j in jids])
        self.q_low = model.jnt_range[jids, 0].copy()
        self.q_high = model.jnt_range[jids, 1].copy()
        self.n_dof = len(self.joints)
        self.n_act = model.nu
        self.promp = ProMP(self.n_dof, self.n_basis, self.n_steps, self.dt, **self.promp_kwargs)
        self.param_dim = self.promp.param_dim
        self._act_sensors = [f"act_{i}" for i in range(model.nu)]

    def q_start(self, sim: mc.BatchedSim, eps: Episodes) -> np.ndarray:
        """Start positions ``(K, n_dof)`` of the MP-driven joints (the ProMP is offset by them)."""
        return sim.part(eps.init_state, "qpos")[:, self.qadr]

    def held_controls(self, sim: mc.BatchedSim, eps: Episodes) -> np.ndarray:
        """Controls ``(K, nu - n_dof)`` of actuators not driven by the MP (held at their start)."""
        return np.zeros((eps.init_state.shape[0], self.n_act - self.n_dof))

    def normalised_forces(self, sim: mc.BatchedSim, sensordata: np.ndarray) -> np.ndarray:
        """Normalised actuator forces ``(..., nu)`` from the ``act_i`` sensors."""
        return np.concatenate([sim.sensor(sensordata, n) for n in self._act_sensors], axis=-1)

    def action_cost_terms(self, sim: mc.BatchedSim, sensordata: np.ndarray) -> np.ndarray:
        """``tau_t (K, T)``: per control step, the sub-step mean of ``sum_i a_i^2``."""
        a2 = (self.normalised_forces(sim, sensordata) ** 2).sum(axis=-1)
        k, n = a2.shape
        return a2.reshape(k, n // self.frame_skip, self.frame_skip).mean(axis=-1)

    # ------------------------------------------------------------------ batched episode
    def simulate(self, sim: mc.BatchedSim, eps: Episodes, control: np.ndarray) -> mc.Recording:
        """Run ``control (K, n_steps*frame_skip, nu)`` phase by phase (split at ``events``)."""
        bounds = [0, *[e * self.frame_skip for e in self.events], control.shape[1]]
        state = eps.init_state
        parts: list[mc.Recording] = []
        for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
            if i > 0:
                state = self.apply_event(sim, i - 1, state.copy(), eps)
            ctrl = control[:, a:b]
            extra = self.extra_controls(i)
            if extra.size:
                ctrl = np.concatenate([ctrl, np.broadcast_to(extra, (*ctrl.shape[:2], extra.size))], axis=-1)
            rec = sim.run(state, ctrl, eps.models, self.control_spec)
            parts.append(rec)
            state = rec.state[:, -1]
        if len(parts) == 1:
            return parts[0]
        return mc.Recording(
            np.concatenate([p.state for p in parts], axis=1), np.concatenate([p.sensordata for p in parts], axis=1)
        )

    def rollout(
        self,
        sim: mc.BatchedSim,
        params: np.ndarray,
        rngs: list[np.random.Generator],
        return_trajectories: bool = False,
    ) -> tuple[dict[str, np.ndarray], mc.Recording, Episodes, np.ndarray]:
        """K ProMP episodes: the result dict, the recording, the set-up and the end step of each row."""
        k = params.shape[0]
        eps = self.setup(sim, rngs)
        q_des, qd_des = self.promp.trajectory(params, start_pos=self.q_start(sim, eps))
        if self.check_joint_limits:
            excess = mc.joint_limit_excess(q_des, self.q_low, self.q_high)
            limit_step = mc.first_true(excess.max(axis=-1) > 0.0)
            excess_total = excess.sum(axis=(1, 2)) * self.dt  # rad s: graded, yet of the order of R_task
        else:
            limit_step = np.full(k, self.n_steps)
            excess_total = np.zeros(k)
        ctrl = mc.pd_control(q_des, qd_des, self.kp, self.kd)
        if self.n_act > self.n_dof:
            held = self.held_controls(sim, eps)[:, None, :]
            ctrl = np.concatenate([ctrl, np.broadcast_to(held, (k, self.n_steps, held.shape[-1]))], axis=-1)
        rec = self.simulate(sim, eps, mc.hold(ctrl, self.frame_skip))
        t0 = float(sim.part(eps.init_state, "time")[0, 0])
        unstable_step = mc.first_unstable_step(sim, rec, t0) // self.frame_skip
        contact_step = mc.first_true(self.forbidden_contact(sim, rec)) // self.frame_skip
        end = np.minimum(np.minimum(limit_step, unstable_step), contact_step)
        invalid = end < self.n_steps
        tau = np.nan_to_num(self.action_cost_terms(sim, rec.sensordata), nan=0.0, posinf=0.0)
        steps = np.arange(self.n_steps)
        cost = self.action_cost_weight * np.where(steps[None] <= end[:, None], tau, 0.0).sum(axis=1)
        out = self.task_reward(sim, rec, eps)
        task = np.where(
            invalid, -self.invalid_penalty - np.where(limit_step <= end, excess_total, 0.0), out.pop("task_reward")
        )
        out["return"] = (task - cost).astype(np.float64)
        out["is_success"] = out["is_success"].astype(bool) & ~invalid
        out["length"] = np.minimum(end + 1, self.n_steps).astype(np.int64)
        out["action_cost"] = cost
        out["joint_limit_violation"] = limit_step < self.n_steps
        out["unstable"] = unstable_step < self.n_steps
        out["forbidden_contact"] = contact_step < self.n_steps
        if return_trajectories:
            at_steps = rec.state[:, self.frame_skip - 1 :: self.frame_skip]
            out["des_pos"], out["des_vel"] = q_des, qd_des
            out["pos"] = sim.part(at_steps, "qpos")[..., self.qadr]
            out["vel"] = sim.part(at_steps, "qvel")[..., self.dadr]
            out.update(self.trajectories(sim, rec, eps))
        return out, rec, eps, end


class MujocoProMPEnv(BlackBoxEnv):
    """Black-box ProMP env over a :class:`MujocoTask` (see :mod:`episodic_envs.blackbox` for the API)."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: MujocoTask,
        param_bound: float | np.ndarray,
        *,
        render_mode: str | None = None,
        return_trajectories: bool = False,
        n_threads: int | None = None,
        render_size: tuple[int, int] = (480, 360),
    ) -> None:
        super().__init__(task.param_dim, param_bound, render_mode=render_mode, return_trajectories=return_trajectories)
        self.task = task
        self.sim = mc.BatchedSim(task.build_model("pd"), n_threads)
        self.render_size = (int(render_size[0]), int(render_size[1]))

    @property
    def n_steps(self) -> int:
        """Control steps per episode (used e.g. by the GIF helper to thin frames)."""
        return self.task.n_steps

    def _rollout(
        self, params: np.ndarray, rngs: list[np.random.Generator], return_trajectories: bool
    ) -> dict[str, np.ndarray]:
        return self.task.rollout(self.sim, params, rngs, return_trajectories)[0]

    def _render_frames(self, params: np.ndarray, seed: int, every: int) -> list[np.ndarray]:
        _, rec, eps, end = self.task.rollout(self.sim, params[None], [np.random.default_rng(seed)])
        fs = self.task.frame_skip
        last = int(min(end[0] + 1, self.task.n_steps))
        idx = sorted({*range(0, last + 1, every), last})
        states = np.stack([eps.init_state[0] if i == 0 else rec.state[0, i * fs - 1] for i in idx])
        w, h = self.render_size
        return mc.render_states(eps.model(self.sim, 0), states, width=w, height=h, camera=self.task.camera)

    def close(self) -> None:
        self.sim.close()
        super().close()


class MujocoStepEnv(gym.Env):
    """Step-based twin of a :class:`MujocoTask` (see the module docstring).

    Observation ``[q (n), qd (n), t / T]`` of the MP-driven joints; action: normalised torques in
    ``[-1, 1]^n`` of those joints (other actuators get 0; actions outside are clipped to the box).
    Gymnasium's semantics: ``truncated=True`` at the time limit (``n_steps`` control steps, also the
    registered ``spec.max_episode_steps``), ``terminated=True`` at a simulator instability or a
    forbidden contact (reward ``-invalid_penalty`` that step, ``is_success=False``) and when the
    task's interaction is over (e.g. after the table-tennis hit; the rest of the episode is then
    simulated at once and its task reward paid in that step).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self, task: MujocoTask, *, render_mode: str | None = None, render_size: tuple[int, int] = (480, 360)
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task = task
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.sim = mc.BatchedSim(task.build_model("torque"), n_threads=1)
        n = task.n_dof
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * n + 1,), np.float64)
        self._data: mujoco.MjData | None = None
        self._renderer: mujoco.Renderer | None = None
        self._t = 0
        self._done = False

    def _obs(self) -> np.ndarray:
        d = self._data
        assert d is not None
        q = d.qpos[self.task.qadr]
        qd = d.qvel[self.task.dadr]
        return np.concatenate([q, qd, [self._t / self.task.n_steps]]).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(2**63))
        self._eps = self.task.setup(self.sim, [np.random.default_rng(episode_seed)])
        self._model = self._eps.model(self.sim, 0)
        self._data = mujoco.MjData(self._model)
        mujoco.mj_setState(self._model, self._data, self._eps.init_state[0], mc.FULL_STATE)
        mujoco.mj_forward(self._model, self._data)
        n_phys = self.task.n_steps * self.task.frame_skip
        self._states = np.zeros((1, n_phys, self.sim.nstate))
        self._sens = np.zeros((1, n_phys, self._model.nsensordata))
        self._t = 0
        self._done = False
        self._t0 = float(self._data.time)
        return self._obs(), {"episode_seed": episode_seed}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._data is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        if self._done:
            raise RuntimeError("episode is over; call reset()")
        self._advance(np.clip(a, -1.0, 1.0))
        task, fs = self.task, self.task.frame_skip
        seg = mc.Recording(self._states[:, : self._t * fs], self._sens[:, : self._t * fs])
        tau = float(task.action_cost_terms(self.sim, seg.sensordata[:, -fs:])[0, 0])
        reward = -task.action_cost_weight * np.nan_to_num(tau)
        info: dict[str, Any] = {}
        unstable, forbidden = self._invalid(seg)
        over = False
        if not (unstable or forbidden) and self._t < task.n_steps and task.interaction_over(self.sim, seg, self._eps):
            over = True
            while self._t < task.n_steps:  # the rest of the episode without the agent (zero torques)
                self._advance(np.zeros(task.n_dof))
            seg = mc.Recording(self._states, self._sens)
            unstable, forbidden = self._invalid(seg)
        terminated = bool(unstable or forbidden or over)
        truncated = bool(not terminated and self._t >= task.n_steps)
        if unstable or forbidden:
            reward -= task.invalid_penalty
            info.update(is_success=False, unstable=unstable, forbidden_contact=forbidden)
            if unstable:
                mujoco.mj_resetData(self._model, self._data)  # keep the observation finite
        elif self._t >= task.n_steps:
            out = task.task_reward(self.sim, seg, self._eps)
            reward += float(out.pop("task_reward")[0])
            info.update({key: np.asarray(v)[0].item() for key, v in out.items()})
            info.update(unstable=False, forbidden_contact=False)
        self._done = terminated or truncated
        return self._obs(), float(reward), terminated, truncated, info

    def _invalid(self, seg: mc.Recording) -> tuple[bool, bool]:
        """Whether the recorded part of the episode became unstable / had a forbidden contact."""
        n = seg.state.shape[1]
        unstable = bool(mc.first_unstable_step(self.sim, seg, self._t0)[0] < n)
        forbidden = bool(self.task.forbidden_contact(self.sim, seg)[0].any())
        return unstable, forbidden

    def _advance(self, torques: np.ndarray) -> None:
        """Simulate one control step with normalised ``torques`` of the MP joints and record it."""
        task, m, d = self.task, self._model, self._data
        assert d is not None
        if self._t in task.events:
            state = np.empty(self.sim.nstate)
            mujoco.mj_getState(m, d, state, mc.FULL_STATE)
            state = task.apply_event(self.sim, task.events.index(self._t), state[None].copy(), self._eps)[0]
            mujoco.mj_setState(m, d, state, mc.FULL_STATE)
        ctrl = np.zeros(m.nu)
        ctrl[: task.n_dof] = torques
        phase = int(np.searchsorted(task.events, self._t, side="right"))
        control = np.concatenate([ctrl, task.extra_controls(phase)])
        fs = task.frame_skip
        for i in range(fs):
            mujoco.mj_setState(m, d, control, task.control_spec)
            mujoco.mj_step(m, d)
            j = self._t * fs + i
            mujoco.mj_getState(m, d, self._states[0, j], mc.FULL_STATE)
            self._sens[0, j] = d.sensordata
        self._t += 1

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._data is None:
            return None
        if self._renderer is None:
            w, h = self.render_size
            self._renderer = mc.make_renderer(self._model, width=w, height=h)
        self._renderer.update_scene(self._data, camera=self.task.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.sim.close()
        super().close()


__all__ = ["Episodes", "MujocoProMPEnv", "MujocoStepEnv", "MujocoTask"]
