"""Planar serial arms: forward kinematics, collision checks and the integrator, batched.

Every function works on arrays with arbitrary leading batch dimensions ``...`` (e.g. ``(K, T)``
for K episodes of T steps, or ``(K, T, n_arms)``), so the single-arm and multi-arm hole reachers,
their ProMP and step-based versions all share this code.

Geometry conventions: the ground is the line ``y = 0``; a hole of width ``w`` centred at
``hole_x`` reaches down to ``y = -depth``. A point is *in the soil* (a collision) if

* ``x < hole_x - w/2`` and ``y < 0`` (left of the hole, below ground), or
* ``x > hole_x + w/2`` and ``y < 0`` (right of the hole, below ground), or
* ``hole_x - w/2 < x < hole_x + w/2`` and ``y < -depth`` (below the hole's floor);

points exactly on a boundary are free (fancy_gym's rule). A link collides if any of its points
does: either exactly (``n_samples=None``, the continuous segment) or on ``n_samples`` evenly spaced
points from its start to its end joint (fancy_gym samples 100). Both are decided analytically per
link (the set of link parameters ``s`` that lie in a region is an open interval), so no sample
points are materialised.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from scipy.signal import lfilter

from episodic_envs.controllers import PDController

#: ``u = controller(q, qd, q_des, qd_des)``
ControllerFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]

__all__ = [
    "arm_arm_collision",
    "cumsum_last",
    "fold",
    "forward_kinematics",
    "integrate",
    "joint_limit_violation",
    "segments_intersect",
    "self_collision",
    "soil_collision",
    "sum_sq",
    "track",
]


def fold(ufunc: np.ufunc, a: np.ndarray, axis: int = -1) -> np.ndarray:
    """``ufunc.reduce(a, axis)`` for a short axis, as a loop of elementwise calls (much faster)."""
    a = np.asarray(a)
    if axis not in (-1, a.ndim - 1):
        a = np.moveaxis(a, axis, -1)
    out = a[..., 0].copy()
    for i in range(1, a.shape[-1]):
        ufunc(out, a[..., i], out=out)
    return out


def sum_sq(a: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis (einsum avoids numpy's slow short-axis reduction)."""
    return np.einsum("...i,...i->...", a, a)


