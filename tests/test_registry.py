"""Registry and CLI foundation tests."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import registry


def test_builtin_ids_listed() -> None:
    tasks = registry.list_tasks()
    for tid in ("pszoo/RendezvousGlobal-v0", "pszoo/PursuitMulti-v0", "pszoo/HoleReacherProMP-v0"):
        assert tid in tasks
    assert registry.list_tasks("swarm") == [t for t in tasks if registry.task_spec(t).kind == "swarm"]
    assert "pszoo/HoleReacherProMP-v0" in gym.registry
    assert {"cma_es", "cas_more", "bbrl_trpl", "factorized_more"} <= set(registry.list_algos())


def test_unknown_names_are_explained() -> None:
    with pytest.raises(KeyError, match="RendezvousGlobal-v0"):
        registry.task_spec("pszoo/RendezvousGlobl-v0")
    with pytest.raises(KeyError, match="cas_more"):
        registry.make_optimizer("cas_mor", dim=3)
    with pytest.raises(ValueError, match="dim"):
        registry.make_optimizer("cas_more", dim=0)


def test_register_and_duplicate() -> None:
    registry.register_task("test/Dummy-v0", "swarm", "nowhere:Nothing", description="x")
    try:
        with pytest.raises(ValueError, match="already registered"):
            registry.register_task("test/Dummy-v0", "swarm", "nowhere:Nothing")
        with pytest.raises(ValueError, match="kind"):
            registry.register_task("test/Dummy2-v0", "bogus", "nowhere:Nothing")  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="make_agent_vec needs a swarm task"):
            registry.make_agent_vec("pszoo/HoleReacherProMP-v0")
    finally:
        registry._TASKS.pop("test/Dummy-v0")


def test_entry_point_plugins(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    class EP:
        name, value = "demo", "demo:register"

        def load(self):  # noqa: ANN202
            return lambda reg: calls.append(reg.register_algo("demo_algo", "blackbox", "demo:Algo", override=True))

    monkeypatch.setattr(registry.metadata, "entry_points", lambda group: [EP()] if group.endswith("algos") else [])
    monkeypatch.setattr(registry, "_PLUGINS_LOADED", False)
    try:
        assert "demo_algo" in registry.list_algos()
        assert calls and calls[0].name == "demo_algo"
    finally:
        registry._ALGOS.pop("demo_algo", None)


def test_cli_list() -> None:
    out = subprocess.run([sys.executable, "-m", "benchmarks.cli", "list"], capture_output=True, text=True, check=True)
    assert "pszoo/PursuitGlobal-v0" in out.stdout and "cas_more" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "benchmarks.cli", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown command" in bad.stderr


def test_registry_reads_only_the_bbob_table_from_the_benchmarks() -> None:
    """The registry derives the bbob/... ids from the suite table; that is all it loads of the
    benchmark layer, and the table module imports nothing of the project (no cycle, no weight)."""
    code = (
        "import json, sys; import registry; "
        "print(json.dumps(sorted(k for k in sys.modules if k.split('.')[0] == 'benchmarks')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ["benchmarks", "benchmarks.bbob", "benchmarks.bbob.suite"]
    import benchmarks.bbob.suite as suite

    tree = ast.parse(Path(suite.__file__).read_text())
    imported = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    imported += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    project = ("registry", "benchmarks", "swarm_envs", "episodic_envs", "algos")
    assert not [m for m in imported if m.split(".")[0] in project]
    assert len(registry.list_tasks("bbob")) == 24 * 6 * 15
    message = _unknown_message()  # the 2160 ids appear as one pattern
    assert registry.task_spec("bbob/f8-d5-i1").kind == "bbob" and "bbob/f<function 1-24>" in message
    assert "bbob/f1-d2-i1" not in message


def _unknown_message() -> str:
    try:
        registry.task_spec("pszoo/NoSuchTask-v0")
    except KeyError as exc:
        return str(exc)
    raise AssertionError("no KeyError")
