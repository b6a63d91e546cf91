"""Worker faults on the local executor: a dying worker fails only its own trial; workers die with the runner."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import test_runner_crash_fakes
import yaml
from test_runner_fakes import fake_config

from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid
from benchmarks.runner.store import Store

ROOT = Path(__file__).resolve().parents[1]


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


def _children(pid: int) -> set[int]:
    """Live (not zombie) worker processes whose parent is ``pid``."""
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == pid and state != "Z" and b"spawn_main" in cmdline:
            out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_runner_is_sigkilled(tmp_path: Path) -> None:
    """kill -9 of the runner alone (not its process group): its busy and idle workers exit by themselves."""
    cfg = _victim_config(tmp_path, hold=60.0)  # one worker busy for a minute
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": 0.2}  # the other one busy for a few seconds
    config = tmp_path / "orphans.yaml"
    config.write_text(yaml.safe_dump(cfg))
    cmd = [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--db", str(tmp_path / "r.sqlite")]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [*cmd, "--workers", "2", "--no-progress"],
        cwd=ROOT,
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    workers: set[int] = set()
    try:
        _wait_for_pid(tmp_path / "victim.pid")
        deadline = time.monotonic() + 30
        while len(workers) < 2:
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else "runner exited"
            assert time.monotonic() < deadline, f"expected 2 workers, found {workers}"
            workers = _children(proc.pid)
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)  # the runner only, as the OOM killer or `kill -9 <pid>` would
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [w for w in workers if _alive(w)], "workers outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for w in workers:  # clean up whatever a failure left behind
            if _alive(w):
                os.kill(w, signal.SIGKILL)