def cumsum_last(a: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``np.cumsum(a, axis=-1)`` for a short last axis, as elementwise adds (same order, faster)."""
    a = np.asarray(a, dtype=np.float64)
    out = np.empty_like(a) if out is None else out
    out[..., 0] = a[..., 0]
    for i in range(1, a.shape[-1]):
        np.add(out[..., i - 1], a[..., i], out=out[..., i])
    return out


def forward_kinematics(
    q: np.ndarray, link_lengths: np.ndarray, base: np.ndarray | None = None, return_angles: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Joint positions ``(..., n_links + 1, 2)`` of arms with joint angles ``q`` ``(..., n_links)``.

    Joint angles are relative; the absolute angle of link i is ``q_1 + ... + q_i``. Row 0 is the
    base (default the origin; ``base`` broadcasts against ``(..., 2)``), row -1 the end-effector.
    With ``return_angles`` the absolute link angles ``(..., n_links)`` are returned as well.
    """
    phi = cumsum_last(q)
    lengths = np.asarray(link_lengths, dtype=np.float64)
    x, y = np.cos(phi), np.sin(phi)
    if not np.all(lengths == 1.0):
        x *= lengths
        y *= lengths
    joints = np.empty(phi.shape[:-1] + (phi.shape[-1] + 1, 2))
    joints[..., 0, :] = 0.0
    cumsum_last(x, out=joints[..., 1:, 0])
    cumsum_last(y, out=joints[..., 1:, 1])
    if base is not None:
        joints += np.asarray(base, dtype=np.float64)[..., None, :]
    return (joints, phi) if return_angles else joints


def integrate(q: np.ndarray, qd: np.ndarray, u: np.ndarray, dt: float, control: str) -> tuple[np.ndarray, np.ndarray]:
    """One control step of the kinematic arm.

    ``control="velocity"``: ``qd = u``, ``q += dt * u`` (fancy_gym's HoleReacher).
    ``control="torque"``: unit-inertia double integrator, semi-implicit Euler
    ``qd += dt * u``, ``q += dt * qd``.
    """
    if control == "velocity":
        return q + dt * u, np.asarray(u, dtype=np.float64)
    if control == "torque":
        qd_new = qd + dt * u
        return q + dt * qd_new, qd_new
    raise ValueError(f"control must be 'velocity' or 'torque', got {control!r}")


def track(
    q0: np.ndarray, des_pos: np.ndarray, des_vel: np.ndarray, dt: float, control: str, controller: ControllerFn
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Execute desired trajectories ``(K, T, n)`` from rest at ``q0`` ``(K, n)``.

    Returns the joint positions and velocities after every step and the commands, each
    ``(K, T, n)``. Velocity control is open-loop (the command ignores the state), so it is one
    cumulative sum, added in the same order as a step-by-step loop would add it. PD torque control
    of the unit-inertia double integrator is linear as long as the torque limit is not hit, so it
    is solved as a second-order IIR filter along time (``scipy.signal.lfilter``); rows whose
    torques would exceed the limit are re-run step by step with the clipped controller. Either way
    a row's result depends only on that row.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    if control == "velocity":
        u = controller(des_pos, des_vel, des_pos, des_vel)
        q = np.cumsum(np.concatenate((q0[:, None, :], dt * u), axis=1), axis=1)[:, 1:]
        return q, u.copy(), u
    if control != "torque":
        raise ValueError(f"control must be 'velocity' or 'torque', got {control!r}")
    if not isinstance(controller, PDController):
        return _track_loop(q0, des_pos, des_vel, dt, control, controller)
    q, qd, u = _track_pd_linear(q0, des_pos, des_vel, dt, controller)
    if controller.limit is not None:
        clipped = np.flatnonzero(np.any(np.abs(u) > controller.limit, axis=(1, 2)))
        if clipped.size:
            q[clipped], qd[clipped], u[clipped] = _track_loop(
                q0[clipped], des_pos[clipped], des_vel[clipped], dt, control, controller
            )
    return q, qd, u


def _track_pd_linear(
    q0: np.ndarray, des_pos: np.ndarray, des_vel: np.ndarray, dt: float, pd: PDController
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unclipped PD + semi-implicit Euler as the recurrence
    ``q[t+1] = (2 - dt kd - dt^2 kp) q[t] - (1 - dt kd) q[t-1] + dt^2 (kp q_des[t] + kd qd_des[t])``,
    shifted so the start (at rest in ``q0``) is the filter's zero state."""
    n = des_pos.shape[-1]
    kp, kd = np.broadcast_to(pd.kp, (n,)), np.broadcast_to(pd.kd, (n,))
    drive = kp * (des_pos - q0[:, None, :]) + kd * des_vel
    shifted = np.empty_like(drive)
    groups = [np.arange(n)] if np.all(kp == kp[0]) and np.all(kd == kd[0]) else [np.array([d]) for d in range(n)]
    for cols in groups:
        p, d = kp[cols[0]], kd[cols[0]]
        a = np.array([1.0, -(2.0 - dt * d - dt * dt * p), 1.0 - dt * d])
        shifted[..., cols] = lfilter(np.array([dt * dt]), a, drive[..., cols], axis=1)
    q = shifted + q0[:, None, :]
    qd = np.diff(q, axis=1, prepend=q0[:, None, :]) / dt  # semi-implicit Euler: q[t+1] - q[t] = dt qd[t+1]
    u = np.diff(qd, axis=1, prepend=0.0) / dt  # unit inertia: qd[t+1] - qd[t] = dt u[t]
    return q, qd, u


def _track_loop(
    q0: np.ndarray, des_pos: np.ndarray, des_vel: np.ndarray, dt: float, control: str, controller: ControllerFn
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step-by-step execution (the reference the fast paths reproduce)."""
    k, t, n = des_pos.shape
    q_out, qd_out, u_out = (np.empty((k, t, n)) for _ in range(3))
    q, qd = q0.copy(), np.zeros_like(q0)
    for i in range(t):
        u = controller(q, qd, des_pos[:, i], des_vel[:, i])
        q, qd = integrate(q, qd, u, dt, control)
        q_out[:, i], qd_out[:, i], u_out[:, i] = q, qd, u
    return q_out, qd_out, u_out


def joint_limit_violation(q: np.ndarray, j_min: np.ndarray | float, j_max: np.ndarray | float) -> np.ndarray:
    """``(...)`` bool: any joint strictly beyond its limits."""
    return fold(np.logical_or, (q < j_min) | (q > j_max))


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def segments_intersect(
    p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray, tol: float = 1e-12
) -> np.ndarray:
    """Whether segments ``p1-p2`` and ``q1-q2`` (points ``(..., 2)``) cross or touch.

    Orientation test: the segments intersect if each one's end points lie on different sides of
    (or, within ``tol``, on) the other one's line. Collinear overlapping segments are not counted.
    """

    def side(v: np.ndarray) -> np.ndarray:
        return np.where(v > tol, 1, np.where(v < -tol, -1, 0))

    d1, d2 = side(_cross(q1, q2, p1)), side(_cross(q1, q2, p2))
    d3, d4 = side(_cross(p1, p2, q1)), side(_cross(p1, p2, q2))
    return (d1 != d2) & (d3 != d4)


@functools.lru_cache(maxsize=32)
def _nonadjacent_pairs(n_links: int) -> tuple[np.ndarray, np.ndarray]:
    pairs = [(i, j) for i in range(n_links) for j in range(i + 2, n_links)]
    return np.array([p[0] for p in pairs], dtype=int), np.array([p[1] for p in pairs], dtype=int)


def self_collision(joints: np.ndarray, link_angles: np.ndarray | None = None, tol: float = 1e-12) -> np.ndarray:
    """``(...)`` bool: two non-adjacent links of one arm (joints ``(..., n_links+1, 2)``) intersect.

    With the absolute ``link_angles`` ``(..., n_links)`` (see :func:`forward_kinematics`) arms
    whose link directions span less than pi are skipped: their chain is strictly monotone along
    the mean direction, so no two links can meet.
    """
    n_links = joints.shape[-2] - 1
    i, j = _nonadjacent_pairs(n_links)
    batch = joints.shape[:-2]
    if i.size == 0:
        return np.zeros(batch, dtype=bool)
    flat = joints.reshape(-1, n_links + 1, 2)
    if link_angles is None:
        idx = np.arange(flat.shape[0])
    else:
        flat_angles = link_angles.reshape(-1, n_links)
        spread = fold(np.maximum, flat_angles) - fold(np.minimum, flat_angles)
        idx = np.flatnonzero(spread >= np.pi - 1e-6)
    out = np.zeros(flat.shape[0], dtype=bool)
    if idx.size:
        sub = flat[idx]
        hit = segments_intersect(sub[:, i], sub[:, i + 1], sub[:, j], sub[:, j + 1], tol)
        out[idx] = fold(np.logical_or, hit)
    return out.reshape(batch)


def arm_arm_collision(joints: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """``(...)`` bool: links of two different arms intersect; joints ``(..., n_arms, n_links+1, 2)``.

    Each arm pair is tested only where the arms' bounding boxes overlap.
    """
    n_arms, n_joints = joints.shape[-3], joints.shape[-2]
    batch = joints.shape[:-3]
    flat = joints.reshape(-1, n_arms, n_joints, 2)
    lo, hi = fold(np.minimum, flat, axis=2), fold(np.maximum, flat, axis=2)  # (B, n_arms, 2)
    out = np.zeros(flat.shape[0], dtype=bool)
    la, lb = np.meshgrid(np.arange(n_joints - 1), np.arange(n_joints - 1), indexing="ij")
    la, lb = la.ravel(), lb.ravel()
    for a in range(n_arms):
        for b in range(a + 1, n_arms):
            sep = (lo[:, a] <= hi[:, b]) & (lo[:, b] <= hi[:, a])
            overlap = sep[:, 0] & sep[:, 1] & ~out
            idx = np.flatnonzero(overlap)
            if idx.size == 0:
                continue
            pa, pb = flat[idx, a], flat[idx, b]
            hit = segments_intersect(pa[:, la], pa[:, la + 1], pb[:, lb], pb[:, lb + 1], tol)
            out[idx] = fold(np.logical_or, hit)
    return out.reshape(batch)


def _constraint(g0: np.ndarray, g1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Open interval ``(lo, hi)`` of ``s`` with ``g0 + s * g1 < 0`` (``±inf`` ends; empty: lo=+inf)."""
    r = np.divide(-g0, g1, out=np.zeros(np.broadcast_shapes(np.shape(g0), np.shape(g1))), where=g1 != 0)
    lo = np.where(g1 < 0, r, -np.inf)
    hi = np.where(g1 > 0, r, np.inf)
    flat_empty = (g1 == 0) & (g0 >= 0)
    return np.where(flat_empty, np.inf, lo), hi


def _any_sample_in(lo: np.ndarray, hi: np.ndarray, n_samples: int | None) -> np.ndarray:
    """Whether some link point ``s`` in ``[0, 1]`` (continuous or on the sample grid) has lo < s < hi."""
    if n_samples is None:
        return (lo < hi) & (lo < 1.0) & (hi > 0.0)
    m = n_samples - 1
    j_lo = np.maximum(np.floor(np.clip(lo, -1.0, 2.0) * m) + 1.0, 0.0)  # smallest grid j with j/m > lo
    j_hi = np.minimum(np.ceil(np.clip(hi, -1.0, 2.0) * m) - 1.0, m)  # largest grid j with j/m < hi
    return (j_lo <= j_hi) & (lo < hi)


def soil_collision(
    joints: np.ndarray,
    hole_x: np.ndarray | float,
    hole_width: np.ndarray | float,
    hole_depth: np.ndarray | float,
    n_samples: int | None = None,
) -> np.ndarray:
    """``(...)`` bool: some link (joints ``(..., n_links+1, 2)``) enters the ground or hole walls.

    ``hole_x``, ``hole_width``, ``hole_depth`` broadcast against the batch shape ``(...)``.
    """
    if n_samples is not None and n_samples < 2:
        raise ValueError(f"n_samples must be None or >= 2, got {n_samples!r}")
    batch = joints.shape[:-2]
    n_joints = joints.shape[-2]
    flat = joints.reshape(-1, n_joints, 2)
    out = np.zeros(flat.shape[0], dtype=bool)
    idx = np.flatnonzero(fold(np.minimum, flat[:, :, 1]) < 0.0)  # only arms reaching below ground can hit
    if idx.size == 0:
        return out.reshape(batch)
    sub = flat[idx]

    def pick(v: np.ndarray | float) -> np.ndarray:
        return np.broadcast_to(np.asarray(v, dtype=np.float64), batch).reshape(-1)[idx][:, None]

    left = pick(np.asarray(hole_x) - 0.5 * np.asarray(hole_width))
    right = pick(np.asarray(hole_x) + 0.5 * np.asarray(hole_width))
    floor = -pick(hole_depth)
    ax, ay = sub[:, :-1, 0], sub[:, :-1, 1]
    dx, dy = sub[:, 1:, 0] - ax, sub[:, 1:, 1] - ay

    below_lo, below_hi = _constraint(ay, dy)  # y < 0
    lt_lo, lt_hi = _constraint(ax - left, dx)  # x < left
    gt_lo, gt_hi = _constraint(right - ax, -dx)  # x > right
    in_lo, in_hi = _constraint(left - ax, -dx)  # x > left
    in2_lo, in2_hi = _constraint(ax - right, dx)  # x < right
    deep_lo, deep_hi = _constraint(ay - floor, dy)  # y < -depth

    hit_left = _any_sample_in(np.maximum(below_lo, lt_lo), np.minimum(below_hi, lt_hi), n_samples)
    hit_right = _any_sample_in(np.maximum(below_lo, gt_lo), np.minimum(below_hi, gt_hi), n_samples)
    hit_floor = _any_sample_in(
        np.maximum(np.maximum(in_lo, in2_lo), deep_lo), np.minimum(np.minimum(in_hi, in2_hi), deep_hi), n_samples
    )
    out[idx] = fold(np.logical_or, hit_left | hit_right | hit_floor)
    return out.reshape(batch)
