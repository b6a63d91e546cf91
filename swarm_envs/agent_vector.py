"""Gymnasium ``VectorEnv`` over (env copy, agent) pairs, for single-agent libraries that train one
shared policy (parameter sharing) without glue code.

Sub-env ``k`` is agent ``k % N`` of env copy ``k // N``; ``num_envs = E * N``. Observations,
rewards and flags are the batched ones reshaped from ``(E, N, ...)`` to ``(E * N, ...)``. All
agents of a copy end together, and the copy is reset on the next step (Gymnasium's next-step
autoreset). ``reset(seed=[...])`` takes one seed per sub-env (the contract) or per copy
(:meth:`AgentVectorEnv.copy_seeds`). Inactive agent slots (variable agent counts) get zero observations and rewards;
``infos["alive"]`` marks the active ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from swarm_envs.batched import BatchedSwarmEnv
from swarm_envs.core import SwarmTask


class AgentVectorEnv(VectorEnv):
    """``E * N`` single-agent sub-envs backed by one :class:`~swarm_envs.batched.BatchedSwarmEnv`."""

    def __init__(
        self,
        task_cls: type[SwarmTask],
        num_envs: int = 1,
        seed: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.swarm = BatchedSwarmEnv(task_cls, num_envs=num_envs, seed=seed, render_mode=render_mode, **kwargs)
        self.n_copies = self.swarm.num_envs
        self.n_agents = self.swarm.n_agents
        self.num_envs = self.n_copies * self.n_agents
        self.single_observation_space = self.swarm.single_observation_space
        self.single_action_space = self.swarm.single_action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["human", "rgb_array"]}

    def _flat(self, x: Any) -> Any:
        if isinstance(x, dict):
            return {k: self._flat(v) for k, v in x.items()}
        return x.reshape(self.num_envs, *x.shape[2:])

    def _infos(self, info: dict[str, Any]) -> dict[str, Any]:
        out = {"alive": info["alive"].reshape(-1)}
        if "autoreset" in info:
            out["autoreset"] = np.repeat(info["autoreset"], self.n_agents)
        return out

    def copy_seeds(self, seed: int | Sequence[int | None] | None) -> int | list[int | None] | None:
        """The env-copy seeds of a :meth:`reset` seed.

        An int ``s`` seeds copy ``e`` with ``s + e`` (as the batched env). A list of ``E * N`` seeds,
        one per sub-env (Gymnasium's ``VectorEnv`` contract), seeds copy ``e`` with the seed of its
        first sub-env ``e * N`` (all agents of a copy share one world, so the other ``N - 1`` seeds of
        the copy are not used); ``None`` entries draw fresh entropy. A list of ``E`` seeds is taken as
        one seed per copy.
        """
        if seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
            return seed
        try:
            seeds = list(seed)
        except TypeError:
            raise TypeError(f"seed must be None, an int or a list of ints, got {seed!r}") from None
        if len(seeds) == self.num_envs:
            return seeds[:: self.n_agents]
        if len(seeds) == self.n_copies:
            return seeds
        raise ValueError(
            f"seed: expected an int, {self.num_envs} seeds (one per sub-env, E * N = {self.n_copies} * "
            f"{self.n_agents}) or {self.n_copies} seeds (one per env copy), got {len(seeds)}"
        )

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset all copies; ``seed`` as in :meth:`copy_seeds`."""
        obs, info = self.swarm.reset(seed=self.copy_seeds(seed), options=options)
        return self._flat(obs), self._infos(info)

    def step(self, actions: Any):
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, *self.single_action_space.shape):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, {self.single_action_space.shape[0]}) "
                f"(E * N sub-envs), got {a.shape}"
            )
        obs, rew, term, trunc, info = self.swarm.step(a.reshape(self.swarm.task.action_shape))
        return self._flat(obs), rew.reshape(-1), term.reshape(-1), trunc.reshape(-1), self._infos(info)

    def render(self) -> np.ndarray | None:
        return self.swarm.render()

    def close_extras(self, **kwargs: Any) -> None:
        self.swarm.close()
