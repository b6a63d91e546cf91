"""The shipped configs against the real tasks and optimizers: they build, and quick runs end to end."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import pytest

from benchmarks.runner.config import check_buildable, load_config
from benchmarks.runner.grid import expand
from benchmarks.runner.trial import execute_trial

CONFIGS = Path(__file__).resolve().parents[1] / "benchmarks" / "configs"


def test_quick_config_runs_every_trial_briefly() -> None:
    exp = load_config(CONFIGS / "quick.yaml")
    check_buildable(exp)
    specs = expand(exp, seeds=[0], budget=128)
    assert {s.algo for s in specs} >= {"cma_es", "xnes", "more", "more_ls", "cas_more", "bbrl_ppo", "bbrl_trpl"}
    for spec in specs:
        result = execute_trial(asdict(spec))
        assert result["status"] == "done", f"{spec.algo}@{spec.task}: {result['error']}"
        last = result["iterations"][-1]
        assert last["evaluations"] >= 128 and last["mean_return"] is not None


ALL_EPISODIC = {"cma_es", "xnes", "more", "more_ls", "cas_more", "bbrl_ppo", "bbrl_trpl"}


@pytest.mark.mujoco
@pytest.mark.parametrize(
    "name,algos",
    [
        ("hole_reacher", {"cas_more", "more", "more_ls", "cma_es"}),  # the optimizers Fig. 5.7 shows
        ("hole_reacher_bbrl", {"bbrl_ppo", "bbrl_trpl"}),  # BBRL on the same tasks, its own (costly) grid
        ("table_tennis", ALL_EPISODIC | {"cas_more_eps_bbo"}),  # + CAS-MORE with Table B.1 trust regions
        ("beerpong", ALL_EPISODIC),
        ("hopper_jump", ALL_EPISODIC),
        ("fig6_3_multi_arm", {"factorized_more", "cas_more", "cas_more_full"}),  # + the full model (4 arms)
    ],
)
def test_thesis_configs_build(name: str, algos: set[str]) -> None:
    exp = load_config(CONFIGS / f"{name}.yaml")
    check_buildable(exp)  # every task once, every optimizer once per task, with the config's hyper-parameters
    specs = expand(exp)
    assert {s.algo for s in specs} == algos and all(s.budget % 64 == 0 for s in specs)
    assert all(s.hyper.get("popsize", 64) == 64 for s in specs)
