"""The one place where tests ask for things outside the virtualenv (system packages, data).

Each ``require_*`` returns what was found, or — when it is missing — skips the calling test with a
reason naming the Debian package and the install command, except under CI (``CI=true``), where a
missing requirement fails the test: CI installs them (``.ci/sysdeps.sh``), so a skip there would
only hide a broken set-up. ``make venv`` installs the packages itself when run as root with apt.
"""

from __future__ import annotations

import os
import shutil
from typing import NoReturn

import pytest

#: the command ``.ci/sysdeps.sh`` prints when it cannot install the packages itself
APT_INSTALL = "sudo apt-get install -y libosmesa6 chromium"
#: executable names of a Chromium (Debian: ``chromium``)
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def under_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() == "true"


def missing(reason: str) -> NoReturn:
    """Skip the calling test with ``reason`` — or fail it under CI."""
    if under_ci():
        pytest.fail(f"{reason} (required under CI=true)")
    pytest.skip(reason)


def require_gl() -> str:
    """An OpenGL backend for MuJoCo's off-screen renderer (exported for this process); its name."""
    from episodic_envs.mujoco_gl import ensure_backend

    try:
        return ensure_backend()
    except RuntimeError as err:
        missing(str(err))


def require_chromium() -> str:
    """The path of a Chromium executable (Debian package ``chromium``)."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    missing(f"no Chromium found on PATH (tried {', '.join(CHROMIUM_NAMES)}): `sudo apt-get install -y chromium`")
