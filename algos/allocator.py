"""Keep large temporary buffers in the heap (glibc ``mallopt``): no page fault per torch op.

glibc serves every allocation above its mmap threshold (128 KiB at start, raised dynamically up to
32 MiB) with a fresh ``mmap`` and returns it to the kernel on free. PyTorch's CPU tensors are not
cached, so a training loop whose activations are a few MiB (the swarm TRPO's value fit: 640 samples
x 19 neighbours x 64 features = 3 MiB per tensor) maps, faults in and unmaps the same pages at every
op: about a thousand minor page faults and a third of the CPU time per minibatch step, spent
zeroing pages in the kernel. Raising the mmap and trim thresholds keeps freed buffers in the heap
for reuse. Numerics are unchanged (only where buffers live); the cost is that the process's
resident memory does not shrink back after a peak, which is why this is a per-learner option.

The setting is process wide and can only be raised here (never lowered again by this module).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: buffers up to this size are served from (and returned to) the heap
HEAP_LIMIT = 256 * 1024 * 1024

_applied = False


def keep_buffers_in_heap(limit: int = HEAP_LIMIT) -> bool:
    """Raise glibc's mmap and trim thresholds to ``limit`` bytes (once per process).

    Returns ``True`` when the thresholds are in effect (now or from an earlier call), ``False``
    where the C library has no ``mallopt`` (not glibc, e.g. macOS or musl): nothing is changed
    there. ``limit`` must be a positive int of at most 1 GiB.
    """
    global _applied
    if isinstance(limit, bool) or not isinstance(limit, int) or not 0 < limit <= 1 << 30:
        raise ValueError(f"limit must be a positive int of at most 1 GiB (bytes), got {limit!r}")
    if _applied:
        return True
    if not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _applied = bool(mallopt(_M_MMAP_THRESHOLD, limit)) and bool(mallopt(_M_TRIM_THRESHOLD, limit))
    return _applied
