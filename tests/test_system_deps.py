"""The optional-dependency helper and the CI skip rule (issue 16.3): a missing package skips, or
fails under ``CI=true``; a broken install is an error everywhere; under CI a skipped test fails the run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from system_deps import require_module

TESTS = Path(__file__).resolve().parent


def test_missing_package_skips_or_fails_under_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match=r"'no_such_pkg_xyz' is not installed.*\.\[bbo\]"):
        require_module("no_such_pkg_xyz.sub", "bbo")
    monkeypatch.setenv("CI", "true")
    with pytest.raises((pytest.fail.Exception, pytest.skip.Exception)) as err:  # a skip here must not pass
        require_module("no_such_pkg_xyz", "bbo")
    assert err.type is pytest.fail.Exception and "required under CI=true" in str(err.value)
    assert require_module("json", "dev").dumps([1]) == "[1]"


def test_broken_install_is_an_error_not_a_skip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "halfpkg_xyz.py").write_text("import no_such_dependency_xyz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(ModuleNotFoundError, match="no_such_dependency_xyz"):
        require_module("halfpkg_xyz", "dev")


def test_a_skip_fails_the_run_under_ci(tmp_path: Path) -> None:
    (tmp_path / "test_probe.py").write_text(
        "import pytest\n\ndef test_ok():\n    pass\n\ndef test_skipped():\n    pytest.skip('probe')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(TESTS)
    cmd = [sys.executable, "-m", "pytest", "-p", "conftest", "-p", "no:cacheprovider", "-q", str(tmp_path)]
    local = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert local.returncode == 0 and "skipped: 1" in local.stdout, local.stdout
    ci = subprocess.run(cmd, capture_output=True, text=True, env={**env, "CI": "true"}, cwd=tmp_path)
    assert ci.returncode == 1 and "skipped: 1 (CI=true: none allowed)" in ci.stdout, ci.stdout
    (tmp_path / "test_probe.py").write_text("def test_ok():\n    pass\n")
    clean = subprocess.run(cmd, capture_output=True, text=True, env={**env, "CI": "true"}, cwd=tmp_path)
    assert clean.returncode == 0 and "skipped: 0" in clean.stdout, clean.stdout
