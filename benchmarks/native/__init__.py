"""Native (C++) kernels of the benchmark layer (``fused_set_policy.cpp``): :func:`load` builds a source
of this package once per process with :func:`algos.native.build` (the system C++ compiler, cached per
host under ``$PSZOO_NATIVE_CACHE``; see :mod:`algos.native`) and returns the :class:`ctypes.CDLL`. A
missing compiler or a failed build raises :class:`NativeBuildError`.
"""

from __future__ import annotations

import ctypes
import shutil  # noqa: F401  (kept as an attribute: tests patch ``native.shutil.which``)
from pathlib import Path

from algos.native import COMPILERS, FLAGS, NativeBuildError, build, cache_dir, compiler

SOURCE_DIR = Path(__file__).resolve().parent

_LOADED: dict[str, ctypes.CDLL] = {}


def load(name: str) -> ctypes.CDLL:
    """The shared library built from ``<name>.cpp`` of this package (built on first use, then cached)."""
    if name not in _LOADED:
        _LOADED[name] = build(SOURCE_DIR / f"{name}.cpp")
    return _LOADED[name]


__all__ = ["COMPILERS", "FLAGS", "NativeBuildError", "SOURCE_DIR", "build", "cache_dir", "compiler", "load"]
