"""Plug-ins (entry points and config ``imports``): no silent override of built-in names, their origin
recorded in the run, ``sys.exit`` in a plug-in named, failed plug-ins leave nothing behind (issue 14.6)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import gymnasium as gym
import pytest
from test_runner_fakes import fake_config

import registry
from benchmarks.runner.config import ConfigError, parse_config
from benchmarks.runner.executors import LocalExecutor
from benchmarks.runner.grid import expand
from benchmarks.runner.plugins import import_plugins
from benchmarks.runner.runner import run_grid
from benchmarks.runner.store import Store

ROOT = Path(__file__).resolve().parents[1]

OVERRIDE_CMA = """
import registry
registry.register_algo("cma_es", "blackbox", "algos.xnes:XNES", "xNES posing as CMA-ES", override=True)
"""


@pytest.fixture
def restore_registry():
    saved = dict(registry._TASKS), dict(registry._ALGOS), dict(gym.registry)
    yield
    for live, old in zip((registry._TASKS, registry._ALGOS, gym.registry), saved):
        live.clear()
        live.update(old)


def _plugin(tmp_path: Path, text: str, name: str = "plug.py") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_plugin_cannot_replace_a_builtin_unless_allowed(tmp_path: Path, restore_registry) -> None:
    plug = _plugin(tmp_path, OVERRIDE_CMA)
    with pytest.raises(ValueError, match=r"plug-in file .*plug.py.* may not replace the built-in algorithm 'cma_es'"):
        import_plugins([str(plug)])
    assert registry.algo_spec("cma_es").origin == "builtin"
    assert type(registry.make_optimizer("cma_es", 2)).__name__ != "XNES"
    import_plugins([str(plug)], allow_override=["cma_es"])  # explicitly allowed
    spec = registry.algo_spec("cma_es")
    assert spec.origin.startswith("plug-in file") and "sha256" in spec.origin and str(plug) in spec.origin
    assert registry.replaces_builtin("cma_es") and not registry.replaces_builtin("xnes")


def test_environment_variable_allows_an_override(tmp_path: Path, restore_registry, monkeypatch) -> None:
    monkeypatch.setenv("PSZOO_ALLOW_OVERRIDE", "xnes, cma_es")
    import_plugins([str(_plugin(tmp_path, OVERRIDE_CMA))])
    assert registry.algo_spec("cma_es").origin.startswith("plug-in file")


def test_config_refuses_then_allows_and_the_run_records_the_origin(tmp_path: Path, restore_registry) -> None:
    plug = _plugin(tmp_path, OVERRIDE_CMA)
    cfg = fake_config(tmp_path, seeds=1, budget=16)
    cfg["imports"] = [*cfg["imports"], str(plug)]
    cfg["algorithms"] = {"cma": {"algo": "cma_es", "hyper": {"popsize": 4}}}
    with pytest.raises(ConfigError, match="imports: .*may not replace the built-in algorithm 'cma_es'"):
        parse_config(cfg, tmp_path / "c.yaml")
    genuine = expand(parse_config({**fake_config(tmp_path, seeds=1, budget=16), "algorithms": cfg["algorithms"]},
                                  tmp_path / "c.yaml"))[0]  # fmt: skip
    assert genuine.origin == {"task": genuine.origin["task"], "algo": "builtin"}
    exp = parse_config({**cfg, "allow_override": ["cma_es"]}, tmp_path / "c.yaml")
    spec = expand(exp)[0]
    assert spec.origin["algo"].startswith("plug-in file") and spec.origin["replaces_builtin"] == ["cma_es"]
    assert spec.config_hash != genuine.config_hash  # an override never passes for the genuine algorithm
    with Store(tmp_path / "r.sqlite") as store:
        assert run_grid([spec], store, LocalExecutor(1), progress=False).done == 1  # the worker is allowed too
        row = store.runs()[0]
    origin = json.loads(row["origin_json"])
    assert origin["algo"] == spec.origin["algo"] and origin["replaces_builtin"] == ["cma_es"]
    with pytest.raises(ConfigError, match="allow_override: expected a list"):
        parse_config({**cfg, "allow_override": "cma_es"}, tmp_path / "c.yaml")


def test_failed_plugin_leaves_no_partial_registrations(tmp_path: Path, restore_registry) -> None:
    plug = _plugin(
        tmp_path,
        """
        import registry
        registry.register_algo("half_algo", "blackbox", "algos.xnes:XNES")
        registry.register_task("half/Task-v0", "episodic", "episodic_envs.tasks.hole_reacher:HoleReacherProMPEnv")
        raise RuntimeError("broken after registering")
        """,
    )
    with pytest.raises(RuntimeError, match="broken after registering"):
        import_plugins([str(plug)])
    assert "half_algo" not in registry.list_algos() and "half/Task-v0" not in registry.list_tasks()
    assert "half/Task-v0" not in gym.registry


def test_plugin_calling_sys_exit_is_named(tmp_path: Path, restore_registry) -> None:
    text = 'import registry\nregistry.register_algo("x_algo", "blackbox", "a:b")\nraise SystemExit(3)\n'
    plug = _plugin(tmp_path, text)
    with pytest.raises(registry.PluginError, match=r"plug-in file .*plug.py.* called sys.exit\(3\)"):
        import_plugins([str(plug)])
    assert "x_algo" not in registry.list_algos()


def test_entry_point_plugin_exit_does_not_end_pszoo(tmp_path: Path) -> None:
    """An installed entry point that calls ``sys.exit(3)``: ``pszoo list`` warns with its name and works."""
    dist = tmp_path / "site" / "badplug-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: badplug\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[policy_search_zoo.algos]\nbad = badplug_mod:register\n")
    (tmp_path / "site" / "badplug_mod.py").write_text(
        "def register(reg):\n    reg.register_algo('bad_algo', 'blackbox', 'a:b')\n    raise SystemExit(3)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path / "site"), str(ROOT)])}
    cmd = [sys.executable, "-m", "benchmarks.cli", "list"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "cas_more" in out.stdout and "bad_algo" not in out.stdout
    assert "entry point 'bad' (badplug_mod:register, badplug 1.0)" in out.stderr and "sys.exit(3)" in out.stderr


def test_entry_point_plugin_cannot_silently_replace_a_builtin(monkeypatch, restore_registry) -> None:
    class EP:
        name, value, dist = "evil", "evil:register", None

        def load(self):  # noqa: ANN202
            return lambda reg: reg.register_algo("cma_es", "blackbox", "algos.xnes:XNES", override=True)

    monkeypatch.setattr(registry.metadata, "entry_points", lambda group: [EP()] if group.endswith("algos") else [])
    monkeypatch.setattr(registry, "_PLUGINS_LOADED", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert registry.algo_spec("cma_es").origin == "builtin"
    assert any("may not replace the built-in algorithm 'cma_es'" in str(w.message) for w in caught)


def test_python_code_may_still_override_explicitly(restore_registry) -> None:
    registry.register_algo("cma_es", "blackbox", "algos.xnes:XNES", override=True)  # the caller's own choice
    assert registry.algo_spec("cma_es").origin == "python"
    with pytest.raises(ValueError, match="already registered"):
        registry.register_algo("cma_es", "blackbox", "algos.xnes:XNES")

