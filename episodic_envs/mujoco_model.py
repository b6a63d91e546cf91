"""The MuJoCo family of episodic models: one batched episode pipeline for table tennis, beerpong
and the hopper jump.

A task (:mod:`episodic_envs.tasks.table_tennis`, ``beerpong``, ``hopper_jump``) is a
:class:`MujocoModel` subclass: class constants (episode length, frame skip, ProMP shape, gains,
costs, bound), its MJCF model (with PD actuators for the ProMP rollouts, plain torque motors for the
step twin), the per-episode context (noise) drawn from the episode's generator, and its task reward
computed from a recorded episode. Everything else lives here once:

* :meth:`MujocoModel.rollout` / :meth:`MujocoModel.record` — the batched ProMP episode: desired
  trajectories of all K parameter rows (:class:`episodic_envs.promp.ProMP`), joint-limit check, PD
  controls, one :meth:`BatchedSim.run <episodic_envs.mujoco_core.BatchedSim.run>` per phase
  (``events`` split an episode, e.g. the beerpong ball release), action cost, instability check,
  penalties. The generic :class:`~episodic_envs.blackbox.BlackBoxEnv` runs it.
* :class:`MujocoEpisode` — the step-based twin's episode (run by the generic
  :class:`~episodic_envs.step_env.StepEnv`): action = normalised joint torques, one control step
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
forbids (:meth:`MujocoModel.forbidden_contact`, e.g. the arm on the table).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import mujoco
import numpy as np

from episodic_envs import mujoco_core as mc
from episodic_envs.model import EpisodicModel, StepEpisode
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


class MujocoModel(EpisodicModel, ABC):
    """Physics, context and reward of one MuJoCo episodic task (an :class:`EpisodicModel`).

    Subclasses set the class constants below (``joints``: the MP-driven joints in parameter order;
    ``kp``/``kd``: their normalised PD gains; ``param_bound``) and implement :meth:`build_model`,
    :meth:`setup` and :meth:`task_reward`. ``noisy`` switches the task's noise; ``n_threads`` is the
    rollout thread count (default: usable CPUs, at most 8; results do not depend on it).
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
    param_bound: float

    render_fps = 20
    step_render_fps = 25

    def __init__(self, noisy: bool = True, n_threads: int | None = None) -> None:
        self.noisy = bool(noisy)
        self.kp, self.kd = np.array(self.kp, dtype=np.float64), np.array(self.kd, dtype=np.float64)
        model = self.build_model("pd")
        self._finish_init(model)
        #: the PD-actuated simulator of the ProMP rollouts
        self.sim = mc.BatchedSim(model, n_threads)
        self._step_sim: mc.BatchedSim | None = None
        self._step_renderer: mujoco.Renderer | None = None

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def build_model(self, control: Control) -> mujoco.MjModel:
        """The task model with PD actuators (``"pd"``) or torque motors (``"torque"``)."""

    @abstractmethod
    def setup(self, sim: mc.BatchedSim, rngs: Sequence[np.random.Generator]) -> Episodes:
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
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> dict[str, np.ndarray]:
        return self.record(params, rngs, return_trajectories)[0]

    def record(
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> tuple[dict[str, np.ndarray], mc.Recording, Episodes, np.ndarray]:
        """K ProMP episodes: the batch, the recording, the set-up and the end step of each row."""
        sim = self.sim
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

    # ------------------------------------------------------------------ rendering, step twin, lifetime
    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        _, rec, eps, end = self.record(params[None], [np.random.default_rng(seed)])
        fs = self.frame_skip
        last = int(min(end[0] + 1, self.n_steps))
        idx = sorted({*range(0, last + 1, every), last})
        states = np.stack([eps.init_state[0] if i == 0 else rec.state[0, i * fs - 1] for i in idx])
        return mc.render_states(eps.model(self.sim, 0), states, width=size[0], height=size[1], camera=self.camera)

    def step_spaces(self) -> tuple[gym.spaces.Box, gym.spaces.Box]:
        """Observation ``[q (n), qd (n), t / T]`` and normalised torques ``[-1, 1]^n`` of the MP joints."""
        n = self.n_dof
        return gym.spaces.Box(-np.inf, np.inf, (2 * n + 1,), np.float64), gym.spaces.Box(-1.0, 1.0, (n,), np.float64)

    @property
    def step_sim(self) -> mc.BatchedSim:
        """The torque-motor simulator of the step twin (built on first use, one thread)."""
        if self._step_sim is None:
            self._step_sim = mc.BatchedSim(self.build_model("torque"), n_threads=1)
        return self._step_sim

    def step_renderer(self, model: mujoco.MjModel, size: tuple[int, int]) -> mujoco.Renderer:
        """The twin's off-screen renderer (made on first use for ``model`` and kept)."""
        if self._step_renderer is None:
            self._step_renderer = mc.make_renderer(model, width=size[0], height=size[1])
        return self._step_renderer

    def start_episode(self, rng: np.random.Generator) -> MujocoEpisode:
        return MujocoEpisode(self, rng)

    def close(self) -> None:
        if self._step_renderer is not None:
            self._step_renderer.close()
            self._step_renderer = None
        for sim in (self.sim, self._step_sim):
            if sim is not None:
                sim.close()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the renderer (simulators rebuild their pools)."""
        return {**self.__dict__, "_step_renderer": None}


class MujocoEpisode(StepEpisode):
    """One step-based episode of a :class:`MujocoModel` (see the module docstring).

    Actions outside ``[-1, 1]`` are clipped. ``terminated=True`` at a simulator instability or a
    forbidden contact (reward ``-invalid_penalty`` that step, ``is_success=False``) and when the
    task's interaction is over (e.g. after the table-tennis hit: the rest of the episode is then
    simulated at once and its task reward paid in that step); ``truncated=True`` at the time limit.
    """

    def __init__(self, model: MujocoModel, rng: np.random.Generator) -> None:
        self.model = model
        self.sim = model.step_sim
        episode_seed = int(rng.integers(2**63))
        self.reset_info = {"episode_seed": episode_seed}
        self.eps = model.setup(self.sim, [np.random.default_rng(episode_seed)])
        self.mj_model = self.eps.model(self.sim, 0)
        self.data = mujoco.MjData(self.mj_model)
        mujoco.mj_setState(self.mj_model, self.data, self.eps.init_state[0], mc.FULL_STATE)
        mujoco.mj_forward(self.mj_model, self.data)
        n_phys = model.n_steps * model.frame_skip
        self.states = np.zeros((1, n_phys, self.sim.nstate))
        self.sens = np.zeros((1, n_phys, self.mj_model.nsensordata))
        self.t = 0
        self.t0 = float(self.data.time)

    def observation(self) -> np.ndarray:
        q = self.data.qpos[self.model.qadr]
        qd = self.data.qvel[self.model.dadr]
        return np.concatenate([q, qd, [self.t / self.model.n_steps]]).astype(np.float64)

    def step(self, action: np.ndarray) -> tuple[float, bool, bool, dict[str, Any]]:
        self._advance(np.clip(action, -1.0, 1.0))
        task, fs = self.model, self.model.frame_skip
        seg = mc.Recording(self.states[:, : self.t * fs], self.sens[:, : self.t * fs])
        tau = float(task.action_cost_terms(self.sim, seg.sensordata[:, -fs:])[0, 0])
        reward = -task.action_cost_weight * np.nan_to_num(tau)
        info: dict[str, Any] = {}
        unstable, forbidden = self._invalid(seg)
        over = False
        if not (unstable or forbidden) and self.t < task.n_steps and task.interaction_over(self.sim, seg, self.eps):
            over = True
            while self.t < task.n_steps:  # the rest of the episode without the agent (zero torques)
                self._advance(np.zeros(task.n_dof))
            seg = mc.Recording(self.states, self.sens)
            unstable, forbidden = self._invalid(seg)
        terminated = bool(unstable or forbidden or over)
        truncated = bool(not terminated and self.t >= task.n_steps)
        if unstable or forbidden:
            reward -= task.invalid_penalty
            info.update(is_success=False, unstable=unstable, forbidden_contact=forbidden)
            if unstable:
                mujoco.mj_resetData(self.mj_model, self.data)  # keep the observation finite
        elif self.t >= task.n_steps:
            out = task.task_reward(self.sim, seg, self.eps)
            reward += float(out.pop("task_reward")[0])
            info.update({key: np.asarray(v)[0].item() for key, v in out.items()})
            info.update(unstable=False, forbidden_contact=False)
        return float(reward), terminated, truncated, info

    def _invalid(self, seg: mc.Recording) -> tuple[bool, bool]:
        """Whether the recorded part of the episode became unstable / had a forbidden contact."""
        n = seg.state.shape[1]
        unstable = bool(mc.first_unstable_step(self.sim, seg, self.t0)[0] < n)
        forbidden = bool(self.model.forbidden_contact(self.sim, seg)[0].any())
        return unstable, forbidden

    def _advance(self, torques: np.ndarray) -> None:
        """Simulate one control step with normalised ``torques`` of the MP joints and record it."""
        task, m, d = self.model, self.mj_model, self.data
        if self.t in task.events:
            state = np.empty(self.sim.nstate)
            mujoco.mj_getState(m, d, state, mc.FULL_STATE)
            state = task.apply_event(self.sim, task.events.index(self.t), state[None].copy(), self.eps)[0]
            mujoco.mj_setState(m, d, state, mc.FULL_STATE)
        ctrl = np.zeros(m.nu)
        ctrl[: task.n_dof] = torques
        phase = int(np.searchsorted(task.events, self.t, side="right"))
        control = np.concatenate([ctrl, task.extra_controls(phase)])
        fs = task.frame_skip
        for i in range(fs):
            mujoco.mj_setState(m, d, control, task.control_spec)
            mujoco.mj_step(m, d)
            j = self.t * fs + i
            mujoco.mj_getState(m, d, self.states[0, j], mc.FULL_STATE)
            self.sens[0, j] = d.sensordata
        self.t += 1

    def render(self, size: tuple[int, int]) -> np.ndarray:
        renderer = self.model.step_renderer(self.mj_model, size)
        renderer.update_scene(self.data, camera=self.model.camera)
        return renderer.render().copy()


__all__ = ["Episodes", "MujocoEpisode", "MujocoModel"]
