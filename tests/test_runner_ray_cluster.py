"""``pszoo bench --executor ray --address ...`` against a real two-node Ray cluster on this machine
(issue 14.8): a head node and a second node joined over the loopback address, each with its own
ports and 1 CPU, in a temporary folder of their own; the test starts and stops the cluster itself.

Only the processes of this cluster are stopped (by the pids whose command line names its temporary
folder), never every Ray process on the machine as ``ray stop`` would.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from system_deps import require_module
from test_runner_fakes import fake_config

from benchmarks.runner.store import Store

ROOT = Path(__file__).resolve().parents[1]
RAY = Path(sys.executable).with_name("ray")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cluster_pids(marker: str) -> list[int]:
    """Pids of processes whose command line contains ``marker`` (this cluster's temporary folder)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if marker.encode() in (entry / "cmdline").read_bytes():
                    out.append(int(entry.name))
            except OSError:
                pass
    return out


def _stop(marker: str) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in _cluster_pids(marker):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 15
        while _cluster_pids(marker) and time.monotonic() < deadline:
            time.sleep(0.2)


@pytest.fixture
def two_node_cluster() -> Iterator[str]:
    require_module("ray", "dist")
    tmp = tempfile.mkdtemp(prefix="pszoo-ray-", dir="/tmp")  # short: Ray's socket paths have a length limit
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT)}
    port = _free_port()
    address = f"127.0.0.1:{port}"
    common = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats"]

    def start(args: list[str]) -> None:
        out = subprocess.run([str(RAY), "start", *args, *common], env=env, capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stdout + out.stderr

    try:
        head = ["--head", "--port", str(port), "--temp-dir", tmp, "--include-dashboard", "false"]
        head += ["--ray-client-server-port", str(_free_port())]
        head += ["--min-worker-port", "21000", "--max-worker-port", "21999"]
        start(head)
        start(["--address", address, "--min-worker-port", "22000", "--max-worker-port", "22999"])
        yield address
    finally:
        _stop(tmp)
        shutil.rmtree(tmp, ignore_errors=True)


def _nodes(address: str) -> list[dict]:
    code = f"import json, ray; ray.init(address={address!r}, log_to_driver=False); print(json.dumps(ray.nodes()))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    import json

    return [n for n in json.loads(out.stdout.strip().splitlines()[-1]) if n["Alive"]]


def _rows(db: Path) -> dict[tuple[str, int], list[tuple]]:
    with Store(db) as store:
        runs = store.runs()
        its = store.iterations([r["run_id"] for r in runs])
        return {
            (r["algo"], r["seed"]): [(i["iteration"], i["evaluations"], i["mean_return"]) for i in its[r["run_id"]]]
            for r in runs
        }


@pytest.mark.ray
@pytest.mark.slow
def test_bench_on_a_two_node_ray_cluster(two_node_cluster: str, tmp_path: Path) -> None:
    nodes = _nodes(two_node_cluster)
    assert len(nodes) == 2 and all(n["Resources"].get("CPU") == 1.0 for n in nodes)  # the grid needs both CPUs
    config = tmp_path / "grid.yaml"
    cfg = fake_config(tmp_path, seeds=4, budget=32)
    cfg["tasks"]["quad"]["kwargs"] = {"noise": 0.1, "delay": 0.05}
    config.write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    bench = [sys.executable, "-m", "benchmarks.cli", "bench", str(config), "--no-progress"]
    on_ray = subprocess.run(
        [*bench, "--db", str(tmp_path / "ray.sqlite"), "--executor", "ray", "--address", two_node_cluster],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert on_ray.returncode == 0, on_ray.stdout + on_ray.stderr
    assert "4 runs: 4 run now, 0 already done, 0 failed" in on_ray.stdout
    local = subprocess.run([*bench, "--db", str(tmp_path / "local.sqlite"), "--workers", "1"],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert local.returncode == 0, local.stderr
    assert _rows(tmp_path / "ray.sqlite") == _rows(tmp_path / "local.sqlite")  # the same results, seeded
    assert len(_nodes(two_node_cluster)) == 2  # the cluster outlives the command (it only connected)
