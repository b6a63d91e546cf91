"""ctypes front of the swarm core's kernels (``swarm_core.cpp``): the same numbers as the numpy core.

Every function here returns exactly (bit for bit) what the numpy expression it stands in for returns;
``tests/test_swarm_native.py`` checks that on random states, walls and torus, single and double integrators,
and on whole trajectories of every chapter-3/4 task. :func:`available` says whether the kernels are used:
they are unless ``PSZOO_SWARM_NATIVE=0``, and a host without a C++ compiler (or a failed build) falls back
to numpy, once, with a warning. Arrays are passed as raw pointers (``c_void_p``; each function makes its
inputs C-contiguous float64 first) and each kernel writes one output block: the per-call cost of the
wrappers is a few microseconds.
"""

from __future__ import annotations

import ctypes
import os
import warnings
from collections.abc import Callable

import numpy as np

from swarm_envs.native import NativeBuildError, load

_LIB: ctypes.CDLL | None = None
_STATE: dict[str, bool | None] = {"ok": None}
_P, _I64, _I, _D = ctypes.c_void_p, ctypes.c_int64, ctypes.c_int, ctypes.c_double


def _lib() -> ctypes.CDLL:
    global _LIB
    if _LIB is None:
        lib = load("swarm_core")
        for name, args in (
            ("unicycle_step", [_I64, _P, _P, _P, _I, _D, _D, _D, _I, _D, _D, _I]),
            ("complete_pairs", [_I64, _I64, _P, _P, _D, _I, _I, _P]),
            ("wall_columns", [_I64, _P, _P, _D, _P]),
            ("proximity", [_I64, _I64, _I64, _P, _P, _P, _D, _P, _D, _D, _D, _P]),
            ("colias_forces", [_I64, _I64, _P, _P, _P, _P, _D, _D, _D, _D, _D, _I64, _I64, _P]),
        ):
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = None, args
        _LIB = lib
    return _LIB


def available() -> bool:
    """Whether the kernels are used: ``PSZOO_SWARM_NATIVE`` is not ``0`` and they build on this host."""
    if os.environ.get("PSZOO_SWARM_NATIVE", "1") == "0":
        return False
    if _STATE["ok"] is None:
        try:
            _lib()
            _STATE["ok"] = True
        except NativeBuildError as exc:
            warnings.warn(f"swarm core kernels unavailable, using numpy (same numbers, slower): {exc}", stacklevel=2)
            _STATE["ok"] = False
    return bool(_STATE["ok"])


