"""PettingZoo-style modules, one per registered swarm preset, each with ``env(**kw)`` (AEC) and
``parallel_env(**kw)`` (keyword arguments as for ``registry.make``, plus ``max_cycles``,
``render_mode`` and ``seed``)::

    from swarm_envs.zoo import rendezvous_global_v0
    env = rendezvous_global_v0.parallel_env(max_cycles=500)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

MODULES: dict[str, str] = {
    "pszoo/RendezvousGlobal-v0": "rendezvous_global_v0",
    "pszoo/RendezvousLocal-v0": "rendezvous_local_v0",
    "pszoo/PursuitGlobal-v0": "pursuit_global_v0",
    "pszoo/PursuitLocal-v0": "pursuit_local_v0",
    "pszoo/PursuitMulti-v0": "pursuit_multi_v0",
}


def env_fns(task_id: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """``(env, parallel_env)`` constructors of a registered swarm task."""

    def parallel_env(**kwargs: Any) -> Any:
        import registry

        return registry.make(task_id, **kwargs)

    def env(**kwargs: Any) -> Any:
        from pettingzoo.utils.conversions import parallel_to_aec

        return parallel_to_aec(parallel_env(**kwargs))

    parallel_env.__doc__ = f"PettingZoo parallel env of ``{task_id}``."
    env.__doc__ = f"PettingZoo AEC env of ``{task_id}`` (``parallel_to_aec`` of :func:`parallel_env`)."
    return env, parallel_env
