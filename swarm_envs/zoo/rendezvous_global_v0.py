"""PettingZoo module of ``pszoo/RendezvousGlobal-v0``: ``env(**kw)`` (AEC) and ``parallel_env(**kw)``."""

from swarm_envs.zoo import env_fns

env, parallel_env = env_fns("pszoo/RendezvousGlobal-v0")
