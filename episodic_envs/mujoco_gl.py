"""MuJoCo's OpenGL backend, chosen when the first off-screen renderer is created — never at import.

``import mujoco`` with ``MUJOCO_GL`` set loads that backend's system library immediately (and fails
when it is missing), so nothing in this project sets ``MUJOCO_GL`` globally: importing and running
MuJoCo tasks needs no GL library at all. :func:`ensure_backend` is called right before a renderer
(:class:`mujoco.Renderer`, or a Gymnasium MuJoCo env with a ``render_mode``) is created:

* ``MUJOCO_GL`` set by the user is honoured (``osmesa``/``egl`` are checked for their library);
* otherwise the first available of OSMesa (Debian ``libosmesa6``, software, deterministic), EGL
  (``libegl1``) and — only with a display — GLFW is picked, and ``MUJOCO_GL`` /
  ``PYOPENGL_PLATFORM`` are set for this process (Gymnasium's renderer reads them when it creates
  its context);
* if ``mujoco`` was already imported, the GL context class it picked at import (GLFW when
  ``MUJOCO_GL`` was unset) is replaced by the chosen backend's, which ``mujoco.Renderer`` looks up
  when it is constructed.

Without any backend a :class:`RuntimeError` names the missing package and the variables.
"""

from __future__ import annotations

import ctypes.util
import os
import sys

#: preference order when ``MUJOCO_GL`` is unset
AUTO_ORDER = ("osmesa", "egl", "glfw")
#: shared library each headless backend needs (as :func:`ctypes.util.find_library` names it)
LIBRARIES = {"osmesa": "OSMesa", "egl": "EGL"}
#: Debian package providing it
PACKAGES = {"osmesa": "libosmesa6", "egl": "libegl1"}
INSTALL_HINT = "sudo apt-get install -y libosmesa6"

_selected: str | None = None


def backend_available(backend: str) -> bool:
    """Whether ``backend``'s system library is present (GLFW: whether there is a display)."""
    if backend in LIBRARIES:
        return ctypes.util.find_library(LIBRARIES[backend]) is not None
    if backend == "glfw":
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True  # anything else mujoco accepts (e.g. "cgl", "wgl"): let mujoco decide


def _missing(backend: str) -> RuntimeError:
    pkg = PACKAGES[backend]
    return RuntimeError(
        f"MuJoCo rendering with MUJOCO_GL={backend} needs lib{LIBRARIES[backend]} (Debian package {pkg!r}), "
        f"which is not installed: run `sudo apt-get install -y {pkg}`, or set MUJOCO_GL to another backend"
    )


def choose_backend() -> str:
    """The backend to use (no side effects); raises :class:`RuntimeError` when none is available."""
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not requested:
        # PYOPENGL_PLATFORM=egl/osmesa alone also fixes the choice (PyOpenGL cannot use another one)
        platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
        requested = platform if platform in LIBRARIES else ""
    if requested:
        if requested in LIBRARIES and not backend_available(requested):
            raise _missing(requested)
        return requested
    for backend in AUTO_ORDER:
        if backend_available(backend):
            return backend
    raise RuntimeError(
        "MuJoCo off-screen rendering needs an OpenGL backend and none was found: install OSMesa with "
        f"`{INSTALL_HINT}` (or EGL: libegl1), or set MUJOCO_GL=osmesa|egl|glfw. "
        "Simulation without rendering needs none."
    )


def ensure_backend() -> str:
    """Choose the backend once per process, export it and make ``mujoco.Renderer`` use it."""
    global _selected
    if _selected is not None:
        return _selected
    backend = choose_backend()
    os.environ["MUJOCO_GL"] = backend
    if backend in LIBRARIES:
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    if gl_context is not None and backend in LIBRARIES:
        # mujoco was imported before MUJOCO_GL was set and holds the GLFW context class: swap it
        import importlib

        try:
            cls = importlib.import_module(f"mujoco.{backend}").GLContext
        except (ImportError, OSError, AttributeError) as err:
            raise RuntimeError(f"{_missing(backend)} (loading it failed: {err!r})") from err
        gl_context.GLContext = cls
        mujoco = sys.modules.get("mujoco")
        if mujoco is not None and hasattr(mujoco, "GLContext"):
            mujoco.GLContext = cls
    _selected = backend
    return backend


__all__ = [
    "AUTO_ORDER",
    "INSTALL_HINT",
    "LIBRARIES",
    "PACKAGES",
    "backend_available",
    "choose_backend",
    "ensure_backend",
]
