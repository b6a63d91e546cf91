"""Config validation (errors name file, key and allowed values) and grid expansion."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from test_runner_fakes import PATH, fake_config

from benchmarks.runner.config import ConfigError, check_buildable, load_config, parse_config
from benchmarks.runner.grid import expand

CONFIG_DIR = Path(__file__).resolve().parents[1] / "benchmarks" / "configs"


def _write(tmp_path: Path, cfg: dict[str, Any]) -> Path:
    p = tmp_path / "exp.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


def test_valid_config_loads(tmp_path: Path) -> None:
    exp = load_config(_write(tmp_path, fake_config(tmp_path)))
    assert exp.name == "fake" and exp.seeds == (0, 1) and exp.budget == 64
    assert exp.tasks[0].kwargs == {"noise": 0.1} and exp.algorithms[0].kind == "blackbox"
    check_buildable(exp)


@pytest.mark.parametrize(
    ("mutate", "key", "allowed"),
    [
        (lambda c: c.update(bogus=1), "<top level>", "allowed: ['name'"),
        (lambda c: c.update(seeds="three"), "seeds", "positive int"),
        (lambda c: c.update(seeds=[1, 1]), "seeds", "distinct"),
        (lambda c: c.update(budget=0), "budget", "positive integer"),
        (lambda c: c.update(budget=True), "budget", "positive integer"),
        (lambda c: c.update(eval={"every": 1, "often": 2}), "eval", "allowed: ['every', 'episodes']"),
        (lambda c: c["tasks"]["quad"].update(id="fake/Quadratc-v0"), "tasks.quad.id", "fake/Quadratic-v0"),
        (lambda c: c["tasks"]["quad"].update(id="bbob/f25-d5-i1"), "tasks.quad.id", "1..24"),
        (lambda c: c["tasks"]["quad"].update(sigma=1), "tasks.quad", "allowed: ['id', 'kwargs'"),
        (lambda c: c["tasks"]["quad"].update(sigma0=-1), "tasks.quad.sigma0", "positive number"),
        (lambda c: c["tasks"]["quad"].update(kwargs=[1]), "tasks.quad.kwargs", "mapping"),
        (lambda c: c["algorithms"]["es"].update(algo="fake_ess"), "algorithms.es.algo", "fake_es"),
        (lambda c: c["algorithms"]["es"].update(per_task={"nope": {}}), "algorithms.es.per_task.nope", "['quad']"),
        (lambda c: c["algorithms"]["es"].update(tasks=["nope"]), "algorithms.es.tasks", "['quad']"),
        (lambda c: c.pop("algorithms"), "algorithms", "missing"),
        (lambda c: c.update(tasks={}), "tasks", "at least one"),
        (lambda c: c.update(imports=["no_such_module_xyz"]), "imports", "no_such_module_xyz"),
    ],
)
def test_invalid_configs_are_explained(tmp_path: Path, mutate: Any, key: str, allowed: str) -> None:
    cfg = fake_config(tmp_path)
    mutate(cfg)
    path = _write(tmp_path, cfg)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert str(path) in msg and f": {key}:" in msg and allowed in msg, msg


@pytest.mark.parametrize(
    ("mutate", "key", "needle"),
    [
        (lambda c: c["algorithms"]["es"].update(hyper={"popsiz": 3}), "algorithms.es", "popsiz"),
        (lambda c: c["tasks"]["quad"].update(kwargs={"nois": 0.1}), "tasks.quad", "nois"),
        (lambda c: c["tasks"]["quad"].update(x0=[0.0, 1.0]), "tasks.quad.x0", "expected 3 values"),
    ],
)
def test_unbuildable_configs_are_caught_before_running(tmp_path: Path, mutate: Any, key: str, needle: str) -> None:
    cfg = fake_config(tmp_path)
    mutate(cfg)
    exp = load_config(_write(tmp_path, cfg))
    with pytest.raises(ConfigError, match=rf"exp.yaml: {key}: .*{needle}"):
        check_buildable(exp)


def test_learner_task_kwargs_checked(tmp_path: Path) -> None:
    cfg = fake_config(tmp_path)
    cfg["tasks"] = {"walk": {"id": "fake/Walk-v0", "kwargs": {"speed": 2}}}
    cfg["algorithms"] = {"hill": {"algo": "fake_learner"}}
    with pytest.raises(ConfigError, match=r"exp.yaml: tasks.walk: cannot build task 'fake/Walk-v0': .*speed"):
        check_buildable(load_config(_write(tmp_path, cfg)))


def test_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="bad.yaml: not valid YAML"):
        load_config(bad)


def test_settings_precedence_and_hash(tmp_path: Path) -> None:
    cfg = fake_config(tmp_path)
    cfg["tasks"]["quad"].update(hyper={"popsize": 4, "elite": 0.5}, sigma0=2.0, budget=32)
    cfg["algorithms"] = {
        "es": {"algo": "fake_es", "hyper": {"popsize": 6}, "per_task": {"quad": {"hyper": {"elite": 0.1}}}},
        "es_wide": {"algo": "fake_es", "sigma0": 3.0},
    }
    specs = expand(parse_config(cfg, "t"))
    es = [s for s in specs if s.algo == "es"]
    wide = [s for s in specs if s.algo == "es_wide"]
    assert es[0].hyper == {"popsize": 6, "elite": 0.1} and es[0].sigma0 == 2.0 and es[0].budget == 32
    assert wide[0].hyper == {"popsize": 4, "elite": 0.5} and wide[0].sigma0 == 3.0
    assert es[0].config_hash == es[1].config_hash and es[0].run_id != es[1].run_id
    assert es[0].config_hash != wide[0].config_hash
    overridden = expand(parse_config(cfg, "t"), seeds=[7], budget=16)
    assert {s.seed for s in overridden} == {7} and {s.budget for s in overridden} == {16}
    assert overridden[0].config_hash != es[0].config_hash  # the budget is part of the settings
    with pytest.raises(ValueError, match=r"unknown task label\(s\) \['nope'\]; allowed: \['quad'\]"):
        expand(parse_config(cfg, "t"), only_tasks=["nope"])


@settings(max_examples=40, deadline=None)
@given(
    n_tasks=st.integers(1, 4),
    n_algos=st.integers(1, 4),
    seeds=st.lists(st.integers(0, 1000), min_size=1, max_size=5, unique=True),
    restrict=st.lists(st.booleans(), min_size=4, max_size=4),
)
def test_grid_expansion_properties(n_tasks: int, n_algos: int, seeds: list[int], restrict: list[bool]) -> None:
    tasks = {f"t{i}": {"id": "fake/Quadratic-v0", "kwargs": {"noise": 0.1 * i}} for i in range(n_tasks)}
    algos: dict[str, Any] = {}
    for j in range(n_algos):
        algos[f"a{j}"] = {"algo": "fake_es", "hyper": {"popsize": 4 + j}}
        if restrict[j]:
            algos[f"a{j}"]["tasks"] = ["t0"]
    cfg = {"name": "h", "imports": [PATH], "seeds": seeds, "budget": 10, "tasks": tasks, "algorithms": algos}
    specs = expand(parse_config(cfg, "h"))
    expected = sum(1 if restrict[j] else n_tasks for j in range(n_algos)) * len(seeds)
    assert len(specs) == expected
    assert len({s.run_id for s in specs}) == len(specs)
    keys = {(s.task, s.algo, s.seed) for s in specs}
    assert len(keys) == len(specs)
    # the config hash depends on the settings only, never on the seed
    by_pair: dict[tuple[str, str], set[str]] = {}
    for s in specs:
        by_pair.setdefault((s.task, s.algo), set()).add(s.config_hash)
    assert all(len(h) == 1 for h in by_pair.values())
    assert len({next(iter(h)) for h in by_pair.values()}) == len(by_pair)


@pytest.mark.parametrize("path", sorted(CONFIG_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_configs_validate(path: Path) -> None:
    exp = load_config(path)
    assert expand(exp)
