"""Native (C++) kernels of the learners and the fused evaluation, loaded with ctypes.

They are built by the project's one builder, :func:`swarm_envs.native.build` (``g++ -O3 -march=native``,
cached per host under ``$PSZOO_NATIVE_CACHE`` by the SHA-256 of source, headers, compiler, flags and CPU;
:class:`NativeBuildError` names a missing compiler or a failed build). It lives in the lowest layer so that
the environments can have kernels of their own without importing :mod:`algos`; here the include folder is
this package (``vec8.h`` is shared by every build and hashed into every build key). :func:`load` builds
(once per process) a source of this package: ``set_actor_critic.cpp`` and ``running_norm.cpp`` (SB3's
rollout, :mod:`algos.sb3_native`), ``set_trpo.cpp`` (swarm TRPO's rollout and update,
:mod:`algos.policies.native_set`) and ``fused_set_policy.cpp`` (the fused swarm evaluation,
``benchmarks.swarm_eval.fused``; ``benchmarks.native`` is its deprecated alias).
"""

from __future__ import annotations

import ctypes
import shutil  # noqa: F401  (tests patch ``native.shutil.which``: the module the builder looks compilers up with)
from pathlib import Path

from swarm_envs.native import COMPILERS, FLAGS, NativeBuildError, cache_dir, compiler
from swarm_envs.native import build as _build
from swarm_envs.native import build_key as _shared_build_key
from swarm_envs.native import headers as _shared_headers

SOURCE_DIR = Path(__file__).resolve().parent

_LOADED: dict[str, ctypes.CDLL] = {}


def _headers() -> list[Path]:
    """The shared headers every build may include (``algos/native/*.h``, on the include path)."""
    return _shared_headers(SOURCE_DIR)


def _build_key(source: bytes, cxx: str) -> str:
    return _shared_build_key(source, cxx, SOURCE_DIR, FLAGS)


def build(src: Path) -> ctypes.CDLL:
    """The shared library built from the C++ source ``src`` with this package's headers on the include
    path (built on first use on this host, then taken from the cache). Not memoised: callers keep the
    library (:func:`load`)."""
    return _build(Path(src), include_dir=SOURCE_DIR)


def load(name: str) -> ctypes.CDLL:
    """The shared library built from ``<name>.cpp`` of this package (built on first use, then cached)."""
    if name not in _LOADED:
        _LOADED[name] = build(SOURCE_DIR / f"{name}.cpp")
    return _LOADED[name]


__all__ = ["COMPILERS", "FLAGS", "NativeBuildError", "build", "cache_dir", "compiler", "load"]
