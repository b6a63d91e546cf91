"""Episodic tasks: each module defines a model (:class:`episodic_envs.model.EpisodicModel`) and two
thin env classes over it, the ProMP black-box env (:class:`~episodic_envs.blackbox.BlackBoxEnv`) and
its step-based twin (:class:`~episodic_envs.step_env.StepEnv`), which carry the task's docstring.

:data:`TASKS` is the one table of the registered episodic ids (``registry`` registers every row
with Gymnasium), so adding a task is one task module plus its lines here. Importing this package
imports no task code.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskEntry:
    """One registered episodic id: ``"module:attr"`` of the env (class or factory), a one-line
    description and, for step-based twins, the time limit (``spec.max_episode_steps``)."""

    id: str
    entry_point: str
    description: str
    max_episode_steps: int | None = None


def _pair(name: str, module: str, description: str, steps: int) -> tuple[TaskEntry, TaskEntry]:
    """A black-box ProMP id ``<name>ProMP-v0`` (class ``<name>ProMPEnv`` of ``module``) and its
    step-based twin ``<name>-v0`` (class ``<name>Env``, time limit ``steps``)."""
    path = f"episodic_envs.tasks.{module}"
    return (
        TaskEntry(f"pszoo/{name}ProMP-v0", f"{path}:{name}ProMPEnv", description),
        TaskEntry(f"pszoo/{name}-v0", f"{path}:{name}Env", f"step-based twin of {name}ProMP", steps),
    )


TASKS: tuple[TaskEntry, ...] = (
    *_pair("HoleReacher", "hole_reacher", "5-link planar arm into a hole, ProMP 15 params (thesis 5.5.2, B.5.1)", 200),
    *_pair("MultiHoleReacher", "multi_hole_reacher",
           "n planar arms sharing one hole, 15 params per arm (thesis 6.1.3)", 200),
    *_pair("TableTennis", "table_tennis", "7-DoF WAM returns a ball to the far edge, ProMP 14 params (B.5.2)", 350),
    *_pair("BeerPong", "beerpong", "WAM throws a ball into a cup after one bounce, ProMP 12 params (B.5.3)", 300),
    *_pair("HopperJump", "hopper_jump", "Gymnasium Hopper jumps onto a box, ProMP 9 params (B.5.4)", 250),
    TaskEntry(
        "pszoo/ReacherProMP-v0",
        "episodic_envs.wrappers:make_reacher_promp",
        "Gymnasium Reacher-v5 behind the generic ProMP black-box wrapper",
    ),
)  # fmt: skip
