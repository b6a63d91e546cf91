"""Executors: run :func:`~benchmarks.runner.trial.execute_trial` over many specs, yield results as they finish.

* ``local`` — a process pool (``spawn`` start method, one trial per worker process at a time);
  ``workers=1`` runs the trials in the calling process.
* ``ray`` — one Ray task per trial (``num_cpus=1``) on the cluster at ``address`` or, without an
  address, on a local Ray instance with ``workers`` CPUs that is shut down afterwards.

Both give identical results: a trial is a pure function of its spec.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from benchmarks.runner.trial import failure

Result = dict[str, Any]
TrialFn = Callable[[dict[str, Any]], Result]

#: keep numerical libraries to one thread per worker (the workers are the parallelism)
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _init_worker() -> None:
    os.environ.update(THREAD_ENV)


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Set :data:`THREAD_ENV` while child processes are started (they inherit it), then restore."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class LocalExecutor:
    """A process pool of ``workers`` processes (``1``: in-process, no pool)."""

    name = "local"

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers

    def run(self, fn: TrialFn, specs: Sequence[dict[str, Any]]) -> Iterator[tuple[int, Result]]:
        """Yield ``(index into specs, result)`` in completion order."""
        if self.workers == 1 or len(specs) <= 1:
            for i, s in enumerate(specs):
                yield i, fn(s)
            return
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_init_worker)
        pending: dict[Any, int] = {}
        try:
            with _single_threaded_children():  # workers are spawned during the submits
                pending = {pool.submit(fn, s): i for i, s in enumerate(specs)}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    try:
                        result = fut.result()
                    except Exception as exc:  # the worker died (segfault, OOM kill) or the pool broke
                        result = failure(f"worker failed: {exc!r}")
                    yield i, result
        finally:  # on Ctrl-C or an error in the caller: drop queued trials, do not wait for running ones
            pool.shutdown(wait=not pending, cancel_futures=True)


class RayExecutor:
    """Every trial a Ray task; ``address=None`` starts (and afterwards stops) a local Ray instance."""

    name = "ray"

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        self.workers = workers
        self.address = address

    def run(self, fn: TrialFn, specs: Sequence[dict[str, Any]]) -> Iterator[tuple[int, Result]]:
        import ray

        started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
            if self.address is None:
                kwargs.update(num_cpus=self.workers)
            else:
                kwargs.update(address=self.address)
            with _single_threaded_children():
                ray.init(**kwargs)
            started = True
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(fn)
            refs = {remote.remote(s): i for i, s in enumerate(specs)}
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    i = refs.pop(ref)
                    try:
                        result = ray.get(ref)
                    except Exception as exc:  # the worker died or the task could not run
                        result = failure(f"ray task failed: {exc!r}")
                    yield i, result
        finally:
            if started:
                ray.shutdown()


def make_executor(name: str, workers: int = 1, address: str | None = None) -> LocalExecutor | RayExecutor:
    """``local`` or ``ray``; anything else raises ``ValueError`` naming the allowed values."""
    if name == "local":
        if address is not None:
            raise ValueError("--address is only meaningful with --executor ray")
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise ValueError(f"unknown executor {name!r}; allowed: 'local', 'ray'")
