"""Beerpong with the WAM (thesis 5.5.2.3, App. B.5.3): ``pszoo/BeerPongProMP-v0`` and ``pszoo/BeerPong-v0``."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from episodic_envs import mujoco_core as mc
from episodic_envs import wam
from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.mujoco_model import Control, Episodes, MujocoModel
from episodic_envs.step_env import StepEnv
from episodic_envs.tasks.table_tennis import rho

# --- scene ------------------------------------------------------------------------------------------
WAM_BASE = (0.0, 0.0, 1.2)  # shoulder (DH frame 0), facing -x
WAM_BASE_QUAT = (0.0, 0.0, 0.0, 1.0)
TABLE_CENTER = (-1.3, 0.0)
TABLE_HALF = (0.9, 0.35)  # a 1.8 m x 0.7 m table
TABLE_HEIGHT = 0.76
CUP_POS = (-1.85, 0.0)  # on the table
CUP_RADIUS = 0.045  # inner radius (m)
CUP_HEIGHT = 0.12
CUP_WALL = 0.004
CUP_BOTTOM = 0.025  # thick enough that a soft ball impact never reaches the table through it
CUP_SEGMENTS = 12
BALL_RADIUS = 0.02
HOLDER_OFFSET = 0.08  # ball centre from the flange along its z axis (m)
#: start posture of joints 1..7 (rad): the hand is raised behind the shoulder, ball on top
Q_START = np.array([0.0, -0.4, 0.0, 1.7, 0.0, -0.6, 0.0])

# --- episode ------------------------------------------------------------------------------------------
FRAME_SKIP = 5  # 2 ms physics, 10 ms control (fancy_gym: dt 0.01)
N_STEPS = 300  # 3 s
RELEASE_STEP = 62  # the ball is let go before control step 62 (fancy_gym)
RELEASE_VEL_NOISE = 0.03  # m/s, std of the Gaussian noise added to each release-velocity component
N_BASIS = 2
MP_DURATION = 1.0  # s
PARAM_BOUND = 1.5  # rad
N_MP_JOINTS = 6  # joint 7 (wrist roll) is held at its start angle
KP = np.array([200.0, 300.0, 100.0, 100.0, 10.0, 10.0, 2.5]) / wam.TORQUE_LIMIT
KD = np.array([7.0, 15.0, 5.0, 2.5, 0.3, 0.3, 0.05]) / wam.TORQUE_LIMIT


BOUNCE_MIN_GAP = 5  # physics steps (10 ms) without table contact that separate two bounces


def beerpong_reward(
    d_min: np.ndarray,
    d_final: np.ndarray,
    in_cup: np.ndarray,
    first_contact_table: np.ndarray,
    bounces: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(R_task, condition 1..4)`` of App. B.5.3 for arrays over episodes.

    ``in_cup``: the ball entered the cup (at any step after the release); ``bounces``: the number of
    table bounces before that entry (before the end of the episode if it never entered);
    ``first_contact_table``: the first contact after the release is the table. ``d_min`` is the
    ball's minimum distance to the cup over the flight that can still succeed, from the release to
    the second table bounce (the thesis takes the whole episode; a ball rolling into the cup after
    three bounces would otherwise score as close as a one-bounce throw that just misses).

    cond. 1: the ball first touches anything but the table -> ``0.2 rho(d_min) + 0.1 rho(d_T)``;
    cond. 2: first contact is the table, no valid cup entry -> ``rho(d_min) + 0.5 rho(d_T)``;
    cond. 3: into the cup without a table bounce -> ``rho(d_min) + 2 rho(d_T) + 1``;
    cond. 4: into the cup after exactly one table bounce -> ``rho(d_min) + 2 rho(d_T) + 3``.

    "Bounce once, then into the cup" (thesis 5.5.2.3): a ball that enters the cup after two or more
    bounces is not cond. 4; it scores as the bounce-and-miss it is (cond. 2 if its first contact was
    the table, else cond. 1).
    """
    bounces = np.asarray(bounces)
    cond = np.where(
        in_cup & (bounces == 1),
        4,
        np.where(in_cup & (bounces == 0), 3, np.where(first_contact_table, 2, 1)),
    )
    r_min, r_fin = rho(d_min), rho(d_final)
    reward = np.select(
        [cond == 1, cond == 2, cond == 3],
        [0.2 * r_min + 0.1 * r_fin, r_min + 0.5 * r_fin, r_min + 2.0 * r_fin + 1.0],
        r_min + 2.0 * r_fin + 3.0,
    )
    return reward, cond


