"""Batched swarm environments (thesis ch. 4): one numpy core, PettingZoo / batched / VectorEnv façades.

Public names are imported lazily, so ``import swarm_envs`` stays cheap::

    from swarm_envs import BatchedSwarmEnv, SwarmParallelEnv, Rendezvous
    env = SwarmParallelEnv(Rendezvous, n_agents=20, dynamics="double")

See ``swarm_envs/README.md`` for the API, observation models and conventions.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SwarmTask": "swarm_envs.core",
    "Rendezvous": "swarm_envs.tasks.rendezvous",
    "Pursuit": "swarm_envs.tasks.pursuit",
    "PursuitMulti": "swarm_envs.tasks.pursuit_multi",
    "Edge": "swarm_envs.tasks.edge",
    "Link": "swarm_envs.tasks.link",
    "SwarmConfig": "swarm_envs.core",
    "Dynamics": "swarm_envs.dynamics",
    "SwarmParallelEnv": "swarm_envs.parallel",
    "BatchedSwarmEnv": "swarm_envs.batched",
    "AgentVectorEnv": "swarm_envs.agent_vector",
    "episode_frames": "swarm_envs.rendering",
    "save_gif": "swarm_envs.rendering",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'swarm_envs' has no attribute {name!r}")
