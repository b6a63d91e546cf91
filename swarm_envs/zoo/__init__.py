"""PettingZoo-style modules, one per swarm preset of :data:`swarm_envs.tasks.TASKS`, each with
``env(**kw)`` (AEC) and ``parallel_env(**kw)`` (keyword arguments as for ``registry.make``, plus
``max_cycles``, ``render_mode`` and ``seed``)::

    from swarm_envs.zoo import rendezvous_global_v0
    env = rendezvous_global_v0.parallel_env(max_cycles=500)

The modules are built from the task table when this package is imported (and put in
``sys.modules``, so ``import swarm_envs.zoo.rendezvous_global_v0`` works too); a new table row gets
its module without a file.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any

from swarm_envs.tasks import TASKS, task_entry

#: task id -> module name
MODULES: dict[str, str] = {t.id: t.module_name for t in TASKS}


def env_fns(task_id: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """``(env, parallel_env)`` constructors of a swarm preset."""
    entry = task_entry(task_id)

    def parallel_env(**kwargs: Any) -> Any:
        from swarm_envs.parallel import SwarmParallelEnv

        return SwarmParallelEnv(entry.task_class(), **{**entry.kwargs, **kwargs})

    def env(**kwargs: Any) -> Any:
        from pettingzoo.utils.conversions import parallel_to_aec

        return parallel_to_aec(parallel_env(**kwargs))

    parallel_env.__doc__ = f"PettingZoo parallel env of ``{task_id}``."
    env.__doc__ = f"PettingZoo AEC env of ``{task_id}`` (``parallel_to_aec`` of :func:`parallel_env`)."
    return env, parallel_env


def _build_module(task_id: str, name: str) -> types.ModuleType:
    mod = types.ModuleType(
        f"{__name__}.{name}", f"PettingZoo module of ``{task_id}``: ``env(**kw)`` (AEC) and ``parallel_env(**kw)``."
    )
    mod.env, mod.parallel_env = env_fns(task_id)
    mod.TASK_ID = task_id
    return mod


for _id, _name in MODULES.items():
    _mod = sys.modules.setdefault(f"{__name__}.{_name}", _build_module(_id, _name))
    globals()[_name] = _mod

__all__ = ["MODULES", "env_fns", *MODULES.values()]
