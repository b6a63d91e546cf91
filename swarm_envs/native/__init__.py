"""Native (C++) kernels: the project's one builder, and the swarm core's own kernels.

:func:`build` compiles one C++ source into a shared library with ``g++`` (or ``$CXX``, ``c++``,
``clang++``: the first found) at ``-O3`` for the host's vector ISA (``-march=native``), caches it under
``$PSZOO_NATIVE_CACHE`` (default ``~/.cache/pszoo/native``) keyed by the SHA-256 of the source and of the
headers of its include folder, the compiler's version, the flags and the CPU's feature flags, and returns
the loaded :class:`ctypes.CDLL`. No Python build dependency (ninja, pybind11) is needed, only the compiler
that ``.ci/sysdeps.sh`` installs. A missing compiler or a failed build raises :class:`NativeBuildError`
naming the compiler, the command and its output.

The builder lives here, in the lowest layer, so that the environments can have kernels without importing
:mod:`algos` (layering: ``swarm_envs`` imports neither ``algos``, ``registry`` nor ``benchmarks``);
:mod:`algos.native` builds the learners' kernels with it. The swarm core's kernels
(``swarm_core.cpp``, :mod:`swarm_envs.native.core_kernels`) are built with :data:`EXACT_FLAGS`: no FMA
contraction, glibc's ``sin``/``cos`` (the ones numpy calls), so they reproduce the numpy core bit for bit.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: compilers tried in order after ``$CXX``
COMPILERS = ("g++", "c++", "clang++")
#: flags of every build (IEEE arithmetic, no -ffast-math; FMA contraction allowed, no FP traps or errno)
FLAGS = ("-O3", "-march=native", "-std=c++17", "-shared", "-fPIC", "-ffp-contract=fast", "-fno-math-errno",
         "-fno-trapping-math")  # fmt: skip
#: extra flags of kernels that must equal numpy bitwise: no FMA contraction (each product rounded as numpy does)
EXACT_FLAGS = ("-ffp-contract=off",)
SOURCE_DIR = Path(__file__).resolve().parent

_LOADED: dict[str, ctypes.CDLL] = {}


class NativeBuildError(RuntimeError):
    """A native kernel could not be built (no C++ compiler, or the compiler failed)."""


def compiler() -> str:
    """The C++ compiler's path (``$CXX`` first); :class:`NativeBuildError` when there is none."""
    names = [os.environ["CXX"]] if os.environ.get("CXX") else []
    for name in (*names, *COMPILERS):
        path = shutil.which(name)
        if path:
            return path
    tried = ", ".join((*names, *COMPILERS))
    raise NativeBuildError(f"no C++ compiler found on PATH (tried {tried}); the native kernels need one: "
                           "`sudo apt-get install -y g++` (.ci/sysdeps.sh) or set $CXX")  # fmt: skip


def cache_dir() -> Path:
    """Where built libraries are cached (``$PSZOO_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/pszoo/native``)."""
    env = os.environ.get("PSZOO_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pszoo" / "native"


def _cpu_flags() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                return line
    except OSError:
        pass
    return platform.processor()


def headers(include_dir: Path) -> list[Path]:
    """The headers a build may include (``include_dir/*.h``, on the include path)."""
    return sorted(Path(include_dir).glob("*.h"))


def build_key(source: bytes, cxx: str, include_dir: Path, flags: Sequence[str] = FLAGS) -> str:
    """The cache key of ``source`` built by ``cxx`` with ``flags`` and the headers of ``include_dir``."""
    try:
        version = subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        raise NativeBuildError(f"C++ compiler {cxx} does not run: {exc}") from None
    h = hashlib.sha256(source)
    for header in headers(include_dir):  # an edited header rebuilds every kernel
        h.update(b"\0" + header.name.encode() + b"\0" + header.read_bytes())
    for part in (cxx, version, " ".join(flags), platform.machine(), _cpu_flags()):
        h.update(b"\0" + part.encode())
    return h.hexdigest()[:20]


def build(src: Path, include_dir: Path | None = None, extra_flags: Sequence[str] = ()) -> ctypes.CDLL:
    """The shared library built from the C++ source ``src`` (built on first use on this host, then
    taken from the cache), with ``include_dir`` (default: the source's folder) on the include path and
    ``extra_flags`` after :data:`FLAGS`. Not memoised: callers keep the library."""
    src = Path(src)
    if not src.is_file():
        raise NativeBuildError(f"no native source {src}")
    inc = src.parent if include_dir is None else Path(include_dir)
    flags = (*FLAGS, *extra_flags)
    source = src.read_bytes()
    cxx = compiler()
    out = cache_dir() / f"{src.stem}-{build_key(source, cxx, inc, flags)}.so"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)  # concurrent builders each write their own
        os.close(fd)
        cmd = [cxx, *flags, f"-I{inc}", str(src), "-o", tmp]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError) as exc:
            os.unlink(tmp)
            raise NativeBuildError(f"building {src.name} failed: {' '.join(cmd)}: {exc}") from None
        if res.returncode != 0:
            os.unlink(tmp)
            raise NativeBuildError(f"building {src.name} failed ({' '.join(cmd)}, exit {res.returncode}):\n"
                                   f"{res.stderr.strip()}")  # fmt: skip
        os.replace(tmp, out)
    try:
        return ctypes.CDLL(str(out))
    except OSError as exc:
        raise NativeBuildError(f"cannot load the built kernel {out}: {exc}") from None


def load(name: str) -> ctypes.CDLL:
    """The swarm core's library built from ``<name>.cpp`` of this package with :data:`EXACT_FLAGS`."""
    if name not in _LOADED:
        _LOADED[name] = build(SOURCE_DIR / f"{name}.cpp", extra_flags=EXACT_FLAGS)
    return _LOADED[name]


__all__ = ["COMPILERS", "EXACT_FLAGS", "FLAGS", "NativeBuildError", "build", "build_key", "cache_dir", "compiler",
           "headers", "load"]  # fmt: skip
