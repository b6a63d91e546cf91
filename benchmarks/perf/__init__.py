"""Throughput benchmarks of the envs and optimizers (not timed tests).

Every script runs as a module from the repository root, ``python -m benchmarks.perf.<name>`` (the
form README, ``make perf`` (:mod:`benchmarks.perf.suite`) and every record's ``command`` use), so the
repository is importable and no script edits ``sys.path``. Scripts that time numpy / torch work call
:func:`one_blas_thread` when run, before numpy is imported::

    from benchmarks.perf import one_blas_thread

    if __name__ == "__main__":  # before numpy is imported
        one_blas_thread()

    import numpy as np
"""

from __future__ import annotations

import os

#: one BLAS / OpenMP thread: on a busy 2-core machine multi-threaded BLAS on small matrices stalls
#: for milliseconds, so the perf scripts and their child processes time single-threaded work
ONE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def one_blas_thread() -> None:
    """Set :data:`ONE_THREAD_ENV` in this process's environment where a variable is not set already
    (it takes effect only for libraries loaded afterwards: call it before importing numpy / torch)."""
    for var, value in ONE_THREAD_ENV.items():
        os.environ.setdefault(var, value)


__all__ = ["ONE_THREAD_ENV", "one_blas_thread"]
