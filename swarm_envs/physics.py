"""Rigid-body differential-drive robots on pymunk (thesis 3.3.1): the Colias-like motion model.

Each robot is a round body of radius 2 cm (the Colias robot is 4 cm across, Arvin et al. 2014) in a
1 m x 1 m arena with walls; body-body and body-wall contacts are resolved by pymunk (Chipmunk).
The two actions command the left and right motor; each motor applies a force at its side of the
body (``+-R`` across the heading), ``F_side = k (a_side v_max - v_side)`` with ``v_side = v -+
omega R`` the ground speed of that side and ``k`` the motor's gain in N s/m, a property of the motor
and not of the robot's mass: a velocity-servoed wheel, so a constant command settles at ``v = v_max
(a_l + a_r) / 2`` and ``omega = v_max (a_r - a_l) / (2 R)``, with time constants ``m / (2 k)``
(forward) and ``m / (4 k)`` (turning, a uniform disc). ``k = m_0 / (2 tau)`` for the default mass
``m_0 = 50`` g, so the default robot has the time constants ``tau`` and ``tau / 2``; a heavier robot
(``mass``) accelerates and turns more slowly and pushes a lighter one aside. Sideways, the wheels
grip: a lateral friction force cancels the sideways velocity within a sub-step, up to Coulomb's
``mu m g`` (a hard push from another robot or a wall still slides a robot sideways).

Constants (documented choices where the thesis is silent): mass 50 g, ``v_max = 0.35`` m/s (the
Colias top speed), ``tau = 0.1`` s (so ``k = 0.25`` N s/m per side), ``mu = 0.8``, body-body
friction 0.3 and elasticity 0.1, env step 0.1 s in 5 physics sub-steps of 0.02 s, 10 solver
iterations, 0.5 mm contact slop.

Batched: env copy ``e`` lives in its own ``pymunk.Space`` (its walls and its robots only), so copy
``e`` of a batch is bitwise the single env with its seed: in one shared space, Chipmunk's contact
solver visits the contacts of all copies in one list whose order depends on every shape, so a
copy's contact impulses would depend on the other copies. Per physics sub-step the Python work is
one batched read of all bodies of a space (``pymunk.batch``), one numpy pass over all copies for
the motor and friction forces, one batched write and one ``Space.step`` per copy.

Inactive agent slots (variable agent counts) keep a body that collides with nothing and gets no
force. A non-finite body state or a body outside its arena is a physics blow-up and raises
:class:`PhysicsError` naming the copy and agent.
"""

from __future__ import annotations

import numpy as np

from swarm_envs.native import core_kernels
from swarm_envs.world import Geometry

ROBOT_RADIUS = 0.02  # m (Colias: 4 cm diameter)
ROBOT_MASS = 0.05  # kg (assumed; the thesis and Arvin et al. give size and speed)
V_MAX = 0.35  # m/s, the Colias top speed
MOTOR_TAU = 0.1  # s, forward velocity time constant of the servoed wheels (at ROBOT_MASS)
MOTOR_GAIN = ROBOT_MASS / (2.0 * MOTOR_TAU)  # N s/m per side (0.25): fixed by the motor, not by the mass
LATERAL_MU = 0.8  # Coulomb limit of the wheels' sideways grip
GRAVITY = 9.81
BODY_FRICTION = 0.3
BODY_ELASTICITY = 0.1
WALL_RADIUS = 0.002  # m, wall segments' half thickness
ENV_DT = 0.1  # s per env step
SUBSTEPS = 5
SOLVER_ITERATIONS = 10
COLLISION_SLOP = 5e-4  # m of overlap the contact solver tolerates
OMEGA_MAX = V_MAX / ROBOT_RADIUS  # rad/s at opposite full wheel commands


class PhysicsError(RuntimeError):
    """A physics blow-up: a non-finite body state or a body that left its arena."""