def contact_starts(contact: np.ndarray, min_gap: int) -> np.ndarray:
    """Bool ``(K, n)``: steps where a contact starts after at least ``min_gap`` steps without one.

    Rising edges of ``contact (K, n)`` (a contact at step 0 counts as a start); gaps shorter than
    ``min_gap`` steps (contact chatter within one impact) do not start a new contact.
    """
    if min_gap < 1:
        raise ValueError(f"min_gap must be >= 1, got {min_gap}")
    c = np.asarray(contact, dtype=bool)
    k, n = c.shape
    idx = np.broadcast_to(np.arange(n), (k, n))
    last_on = np.maximum.accumulate(np.where(c, idx, -(10**9)), axis=1)  # last contact step <= t
    prev_on = np.concatenate([np.full((k, 1), -(10**9)), last_on[:, :-1]], axis=1)  # last contact step < t
    return c & (idx - prev_on > min_gap)


class BeerPongModel(MujocoModel):
    """Physics, noise and reward of the beerpong task (the model of both envs below)."""

    n_steps = N_STEPS
    frame_skip = FRAME_SKIP
    n_basis = N_BASIS
    promp_kwargs = {"duration": MP_DURATION}
    action_cost_weight = 0.1
    invalid_penalty = 2.0
    events = (RELEASE_STEP,)
    control_spec = mc.CTRL_SPEC | mc.EQ_ACTIVE_SPEC
    camera = "side"
    joints = wam.JOINTS[:N_MP_JOINTS]

    kp, kd = KP[:N_MP_JOINTS], KD[:N_MP_JOINTS]
    param_bound = PARAM_BOUND

    def __init__(self, noisy: bool = True, n_threads: int | None = None) -> None:
        super().__init__(noisy, n_threads)
        model = self.sim.model
        self._ball_dof = model.jnt_dofadr[model.joint("ball_free").id]
        self._wrist_qadr = model.jnt_qposadr[model.joint(wam.JOINTS[-1]).id]
        self.cup_center = np.array([CUP_POS[0], CUP_POS[1], TABLE_HEIGHT + CUP_BOTTOM + BALL_RADIUS])

    def build_model(self, control: Control) -> mujoco.MjModel:
        spec = wam.new_scene("beerpong")
        world = spec.worldbody
        world.add_camera(name="side", pos=[-0.8, -3.6, 2.3], xyaxes=[1, 0, 0, 0, 0.5, 0.87])
        (cx, cy), (hx, hy), top = TABLE_CENTER, TABLE_HALF, TABLE_HEIGHT
        world.add_geom(
            name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.02], pos=[cx, cy, top - 0.02],
            rgba=[0.55, 0.4, 0.25, 1], contype=1, conaffinity=1,
        )  # fmt: skip
        cup = world.add_body(name="cup", pos=[CUP_POS[0], CUP_POS[1], top])
        cup.add_geom(
            name="cup_bottom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CUP_RADIUS + CUP_WALL, CUP_BOTTOM / 2, 0],
            pos=[0, 0, CUP_BOTTOM / 2], rgba=[0.8, 0.1, 0.1, 1], contype=1, conaffinity=1,
        )  # fmt: skip
        seg_half = (CUP_RADIUS + CUP_WALL) * np.tan(np.pi / CUP_SEGMENTS) + CUP_WALL / 2
        for i in range(CUP_SEGMENTS):
            phi = 2 * np.pi * i / CUP_SEGMENTS
            r = CUP_RADIUS + CUP_WALL / 2
            cup.add_geom(
                name=f"cup_wall{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[CUP_WALL / 2, seg_half, CUP_HEIGHT / 2],
                pos=[r * np.cos(phi), r * np.sin(phi), CUP_HEIGHT / 2], quat=[np.cos(phi / 2), 0, 0, np.sin(phi / 2)],
                rgba=[0.8, 0.1, 0.1, 1], contype=1, conaffinity=1,
            )  # fmt: skip
        flange = wam.add_wam(world, WAM_BASE, WAM_BASE_QUAT)
        holder = flange.add_body(name="holder", pos=[0, 0, wam.DH_D[6]])
        holder.add_geom(
            name="holder", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.02, 0], pos=[0, 0, 0.02], mass=0.05,
            contype=0, conaffinity=0, rgba=[0.3, 0.3, 0.3, 1],
        )  # fmt: skip
        holder.add_site(name="holder", pos=[0, 0, HOLDER_OFFSET])
        wam.add_ball(spec, (0.0, 0.0, 3.0), radius=BALL_RADIUS, restitution_solref=(-20000.0, -15.0))
        eq = spec.add_equality(name="grip", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_SITE)
        eq.name1, eq.name2 = "ball", "holder"
        mc.add_joint_actuators(spec, wam.JOINTS, wam.TORQUE_LIMIT, control, KP, KD)
        mc.add_position_sensor(spec, "ball_pos", "ball")
        mc.add_contact_sensor(spec, "ball_any", "ball")
        mc.add_contact_sensor(spec, "ball_table", "ball", "table")
        return mc.compile_spec(spec)

    def extra_controls(self, phase: int) -> np.ndarray:
        """``eq_active`` of the grip: on before the release, off after."""
        return np.array([1.0 if phase == 0 else 0.0])

    def held_controls(self, sim: mc.BatchedSim, eps: Episodes) -> np.ndarray:
        """The wrist-roll PD target: its start angle."""
        return sim.part(eps.init_state, "qpos")[:, [self._wrist_qadr]]

    def setup(self, sim: mc.BatchedSim, rngs: list[np.random.Generator]) -> Episodes:
        qpos = sim.model.qpos0.copy()
        qpos[: len(Q_START)] = Q_START
        d = sim.data
        mujoco.mj_resetData(sim.model, d)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(sim.model, d)
        ball_q = sim.model.jnt_qposadr[sim.model.joint("ball_free").id]
        qpos[ball_q : ball_q + 3] = d.site("holder").xpos
        init = np.repeat(sim.make_state(qpos)[None], len(rngs), axis=0)
        noise = np.array([r.normal(0.0, RELEASE_VEL_NOISE, 3) if self.noisy else np.zeros(3) for r in rngs])
        return Episodes(init, None, {"release_noise": noise.reshape(len(rngs), 3)})

    def apply_event(self, sim: mc.BatchedSim, index: int, states: np.ndarray, eps: Episodes) -> np.ndarray:
        """Release: add the episode's noise to the ball's (hand-held) velocity."""
        qv = sim.slices["qvel"]
        states[:, qv.start + self._ball_dof : qv.start + self._ball_dof + 3] += eps.ctx["release_noise"]
        return states

    def task_reward(self, sim: mc.BatchedSim, rec: mc.Recording, eps: Episodes) -> dict[str, np.ndarray]:
        n = rec.state.shape[1]
        release = RELEASE_STEP * self.frame_skip
        ball = sim.sensor(rec.sensordata, "ball_pos")
        dist = np.linalg.norm(ball - self.cup_center, axis=-1)
        after = np.arange(n)[None, :] >= release
        contact = (sim.sensor(rec.sensordata, "ball_any")[..., 0] > 0) & after
        table = (sim.sensor(rec.sensordata, "ball_table")[..., 0] > 0) & after
        first = mc.first_true(contact)
        rows = np.arange(ball.shape[0])
        first_table = (first < n) & table[rows, np.minimum(first, n - 1)]
        radial = np.hypot(ball[..., 0] - CUP_POS[0], ball[..., 1] - CUP_POS[1])
        inside = (radial < CUP_RADIUS) & (ball[..., 2] > TABLE_HEIGHT) & (ball[..., 2] < TABLE_HEIGHT + CUP_HEIGHT)
        entry = mc.first_true(inside & after)  # n: never entered
        in_cup = entry < n
        starts = contact_starts(table, BOUNCE_MIN_GAP)
        steps = np.arange(n)[None, :]
        bounces = (starts & (steps < entry[:, None])).sum(axis=1)
        # d_min over the flight that can still succeed: from the release to the second bounce
        second = np.where(starts.sum(axis=1) >= 2, np.argmax(np.cumsum(starts, axis=1) >= 2, axis=1), n)
        d_min = np.where((steps >= release) & (steps < np.maximum(second, release + 1)[:, None]), dist, np.inf).min(
            axis=1
        )
        reward, cond = beerpong_reward(d_min, dist[:, -1], in_cup, first_table, bounces)
        return {
            "task_reward": reward,
            "is_success": cond == 4,
            "in_cup": in_cup,
            "cup_entry_step": np.where(in_cup, entry // self.frame_skip, -1).astype(np.int64),
            "table_bounces": bounces.astype(np.int64),
            "table_contact": table.any(axis=1),
            "first_contact_table": first_table,
            "min_cup_distance": d_min,
            "final_cup_distance": dist[:, -1],
            "condition": cond.astype(np.int64),
            "release_noise": np.linalg.norm(eps.ctx["release_noise"], axis=-1),
        }

    def trajectories(self, sim: mc.BatchedSim, rec: mc.Recording, eps: Episodes) -> dict[str, np.ndarray]:
        at = slice(self.frame_skip - 1, None, self.frame_skip)
        return {"ball": sim.sensor(rec.sensordata[:, at], "ball_pos")}


class BeerPongProMPEnv(BlackBoxEnv):
    """Beerpong with a ProMP policy for WAM joints 1-6 (black-box, one ``step`` = one episode).

    ## Description
    The WAM (see :mod:`episodic_envs.wam`) holds a 40 mm ball on a holder at its flange and throws it
    towards a 1.8 m x 0.7 m table (top at 0.76 m); the ball must bounce on the table and land in a
    cup (inner radius 4.5 cm, 12 cm high) at x = -1.85 m (thesis 5.5.2.3). The ball is welded to the
    holder until it is released before control step 62; then it flies freely (it does not collide
    with the arm). MuJoCo timestep 2 ms, control step 10 ms (frame skip 5), 300 control steps (3 s).

    ## Action Space
    ``Box(-1.5, 1.5, (12,))``: ProMP weights (rad, offsets from the start posture), 2 normalised RBF
    basis functions for each of joints 1-6 (joint 7 holds its start angle), DoF-major; phase
    duration 1 s, then the last target is held. PD tracking inside MuJoCo.

    ## Observation Space
    ``Box(-1, 1, (1,))``, constantly 0 (non-contextual).

    ## Rewards
    Thesis App. B.5.3 (see :func:`beerpong_reward`): from the minimum (after release, up to the
    second table bounce) and final distance of the ball to the cup centre (on the cup's axis, one
    ball radius above its bottom), whether the first contact after release is the table, how often
    the ball bounced on the table and whether (and when) it entered the cup: its centre inside the
    cup's inner radius, below the rim, at any step after the release (``cup_entry_step`` in
    ``info``; it need not still be there at the end). Bounces are counted up to the entry
    (``table_bounces``; contacts less than 10 ms apart are one bounce). Sparse in time: ``-0.1
    tau_t`` per control step (``tau_t``: sum of squared normalised torques of the 7 joints),
    ``R_task`` at the last step. Success: into the cup after exactly one bounce on the table
    (cond. 4); a ball that enters after two or more bounces is a miss.

    ## Starting State
    Fixed arm posture, the ball on the holder; ``noisy=True`` adds N(0, 0.03^2) m/s to each
    component of the ball's velocity at the release.

    ## Episode End
    After 300 control steps. A desired joint position outside the joint range, or a simulator
    instability, ends the episode at that step with return ``-2 - excess - cost`` and no success.

    ## Arguments
    ``noisy=True``, ``n_threads=None`` (rollout threads), ``render_mode=None|"rgb_array"``,
    ``return_trajectories=False``.

    ## Example
    >>> import gymnasium as gym, numpy as np, registry
    >>> env = gym.make("pszoo/BeerPongProMP-v0")
    >>> out = env.unwrapped.evaluate(np.zeros((2, 12)), seeds=0)
    >>> out["is_success"].dtype
    dtype('bool')
    """

    def __init__(self, noisy: bool = True, n_threads: int | None = None, **env_kwargs: Any) -> None:
        super().__init__(BeerPongModel(noisy, n_threads), **env_kwargs)


class BeerPongEnv(StepEnv):
    """Step-based twin of :class:`BeerPongProMPEnv`: the agent commands the throwing torques.

    ## Description
    The arm, ball, release, table, cup, noise and reward of :class:`BeerPongProMPEnv`, one control
    step (10 ms, five 2 ms physics steps on torque motors) per ``step``; the ball is released before
    step 62 whatever the agent does.

    ## Action Space
    ``Box(-1, 1, (6,))``: normalised torques of joints 1-6 (joint 7 gets none); values outside are
    clipped.

    ## Observation Space
    ``Box(-inf, inf, (13,))``: 6 joint angles, 6 joint velocities and ``t / 300``.

    ## Rewards
    ``-0.1 tau_t`` each step plus ``R_task`` (App. B.5.3, as the ProMP version) at the last step.

    ## Starting State
    As the ProMP version; the release noise is drawn from ``np_random`` (``info["episode_seed"]``).

    ## Episode End
    ``truncated`` after 300 control steps; ``terminated`` at a simulator instability (reward ``-2``).

    ## Arguments
    ``noisy=True``, ``render_mode=None|"rgb_array"``.

    ## Example
    >>> import gymnasium as gym, registry
    >>> env = gym.make("pszoo/BeerPong-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (13,)
    """

    def __init__(self, noisy: bool = True, render_mode: str | None = None) -> None:
        super().__init__(BeerPongModel(noisy, n_threads=1), render_mode=render_mode)


__all__ = ["BeerPongEnv", "BeerPongModel", "BeerPongProMPEnv", "beerpong_reward"]
