"""Training-state files of resumable learners (one atomic ``torch.save`` of ``{"state", "extra"}``)
and the two file primitives the learners' files share: :func:`atomic_torch_save` and, for
weights-only policy checkpoints, :func:`read_weights`.

A state holds numpy arrays, generator states and env state, so it is read back with
``weights_only=False`` (a pickle): load only state files you wrote. The shareable artefact of a
trained policy is its weights-only checkpoint, not this file.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch


def atomic_torch_save(obj: Any, path: str | Path) -> Path:
    """``torch.save(obj)`` to ``path`` atomically (a temporary file beside it, then a rename: a reader
    sees the old file or the new one, never a part); makes the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_state(path: str | Path, state: Mapping[str, Any], extra: Mapping[str, Any] | None = None) -> Path:
    """Write ``{"state": state, "extra": extra}`` to ``path`` atomically (:func:`atomic_torch_save`)."""
    return atomic_torch_save({"state": dict(state), "extra": dict(extra or {})}, path)


def read_weights(path: str | Path, error: type[Exception] = ValueError, expected: str = "") -> Any:
    """``torch.load(path, weights_only=True)`` (nothing in the file runs) of a file that must be a
    complete zip archive (``torch.save``'s format): a missing, empty, truncated or corrupt file (a
    member failing its CRC) raises ``error`` naming the file, its size and ``expected`` (what it
    should have been)."""
    path = Path(path)
    if not path.is_file():
        raise error(f"checkpoint {path} does not exist")
    size = path.stat().st_size
    expected = f"expected a complete zip archive {expected}".rstrip()
    if size == 0:
        raise error(f"checkpoint {path} is empty (0 bytes); {expected}")
    if not zipfile.is_zipfile(path):
        raise error(f"checkpoint {path} ({size} bytes) is truncated or corrupt: no zip end record found; {expected}")
    try:
        with zipfile.ZipFile(path) as zf:
            bad = zf.testzip()
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise error(f"checkpoint {path} ({size} bytes) is truncated or corrupt ({exc}); {expected}") from None
    if bad is not None:
        raise error(f"checkpoint {path} ({size} bytes) is corrupt: member {bad!r} fails its CRC; {expected}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise error(f"checkpoint {path} ({size} bytes) is corrupt or not a torch file ({exc}); {expected}") from None


def read_state(path: str | Path, what: str = "training state") -> dict[str, Any]:
    """``{"state", "extra"}`` of a :func:`write_state` file; a missing, truncated or foreign file raises
    ``ValueError`` naming it."""
    path = Path(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise ValueError(f"{what} {path} does not exist") from None
    except Exception as exc:
        raise ValueError(f"{what} {path} is truncated or corrupt ({type(exc).__name__}: {exc})") from None
    if not isinstance(payload, dict) or not isinstance(payload.get("state"), Mapping):
        raise ValueError(f"{path} is not a {what} file")
    return {"state": payload["state"], "extra": dict(payload.get("extra") or {})}