def _f64(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


def unicycle_step(
    pos: np.ndarray,
    theta: np.ndarray,
    vel: np.ndarray,
    action: np.ndarray,
    move: np.ndarray,
    dynamics: str,
    v_max: float,
    omega_max: float,
    dt: float,
    substeps: int,
    damping: float,
    size: float,
    torus: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """New ``(pos, theta, vel)``: :func:`swarm_envs.world.step_unicycle` where ``move`` (E, N), the old
    state elsewhere (:meth:`swarm_envs.dynamics.UnicycleDynamics.step`), for ``action`` in [-1, 1].
    The inputs are not modified; the outputs are views of one new block."""
    n = theta.size
    state = np.empty(5 * n)
    p, th, v = state[: 2 * n].reshape(pos.shape), state[2 * n : 3 * n].reshape(theta.shape), state[3 * n :]
    v = v.reshape(vel.shape)
    p[...], th[...], v[...] = pos, theta, vel
    a = _f64(action)
    m = np.ascontiguousarray(move, dtype=np.uint8)
    _lib().unicycle_step(n, state.ctypes.data, a.ctypes.data, m.ctypes.data, int(dynamics == "double"),
                         float(v_max), float(omega_max), float(dt), int(substeps), float(damping), float(size),
                         int(bool(torus)))  # fmt: skip
    return p, th, v


def complete_pairs(
    pos: np.ndarray, theta: np.ndarray, size: float, torus: bool, with_rel_orient: bool
) -> tuple[np.ndarray, ...]:
    """``dx, dy, dist, cos_bearing, sin_bearing, cos_rel, sin_rel`` ``(E N (N - 1),)`` of the complete graph
    of ``E`` copies of ``N`` agents, edges in lexicographic order, as the dense path of
    :func:`swarm_envs.neighbors.compute_neighborhood` computes them (``cos_rel``/``sin_rel`` None without
    ``with_rel_orient``)."""
    p, th = _f64(pos), _f64(theta)
    E, N = th.shape
    out = np.empty((7 if with_rel_orient else 5, E * N * (N - 1)))
    _lib().complete_pairs(E, N, p.ctypes.data, th.ctypes.data, float(size), int(bool(torus)),
                          int(bool(with_rel_orient)), out.ctypes.data)  # fmt: skip
    cols = tuple(out)
    return cols if with_rel_orient else (*cols, None, None)


def wall_columns(pos: np.ndarray, theta: np.ndarray, size: float) -> list[np.ndarray]:
    """``[d_wall / (size / 2), cos phi_wall, sin phi_wall]`` ``(E, N)`` each, as
    :meth:`swarm_envs.core.SwarmTask._wall_columns` computes them from
    :meth:`swarm_envs.world.Geometry.wall_features`."""
    p, th = _f64(pos), _f64(theta)
    out = np.empty((3, *th.shape))
    _lib().wall_columns(th.size, p.ctypes.data, th.ctypes.data, float(size), out.ctypes.data)
    return list(out)


def colias_forces(
    st: np.ndarray,
    cmd_l: np.ndarray,
    cmd_r: np.ndarray,
    drive: np.ndarray,
    k: float,
    m: float,
    h: float,
    grip: float,
    radius: float,
    lo: int,
    forces: np.ndarray,
) -> Callable[[], None]:
    """The wheel forces of one physics sub-step of :meth:`swarm_envs.physics.ColiasDynamics.step`, as a call
    bound once per env step: each call reads the robots' state from ``st (E, N, 6)`` (C-contiguous float64,
    rewritten in place between sub-steps) and writes ``forces (E, records, 3)`` (C-contiguous float64; the
    robots are the records ``lo .. lo + N - 1``), with the wheel commands and ``drive (E, N)`` of this step."""
    E, N = drive.shape
    for name, a in (("st", st), ("forces", forces)):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError(f"{name} must be a C-contiguous float64 array")
    if st.shape != (E, N, 6) or forces.shape[0] != E or forces.shape[2] != 3 or not 0 <= lo <= forces.shape[1] - N:
        raise ValueError(f"st {st.shape} / forces {forces.shape} / records from {lo} do not fit {E} x {N} robots")
    keep = (_f64(cmd_l), _f64(cmd_r), np.ascontiguousarray(drive, dtype=np.uint8))
    args = (E, N, st.ctypes.data, *(x.ctypes.data for x in keep), float(k), float(m), float(h), float(grip),
            float(radius), forces.shape[1], int(lo), forces.ctypes.data)  # fmt: skip
    fn = _lib().colias_forces

    def call(_inputs: tuple = keep) -> None:  # the default keeps the converted inputs alive
        fn(*args)

    return call


def proximity(
    pos: np.ndarray,
    theta: np.ndarray,
    alive: np.ndarray,
    size: float,
    directions: np.ndarray,
    half_width: float,
    max_range: float,
    body_radius: float,
) -> np.ndarray:
    """Readings ``(E, N, S)`` of :func:`swarm_envs.sensors.proximity` (its pairs from
    :func:`swarm_envs.sensors.pair_geometry` of the same state)."""
    p, th, d = _f64(pos), _f64(theta), _f64(directions)
    al = np.ascontiguousarray(alive, dtype=np.uint8)
    E, N = th.shape
    out = np.empty((E, N, d.size))
    _lib().proximity(E, N, d.size, p.ctypes.data, th.ctypes.data, al.ctypes.data, float(size), d.ctypes.data,
                     float(half_width), float(max_range), float(body_radius), out.ctypes.data)  # fmt: skip
    return out
