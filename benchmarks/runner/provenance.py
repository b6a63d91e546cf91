"""What produced a result: the git commit of the tree and the versions of the packages that matter."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

#: distributions whose versions are recorded with every run
PACKAGES = (
    "policy-search-zoo",
    "numpy",
    "scipy",
    "gymnasium",
    "mujoco",
    "cma",
    "coco-experiment",
    "torch",
    "rliable",
    "ray",
)


def package_versions(packages: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """``name -> version`` (``"not installed"`` where missing); never imports the packages."""
    out = {}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_sha(repo: str | Path | None = None) -> str | None:
    """``HEAD``'s SHA, suffixed ``-dirty`` if tracked files differ from it; ``None`` outside git."""
    repo = Path(repo) if repo else Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=repo,
            capture_output=True,
            text=True,
            check=True,
            timeout=30,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return sha + ("-dirty" if dirty else "")
