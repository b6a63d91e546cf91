"""MuJoCo's OpenGL backend is chosen when a renderer is created: importing and simulating needs none."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from system_deps import missing, require_module, under_ci

from episodic_envs import mujoco_gl

require_module("mujoco", "mujoco")


@pytest.fixture
def no_gl(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    """A process that has chosen nothing yet, on a machine without any GL library or display."""
    monkeypatch.setattr(mujoco_gl, "_selected", None)
    for var in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(mujoco_gl.ctypes.util, "find_library", lambda name: None)
    return monkeypatch


def test_no_backend_names_the_package(no_gl: pytest.MonkeyPatch) -> None:
    with pytest.raises(RuntimeError, match=r"apt-get install -y libosmesa6.*MUJOCO_GL"):
        mujoco_gl.choose_backend()
    no_gl.setenv("MUJOCO_GL", "osmesa")  # asked for explicitly, but not installed
    with pytest.raises(RuntimeError, match=r"MUJOCO_GL=osmesa needs libOSMesa \(Debian package 'libosmesa6'\)"):
        mujoco_gl.choose_backend()
    no_gl.setenv("MUJOCO_GL", "egl")
    with pytest.raises(RuntimeError, match="libegl1"):
        mujoco_gl.choose_backend()


def test_renderer_creation_raises_the_clear_error(no_gl: pytest.MonkeyPatch) -> None:
    import mujoco

    from episodic_envs import mujoco_core as mc

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    state = np.zeros((1, mujoco.mj_stateSize(model, mc.FULL_STATE)))
    with pytest.raises(RuntimeError, match="libosmesa6"):
        mc.render_states(model, state, width=16, height=16)
    assert "MUJOCO_GL" not in os.environ  # nothing was exported


def test_choice_order(no_gl: pytest.MonkeyPatch) -> None:
    found = {"OSMesa", "EGL"}
    no_gl.setattr(mujoco_gl.ctypes.util, "find_library", lambda name: f"lib{name}.so" if name in found else None)
    assert mujoco_gl.choose_backend() == "osmesa"
    found.discard("OSMesa")
    assert mujoco_gl.choose_backend() == "egl"
    no_gl.setenv("PYOPENGL_PLATFORM", "osmesa")  # PyOpenGL is pinned to OSMesa: no other choice
    with pytest.raises(RuntimeError, match="libosmesa6"):
        mujoco_gl.choose_backend()
    no_gl.delenv("PYOPENGL_PLATFORM")
    found.clear()
    no_gl.setenv("DISPLAY", ":0")
    assert mujoco_gl.choose_backend() == "glfw"
    no_gl.setenv("MUJOCO_GL", "GLFW")  # the user's choice wins, as mujoco spells it
    assert mujoco_gl.choose_backend() == "glfw"


def test_import_and_evaluate_without_mujoco_gl() -> None:
    """A fresh interpreter with no GL variables imports mujoco and runs a MuJoCo task, rendering nothing."""
    code = (
        "import os, sys, gymnasium as gym, numpy as np, registry\n"
        "env = gym.make('pszoo/HopperJumpProMP-v0').unwrapped\n"
        "out = env.evaluate(np.zeros((2, env.param_dim)), seeds=0)\n"
        "assert np.isfinite(out['return']).all()\n"
        "assert 'MUJOCO_GL' not in os.environ and 'OpenGL' not in sys.modules\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    res = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


def test_backend_is_switched_after_import() -> None:
    """mujoco imported without MUJOCO_GL holds the GLFW context class; the first renderer gets the chosen one."""
    if mujoco_gl.ctypes.util.find_library("OSMesa") is None:
        missing(f"OSMesa not installed: `{mujoco_gl.INSTALL_HINT}`")
    code = (
        "import os, mujoco, numpy as np\n"
        "from episodic_envs import mujoco_core as mc\n"
        "m = mujoco.MjModel.from_xml_string(\"<mujoco><worldbody><light pos='0 0 1'/>"
        "<geom size='0.1' rgba='1 0 0 1'/></worldbody></mujoco>\")\n"
        "s = np.zeros((1, mujoco.mj_stateSize(m, mc.FULL_STATE)))\n"
        "f = mc.render_states(m, s, width=32, height=24)[0]\n"
        "assert f.shape == (24, 32, 3) and f.std() > 0, f.std()\n"
        "r = mujoco.Renderer(m, 8, 8)\n"
        "print(os.environ['MUJOCO_GL'], [c.__module__ for c in type(r._gl_context).__mro__][1])\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    res = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["osmesa", "mujoco.osmesa"]


def test_under_ci_a_missing_requirement_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    assert under_ci()
    with pytest.raises(pytest.fail.Exception, match="required under CI=true"):
        missing("libfoo not installed: `sudo apt-get install -y libfoo`")
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="libfoo"):
        missing("libfoo not installed: `sudo apt-get install -y libfoo`")