class ColiasDynamics:
    """The :class:`~swarm_envs.dynamics.Dynamics` of Colias-like robots on pymunk (see module doc).

    ``vel`` in the core's layout is (forward speed along the heading, turn rate); ``mass`` (kg) is
    every robot's mass (the motors' gain stays :data:`MOTOR_GAIN`)."""

    name = "colias"
    #: pymunk's contact caches and world-frame velocities are not in the core's arrays: no task snapshot
    snapshot_supported = False
    body_radius = ROBOT_RADIUS
    v_max = V_MAX
    omega_max = OMEGA_MAX

    def __init__(self, dt: float = ENV_DT, substeps: int = SUBSTEPS, mass: float = ROBOT_MASS) -> None:
        self.dt, self.substeps = float(dt), int(substeps)
        if not (isinstance(mass, (int, float, np.floating, np.integer)) and np.isfinite(mass) and mass > 0):
            raise ValueError(f"robot mass must be a positive finite number of kg, got {mass!r}")
        self.mass = float(mass)
        self.spaces: list = []
        self.bodies: list[list] = []
        self.shapes: list[list] = []

    # ---------------------------------------------------------------- setup
    def bind(self, num_envs: int, n_agents: int, geom: Geometry) -> None:
        import pymunk
        import pymunk.batch as pb

        if geom.torus:
            raise ValueError("colias dynamics need walls (torus=False)")
        self._pb = pb
        self.geom, self.E, self.N = geom, num_envs, n_agents
        L = geom.size
        moment = pymunk.moment_for_circle(self.mass, 0.0, ROBOT_RADIUS)
        self._alive_filter = pymunk.ShapeFilter()
        self._ghost_filter = pymunk.ShapeFilter(categories=0, mask=0)
        corners = [(0.0, 0.0), (L, 0.0), (L, L), (0.0, L)]
        for _ in range(num_envs):
            space = pymunk.Space()
            space.iterations = SOLVER_ITERATIONS
            space.collision_slop = COLLISION_SLOP  # pymunk's default 0.1 is in pixels; ours are metres
            for a, b in zip(corners, corners[1:] + corners[:1]):
                wall = pymunk.Segment(space.static_body, a, b, WALL_RADIUS)
                wall.friction, wall.elasticity = BODY_FRICTION, BODY_ELASTICITY
                space.add(wall)
            bodies, shapes = [], []
            for _ in range(n_agents):
                body = pymunk.Body(self.mass, moment)
                shape = pymunk.Circle(body, ROBOT_RADIUS)
                shape.friction, shape.elasticity = BODY_FRICTION, BODY_ELASTICITY
                shape.filter = self._ghost_filter
                space.add(body, shape)
                bodies.append(body)
                shapes.append(shape)
            self.spaces.append(space)
            self.bodies.append(bodies)
            self.shapes.append(shapes)
        # record layout of the batched reads/writes: which records are the robots, in slot order
        ids = pb.Buffer()
        pb.get_space_bodies(self.spaces[0], pb.BodyFields.BODY_ID, ids)
        order = np.frombuffer(ids.int_buf(), dtype=np.int64)
        index = {int(b): k for k, b in enumerate(order)}
        self._records = len(order)
        self._rows = np.array([index[b.id] for b in self.bodies[0]])
        lo = int(self._rows[0])
        # the robots' records are usually one contiguous run: slices (views) instead of fancy indexing
        self._sel = slice(lo, lo + n_agents) if np.array_equal(self._rows, np.arange(lo, lo + n_agents)) else self._rows
        self._read_fields = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
        self._read_fields |= pb.BodyFields.ANGULAR_VELOCITY
        self._write_fields = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
        self._read_bufs = [pb.Buffer() for _ in range(num_envs)]
        self._forces = np.zeros((num_envs, self._records, 3))  # FORCE x, y, TORQUE per record
        self._write_bufs = []
        for e in range(num_envs):
            buf = pb.Buffer()
            buf.set_float_buf(self._forces[e])
            self._write_bufs.append(buf)
        self._active = np.zeros((num_envs, n_agents), dtype=bool)

    def set_state(self, env_index: int, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, alive: np.ndarray) -> None:
        e = int(env_index)
        for i, (body, shape) in enumerate(zip(self.bodies[e], self.shapes[e])):
            body.position = (float(pos[i, 0]), float(pos[i, 1]))
            body.angle = float(theta[i])
            c, s = np.cos(theta[i]), np.sin(theta[i])
            body.velocity = (float(vel[i, 0] * c), float(vel[i, 0] * s))
            body.angular_velocity = float(vel[i, 1])
            body.force, body.torque = (0.0, 0.0), 0.0
            shape.filter = self._alive_filter if alive[i] else self._ghost_filter
            self.spaces[e].reindex_shapes_for_body(body)
        self._active[e] = alive

    # ----------------------------------------------------------------- step
    def _read(self, out: np.ndarray | None = None) -> np.ndarray:
        """``(E, N, 6)``: angle, x, y, vx, vy, omega of every robot (slot order), into ``out`` if given."""
        pb = self._pb
        out = np.empty((self.E, self.N, 6)) if out is None else out
        for e, (space, buf) in enumerate(zip(self.spaces, self._read_bufs)):
            buf.clear()
            pb.get_space_bodies(space, self._read_fields, buf)
            out[e] = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(self._records, 6)[self._sel]
        return out

    def step(
        self, pos: np.ndarray, theta: np.ndarray, vel: np.ndarray, actions: np.ndarray, move: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pb = self._pb
        h = self.dt / self.substeps
        k, m = MOTOR_GAIN, self.mass
        grip = LATERAL_MU * m * GRAVITY
        stepped = np.flatnonzero(move.any(axis=1))
        drive = move & self._active
        cmd_l, cmd_r = actions[..., 0] * V_MAX, actions[..., 1] * V_MAX
        fancy = not isinstance(self._sel, slice)
        # the native kernel (the same numbers, tests/test_swarm_native.py) when the robots' records are one run
        st = np.empty((self.E, self.N, 6))
        forces = None
        if not fancy and core_kernels.available():
            forces = core_kernels.colias_forces(st, cmd_l, cmd_r, drive, k, m, h, grip, ROBOT_RADIUS, self._sel.start,
                                                self._forces)  # fmt: skip
        for _ in range(self.substeps):
            self._read(st)
            if forces is not None:
                forces()
            else:
                self._forces_numpy(st, cmd_l, cmd_r, drive, h, grip, fancy)
            for e in stepped:
                pb.set_space_bodies(self.spaces[e], self._write_fields, self._write_bufs[e])
                self.spaces[e].step(h)
        st = self._read()
        new_theta = st[..., 0] % (2.0 * np.pi)
        new_pos = st[..., 1:3]
        c, s = np.cos(st[..., 0]), np.sin(st[..., 0])
        new_vel = np.stack([st[..., 3] * c + st[..., 4] * s, st[..., 5]], axis=-1)
        self._check(new_pos, new_vel, move & self._active)
        m = move[..., None]
        return np.where(m, new_pos, pos), np.where(move, new_theta, theta), np.where(m, new_vel, vel)

    def _forces_numpy(
        self, st: np.ndarray, cmd_l: np.ndarray, cmd_r: np.ndarray, drive: np.ndarray, h: float, grip: float,
        fancy: bool,
    ) -> None:  # fmt: skip
        """One sub-step's wheel forces and torques into the robots' rows of ``self._forces`` (numpy)."""
        k, m = MOTOR_GAIN, self.mass
        th, vx, vy, w = st[..., 0], st[..., 3], st[..., 4], st[..., 5]
        c, s = np.cos(th), np.sin(th)
        v = vx * c + vy * s
        lateral = -vx * s + vy * c
        wr = w * ROBOT_RADIUS
        f_l = k * (cmd_l - (v - wr))
        f_r = k * (cmd_r - (v + wr))
        f_lat = -np.minimum(np.maximum(m * lateral / h, -grip), grip)  # = -clip (cheaper call)
        fwd = np.where(drive, f_l + f_r, 0.0)
        side = np.where(drive, f_lat, 0.0)
        rows = self._forces[:, self._sel]  # a view, unless the records are not contiguous
        np.subtract(fwd * c, side * s, out=rows[..., 0])
        np.add(fwd * s, side * c, out=rows[..., 1])
        rows[..., 2] = np.where(drive, (f_r - f_l) * ROBOT_RADIUS, 0.0)
        if fancy:
            self._forces[:, self._sel] = rows

    def _check(self, pos: np.ndarray, vel: np.ndarray, active: np.ndarray) -> None:
        L = self.geom.size
        finite = np.isfinite(pos).all(axis=-1) & np.isfinite(vel).all(axis=-1)
        inside = (pos >= -ROBOT_RADIUS).all(axis=-1) & (pos <= L + ROBOT_RADIUS).all(axis=-1)
        bad = active & ~(finite & inside)
        if bad.any():
            e, i = np.argwhere(bad)[0]
            raise PhysicsError(
                f"physics blow-up in env copy {e}, agent {i}: position {pos[e, i]}, velocity {vel[e, i]} "
                f"(expected finite values inside the {L} m arena); reset the env"
            )
