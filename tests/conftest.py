"""Test-wide settings: headless back-ends for pygame and matplotlib.

MuJoCo's OpenGL backend is deliberately not set here: ``MUJOCO_GL`` makes ``import mujoco`` load
that library, and tests that render ask for it through :func:`system_deps.require_gl`.
"""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
