"""Worker faults on the local executor: a dying worker fails only its own trial."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import test_runner_crash_fakes
from test_runner_fakes import fake_config

from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid
from benchmarks.runner.store import Store


def _victim_config(tmp_path: Path, hold: float = 60.0, delay: float = 0.0) -> dict:
    """3 seeds × (victim task, quad task); the first victim trial to start waits ``hold`` s to be killed."""
    cfg = fake_config(tmp_path, seeds=3, budget=32)
    cfg["imports"] = [*cfg["imports"], test_runner_crash_fakes.PATH]
    victim = {"pidfile": str(tmp_path / "victim.pid"), "hold": hold, "delay": delay}
    cfg["tasks"] = {"victim": {"id": "fake/Victim-v0", "kwargs": victim}, **cfg["tasks"]}
    return cfg


def _wait_for_pid(path: Path, timeout: float = 60.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            return int(path.read_text())
        except (FileNotFoundError, ValueError):
            time.sleep(0.02)
    raise AssertionError(f"no pid in {path} after {timeout} s")


def test_sigkilled_worker_fails_only_its_trial(tmp_path: Path) -> None:
    specs = expand(parse_config(_victim_config(tmp_path), "t"))
    killed: list[int] = []

    def kill_victim() -> None:
        pid = _wait_for_pid(tmp_path / "victim.pid")
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_victim, daemon=True)
    killer.start()
    with Store(tmp_path / "r.sqlite") as store:
        report = run_grid(specs, store, LocalExecutor(2), progress=False)
        failed, done = store.runs(status="failed"), store.runs(status="done")
    killer.join(5)
    assert killed, "the victim never announced itself"
    assert report.done == 5 and len(done) == 5, report.failed
    assert len(report.failed) == 1 and len(failed) == 1
    label, msg = report.failed[0]
    assert label.startswith("es@victim#s") and label in msg
    assert f"pid {killed[0]}" in msg and "killed by signal SIGKILL" in msg
    assert failed[0]["task"] == "victim" and "worker failed" in failed[0]["error"]


def test_exiting_worker_fails_only_its_trials(tmp_path: Path) -> None:
    cfg = fake_config(tmp_path, seeds=2, budget=32)
    cfg["tasks"]["boom"] = {"id": "fake/Quadratic-v0", "kwargs": {"crash": True}}  # os._exit(3) mid-trial
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": 0.01}
    specs = expand(parse_config(cfg, "t"))
    with Store(tmp_path / "r.sqlite") as store:
        report = run_grid(specs, store, LocalExecutor(2), progress=False)
        runs = store.runs(status=None)
    assert report.done == 2 and sorted(label for label, _ in report.failed) == ["es@boom#s0", "es@boom#s1"]
    assert all("exit code 3" in msg and label in msg for label, msg in report.failed)
    assert {(r["task"], r["status"]) for r in runs} == {("quad", "done"), ("boom", "failed")}
