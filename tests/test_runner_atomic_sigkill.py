"""Fault injection: SIGKILL the runner at random moments, also during ``--rerun``, and resume each time.

After every kill: no finished run is lost, no run or iteration row is duplicated, every run is
either complete or has no rows. At the end the rows equal those of an uninterrupted run, and after
the interrupted ``--rerun`` every run has been recomputed. ``PSZOO_KILL_SEED`` picks other moments.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest
from runner_interrupts import query, slow_config, snapshot_of, start_bench

N_RUNS = 8
KILLS = 20
SEED = int(os.environ.get("PSZOO_KILL_SEED", "14"))


def _config(tmp_path: Path) -> Path:
    return slow_config(tmp_path, "faults.yaml", budget=32, delay=0.01, popsize=4)  # ~0.1 s per run


class Runner:
    """Starts ``pszoo bench`` on one config and database; kills it (SIGKILL, the runner process only)."""

    def __init__(self, config: Path, db: Path, log: Path) -> None:
        self.config, self.db, self.log = config, db, log

    def start(self, workers: int = 1, rerun: bool = False) -> subprocess.Popen:
        self.started = time.time()
        with self.log.open("ab") as log:
            return start_bench(
                self.config, self.db, workers=workers, rerun=rerun, stdout=subprocess.DEVNULL, stderr=log
            )

    def progress(self) -> int | None:
        """How many results the runner started last has recorded; ``None`` before it claimed its runs."""
        n = query(self.db, f"SELECT COUNT(*) FROM runs WHERE finished_at >= {self.started}")
        claimed = query(self.db, f"SELECT COUNT(*) FROM claims WHERE claimed_at >= {self.started}")
        if not n or (n[0][0] == 0 and claimed[0][0] == 0):
            return None
        return n[0][0]

    def kill_after(self, proc: subprocess.Popen, delay: float, after_results: int | None = None) -> bool:
        """SIGKILL ``proc`` ``delay`` s after its start (or after it claimed its runs and recorded
        ``after_results`` results), unless it finished first (then it must have succeeded); killed?"""
        deadline = time.monotonic() + 60
        while after_results is not None and proc.poll() is None:
            n = self.progress()
            if n is not None and n >= after_results:
                break
            assert time.monotonic() < deadline, "the runner made no progress"
            time.sleep(0.005)
        try:
            rc = proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
            try:  # its workers exit by themselves; make sure nothing is left either way
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            return True
        assert rc == 0, self.log.read_text()
        return False

    def complete(self, rerun: bool = False) -> float:
        t0 = time.monotonic()
        assert self.start(rerun=rerun).wait(timeout=120) == 0, self.log.read_text()
        return time.monotonic() - t0


def _check(db: Path) -> dict:
    """Invariants of the store after a kill; its snapshot."""
    snap = snapshot_of(db)
    for key, (status, n_iterations, *_, rows) in snap.items():
        if status == "done":
            assert len(rows) == n_iterations and [r[0] for r in rows] == list(range(n_iterations)), key
        else:
            assert rows == [], f"{key} is {status} but has {len(rows)} iteration rows"
    ((n_rows,),) = query(db, "SELECT COUNT(*) FROM iterations")
    assert n_rows == sum(len(v[-1]) for v in snap.values())  # no stray rows of vanished attempts
    return snap


@pytest.mark.slow
def test_random_sigkills_lose_nothing_and_match_an_uninterrupted_run(tmp_path: Path) -> None:
    config = _config(tmp_path)
    clean = Runner(config, tmp_path / "clean.sqlite", tmp_path / "clean.log")
    period = clean.complete()  # an uninterrupted run, and how long one takes (start-up included)
    expected = snapshot_of(clean.db)
    assert len(expected) == N_RUNS and {v[0] for v in expected.values()} == {"done"}
    ((per_run,),) = query(clean.db, f"SELECT (MAX(finished_at) - MIN(finished_at)) / {N_RUNS - 1} FROM runs")
    rng = random.Random(SEED)
    runner = Runner(config, tmp_path / "killed.sqlite", tmp_path / "killed.log")

    def kill_at_random(proc: subprocess.Popen, todo: int) -> bool:
        """Mostly while one of its ``todo`` trials runs or is written; sometimes anywhere, start-up included."""
        if rng.random() < 0.75:
            return runner.kill_after(proc, rng.uniform(0.0, per_run), after_results=rng.randrange(max(todo, 1)))
        return runner.kill_after(proc, rng.uniform(0.05, period))

    kills, done = 0, set()
    while kills < KILLS // 2:  # phase 1: the grid from scratch, resumed after every kill
        proc = runner.start(workers=rng.choice([1, 1, 2]))
        kills += kill_at_random(proc, N_RUNS - len(done))
        snap = _check(runner.db)
        now_done = {k for k, v in snap.items() if v[0] == "done"}
        assert done <= now_done, f"finished runs lost: {done - now_done}"
        assert all(snap[k] == expected[k] for k in now_done)
        done = now_done
        if len(done) == N_RUNS:
            break
    runner.complete()
    assert _check(runner.db) == expected

    # phase 2: --rerun, killed after its claims are in, then random kills of resumes (and of new reruns)
    proc = runner.start(rerun=True)
    rerun_started = runner.started
    kills += runner.kill_after(proc, rng.uniform(0.0, per_run), after_results=rng.randrange(N_RUNS))
    while True:
        assert _check(runner.db) == expected  # every finished result is still there, whole and unchanged
        if kills >= KILLS:
            break
        pending = query(runner.db, "SELECT COUNT(*) FROM claims")[0][0]
        rerun = pending == 0 or rng.random() < 0.2
        proc = runner.start(workers=rng.choice([1, 1, 2]), rerun=rerun)
        kills += kill_at_random(proc, N_RUNS if rerun else pending)
    runner.complete()  # resume: the same command without --rerun finishes the rerun

    assert _check(runner.db) == expected
    assert query(runner.db, "SELECT COUNT(*) FROM claims") == [(0,)]
    finished = [r[0] for r in query(runner.db, "SELECT finished_at FROM runs")]
    assert len(finished) == N_RUNS and min(finished) > rerun_started  # every run was recomputed by the rerun
