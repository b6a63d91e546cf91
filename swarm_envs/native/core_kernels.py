"""ctypes front of the swarm core's kernels (``swarm_core.cpp``): the same numbers as the numpy core.

Every function here returns exactly (bit for bit) what the numpy expression it stands in for returns;
``tests/test_swarm_native.py`` checks that on random states, walls and torus, single and double integrators.
:func:`available` says whether the kernels can be used: they are on unless ``PSZOO_SWARM_NATIVE=0``, and a
host without a C++ compiler (or a failed build) falls back to numpy, once, with a warning.
"""

from __future__ import annotations

import ctypes
import os
import warnings

import numpy as np

from swarm_envs.native import NativeBuildError, load

_F64 = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
_U8 = np.ctypeslib.ndpointer(np.uint8, flags="C_CONTIGUOUS")
_LIB: ctypes.CDLL | None = None
_STATE: dict[str, bool | None] = {"ok": None}


def _lib() -> ctypes.CDLL:
    global _LIB
    if _LIB is None:
        lib = load("swarm_core")
        lib.unicycle_step.restype = None
        lib.unicycle_step.argtypes = [ctypes.c_int64, _F64, _F64, _F64, _F64, _U8, ctypes.c_int, ctypes.c_double,
                                      ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double,
                                      ctypes.c_double, ctypes.c_int]  # fmt: skip
        lib.wall_columns.restype = None
        lib.wall_columns.argtypes = [ctypes.c_int64, _F64, _F64, ctypes.c_double, _F64, _F64, _F64]
        lib.complete_pairs.restype = None
        lib.complete_pairs.argtypes = [ctypes.c_int64, ctypes.c_int64, _F64, _F64, ctypes.c_double, ctypes.c_int,
                                       ctypes.c_int, *([_F64] * 7)]  # fmt: skip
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
    The inputs are not modified."""
    p = np.array(pos, dtype=np.float64, order="C")
    th = np.array(theta, dtype=np.float64, order="C")
    v = np.array(vel, dtype=np.float64, order="C")
    a = np.ascontiguousarray(action, dtype=np.float64)
    m = np.ascontiguousarray(move, dtype=np.uint8)
    _lib().unicycle_step(th.size, p, th, v, a, m, int(dynamics == "double"), float(v_max), float(omega_max),
                         float(dt), int(substeps), float(damping), float(size), int(bool(torus)))  # fmt: skip
    return p, th, v


def wall_columns(pos: np.ndarray, theta: np.ndarray, size: float) -> list[np.ndarray]:
    """``[d_wall / (size / 2), cos phi_wall, sin phi_wall]`` ``(E, N)`` each, as
    :meth:`swarm_envs.core.SwarmTask._wall_columns` computes them from
    :meth:`swarm_envs.world.Geometry.wall_features`."""
    p = np.ascontiguousarray(pos, dtype=np.float64)
    th = np.ascontiguousarray(theta, dtype=np.float64)
    d, c, s = (np.empty(th.shape) for _ in range(3))
    _lib().wall_columns(th.size, p, th, float(size), d, c, s)
    return [d, c, s]


def complete_pairs(
    pos: np.ndarray, theta: np.ndarray, size: float, torus: bool, with_rel_orient: bool
) -> tuple[np.ndarray, ...]:
    """``dx, dy, dist, cos_bearing, sin_bearing, cos_rel, sin_rel`` ``(E N (N - 1),)`` of the complete graph
    of ``E`` copies of ``N`` agents, edges in lexicographic order, as the dense path of
    :func:`swarm_envs.neighbors.compute_neighborhood` computes them (``cos_rel``/``sin_rel`` None without
    ``with_rel_orient``)."""
    p = np.ascontiguousarray(pos, dtype=np.float64)
    th = np.ascontiguousarray(theta, dtype=np.float64)
    E, N = th.shape
    M = E * N * (N - 1)
    out = np.empty((7 if with_rel_orient else 5, M))
    rel = out[5:] if with_rel_orient else out[:2]  # not written without with_rel_orient
    _lib().complete_pairs(E, N, p, th, float(size), int(bool(torus)), int(bool(with_rel_orient)), *out[:5],
                          *rel)  # fmt: skip
    cols = tuple(out)
    return cols if with_rel_orient else (*cols, None, None)
