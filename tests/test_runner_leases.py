"""Several runners on one database: leases let them share a grid, and a runner whose grid is taken
refuses with a clear message (issue 14.4); claims of dead runners are taken over; a corrupt file is
a clear error (issue 14.7)."""

from __future__ import annotations

import os
import socket
import sqlite3
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from test_runner_fakes import fake_config

from benchmarks.cli import main as cli_main
from benchmarks.runner.config import parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.runner import run_grid, summarize
from benchmarks.runner.store import GridTaken, LeaseLost, Store, StoreError, owner_alive, process_owner

ROOT = Path(__file__).resolve().parents[1]


def _config(tmp_path: Path, seeds: int, delay: float, name: str = "grid.yaml") -> Path:
    cfg = fake_config(tmp_path, seeds=seeds, budget=32)
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": delay}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


def _start(config: Path, db: Path, log: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--db", str(db), "--workers", "1"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with log.open("wb") as out:
        return subprocess.Popen([*cmd, "--no-progress"], cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)


def _wait_for_claims(db: Path, proc: subprocess.Popen, n: int) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            con = sqlite3.connect(db, timeout=10)
            try:
                if con.execute("SELECT COUNT(*) FROM claims WHERE owner IS NOT NULL").fetchone()[0] >= n:
                    return
            finally:
                con.close()
        except sqlite3.OperationalError:
            pass
        time.sleep(0.05)
    raise AssertionError(f"runner did not claim {n} runs (exit {proc.poll()})")


def _attempts(db: Path) -> dict[int, tuple[str, int]]:
    with Store(db) as store:
        return {r["seed"]: (r["status"], r["attempts"]) for r in store.runs(status=None)}


@pytest.mark.slow
def test_second_runner_on_a_taken_grid_refuses_and_nothing_runs_twice(tmp_path: Path) -> None:
    config, db = _config(tmp_path, seeds=3, delay=1.0), tmp_path / "r.sqlite"  # ~5 s per run
    first = _start(config, db, tmp_path / "first.log")
    _wait_for_claims(db, first, 3)
    second = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--db", str(db), "--no-progress"],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert first.poll() is None, "the first runner finished before the second started: make the runs slower"
    assert second.returncode == 3, second.stderr
    assert "claimed by another runner" in second.stderr and f":{first.pid}:" in second.stderr
    assert first.wait(timeout=300) == 0, (tmp_path / "first.log").read_text()
    assert _attempts(db) == {s: ("done", 1) for s in range(3)}  # every run computed once


@pytest.mark.slow
def test_two_runners_share_a_grid(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    small = _config(tmp_path, seeds=2, delay=1.0, name="small.yaml")  # seeds 0, 1; ~5 s per run
    first = _start(small, db, tmp_path / "first.log")
    _wait_for_claims(db, first, 2)
    big = _config(tmp_path, seeds=4, delay=1.0, name="big.yaml")  # the same trials plus seeds 2, 3
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "bench", str(big), "--db", str(db), "--no-progress", "--workers", "1"],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "run(s) left to another runner on this database" in out.stdout and "4 runs: 2 run now" in out.stdout
    assert first.wait(timeout=300) == 0
    assert _attempts(db) == {s: ("done", 1) for s in range(4)}


def _specs(tmp_path: Path, seeds: int = 2):
    return expand(parse_config(fake_config(tmp_path, seeds=seeds, budget=16), tmp_path / "c.yaml"))


def _steal(db: Path, run_ids, owner: str, lease_until: float) -> None:
    con = sqlite3.connect(db, timeout=10)
    with con:
        rows = [(owner, lease_until, r) for r in run_ids]
        con.executemany("UPDATE claims SET owner=?, lease_until=? WHERE run_id=?", rows)
    con.close()


def test_claims_of_dead_or_expired_runners_are_taken_over(tmp_path: Path) -> None:
    specs = _specs(tmp_path, seeds=3)
    ids = [s.run_id for s in specs]
    host = socket.gethostname()
    with Store(tmp_path / "r.sqlite") as store:
        assert store.claim_many(specs, None, {}) == []
        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
        _steal(store.path, ids[:1], f"{host}:{int(dead.stdout)}:1", time.time() + 1e6)  # died; lease still "valid"
        _steal(store.path, ids[1:2], "elsewhere:123:4", time.time() - 1.0)  # another host, lease expired
        _steal(store.path, ids[2:], "elsewhere:123:4", time.time() + 1e6)  # another host, lease valid
        taken = store.claim_many(specs, None, {})
        assert [(s.run_id, owner) for s, owner in taken] == [(ids[2], "elsewhere:123:4")]
        report = run_grid(specs, store, LocalExecutor(1), progress=False)
        assert report.done == 2 and report.taken == [(f"es@quad#s{specs[2].seed}", "elsewhere:123:4")]
        assert "1 run(s) left to another runner on this database: elsewhere:123:4" in summarize(report)
        with pytest.raises(GridTaken, match="claimed by another runner.*elsewhere:123:4"):
            run_grid(specs, store, LocalExecutor(1), progress=False)


def test_owner_liveness() -> None:
    assert owner_alive(process_owner()) is True
    host = socket.gethostname()
    assert owner_alive(f"{host}:{os.getpid()}:1") is False  # same pid, another start time: a reused pid
    assert owner_alive("some-other-host:1:1") is None


def test_a_result_whose_claim_was_taken_over_is_not_recorded(tmp_path: Path) -> None:
    spec = _specs(tmp_path, seeds=1)[0]
    with Store(tmp_path / "r.sqlite") as store:
        store.claim(spec, None, {})
        _steal(store.path, [spec.run_id], "elsewhere:1:1", time.time() + 100)
        with pytest.raises(LeaseLost, match="taken over by runner elsewhere:1:1"):
            store.record(spec.run_id, {"status": "done", "iterations": []})
        assert store.statuses([spec.run_id]) == {spec.run_id: "running"}


def test_interrupted_runner_releases_its_claims(tmp_path: Path) -> None:
    specs = _specs(tmp_path, seeds=2)

    class Boom(LocalExecutor):
        def run(self, fn, payloads):
            raise KeyboardInterrupt

    with Store(tmp_path / "r.sqlite") as store:
        with pytest.raises(KeyboardInterrupt):
            run_grid(specs, store, Boom(1), progress=False)
        rows = store.conn.execute("SELECT owner, lease_until FROM claims").fetchall()
        assert len(rows) == 2 and all(r["owner"] is None and r["lease_until"] is None for r in rows)


def test_leases_are_renewed_while_a_grid_runs(tmp_path: Path) -> None:
    specs = [replace(s, task_kwargs={"noise": 0.1, "delay": 0.2}) for s in _specs(tmp_path, seeds=1)]
    seen: list[float] = []

    class Watching(LocalExecutor):
        def run(self, fn, payloads):
            con = sqlite3.connect(store.path, timeout=10)
            t0 = con.execute("SELECT lease_until FROM claims").fetchone()[0]
            time.sleep(0.6)  # the lease of 1 s is renewed every 0.25 s
            seen.append(con.execute("SELECT lease_until FROM claims").fetchone()[0] - t0)
            con.close()
            yield from super().run(fn, payloads)

    with Store(tmp_path / "r.sqlite") as store:
        assert run_grid(specs, store, Watching(1), progress=False, lease=1.0).done == 1
    assert seen and seen[0] > 0.2


def test_corrupt_database_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match="bad.sqlite: not a usable results database.*corrupt"):
        Store(bad)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(fake_config(tmp_path, seeds=1, budget=16)))
    assert cli_main(["bench", str(config), "--db", str(bad), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "not a usable results database" in err and "Traceback" not in err
    assert cli_main(["leaderboard", "--db", str(bad), "--out", str(tmp_path / "lb")]) == 2
    assert "not a usable results database" in capsys.readouterr().err
