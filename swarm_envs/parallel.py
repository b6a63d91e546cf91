"""PettingZoo ``ParallelEnv`` façade over one env copy of the batched core (``E = 1``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarm_envs.core import SwarmTask, make_task
from swarm_envs.rendering import FrameOutput, draw_frame

RENDER_FPS = 10  # one env step is 0.1 s


class SwarmParallelEnv(ParallelEnv):
    """A swarm task as a PettingZoo parallel env; agents are ``"<prefix>_<i>"`` for the capacity.

    ``render_mode`` is ``None``, ``"rgb_array"`` or ``"human"``; ``seed`` seeds the first
    ``reset()`` that gets none; ``max_cycles`` is PettingZoo's name for ``max_steps``. All other
    keyword arguments go to the task class. The active agent count can be chosen per reset with
    ``options={"n_agents": n}``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": RENDER_FPS, "is_parallelizable": True}

    def __init__(
        self,
        task_cls: type[SwarmTask],
        render_mode: str | None = None,
        seed: int | None = None,
        max_cycles: int | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if max_cycles is not None:
            if "max_steps" in kwargs:
                raise TypeError("pass either max_cycles or max_steps, not both")
            kwargs["max_steps"] = max_cycles
        self.task = make_task(task_cls, 1, **kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "name": f"{task_cls.__name__.lower()}_v0"}
        prefix = "pursuer" if self.task.task_name == "pursuit" else "agent"
        self.possible_agents = [f"{prefix}_{i}" for i in range(self.task.n_agents)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.observation_spaces = {a: _copy_space(self.task.observation_space) for a in self.possible_agents}
        self.action_spaces = {a: _copy_space(self.task.action_space) for a in self.possible_agents}
        self.state_space = self.task.state_space
        self.agents: list[str] = []
        self._pending_seed = seed
        self._output = FrameOutput(self.metadata["render_fps"])

    # ------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Space:
        self._agent_index_checked(agent)
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        self._agent_index_checked(agent)
        return self.action_spaces[agent]

    def state(self) -> np.ndarray:
        return self.task.global_state()[0]

    def _agent_index_checked(self, agent: str) -> int:
        try:
            return self._index[agent]
        except (KeyError, TypeError):
            known = f"{self.possible_agents[0]!r} ... {self.possible_agents[-1]!r}"
            raise KeyError(f"unknown agent {agent!r}; agents are {known}") from None

    # ------------------------------------------------------------ episode
    def _split(self, obs: Any) -> dict[str, Any]:
        if isinstance(obs, dict):
            return {a: {k: v[0, self._index[a]] for k, v in obs.items()} for a in self.agents}
        return {a: obs[0, self._index[a]] for a in self.agents}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is None and self._pending_seed is not None:
            seed = self._pending_seed
        self._pending_seed = None
        if options and "reset_mask" in options:
            raise ValueError("options['reset_mask'] is for batched envs; a parallel env has one copy")
        obs, _ = self.task.reset(seed=seed, options=options)
        self.agents = [a for a in self.possible_agents if self.task.alive[0, self._index[a]]]
        if self.render_mode == "human":
            self.render()
        return self._split(obs), {a: {} for a in self.agents}

    def _action_array(self, actions: dict[str, Any]) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        live = set(self.agents)
        for a in actions:
            if a not in self._index:
                raise KeyError(f"action for unknown agent {a!r}; live agents are {sorted(live)[:3]}...")
            if a not in live:
                raise ValueError(f"action for agent {a!r}, which is not active (dead or done)")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"missing actions for live agent(s) {missing[:5]}")
        arr = np.zeros(self.task.action_shape)
        idx = [self._index[a] for a in self.agents]
        try:
            vals = np.asarray([actions[a] for a in self.agents], dtype=np.float64)
        except (TypeError, ValueError):
            vals = None
        shape = self.task.action_space.shape
        if vals is None or vals.shape != (len(idx), *shape) or not np.isfinite(vals).all():
            for a in self.agents:  # find and name the offending agent
                act = actions[a]
                try:
                    v = np.asarray(act, dtype=np.float64)
                except (TypeError, ValueError):
                    raise ValueError(f"action for agent {a!r} is not numeric: {act!r}") from None
                if v.shape != shape:
                    raise ValueError(f"action for agent {a!r} must have shape {shape}, got {v.shape}")
                if not np.isfinite(v).all():
                    raise ValueError(f"action for agent {a!r} is not finite: {v}; expected values in [-1, 1]")
        arr[0, idx] = vals
        return arr

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("step() called with no live agents; call reset() first")
        arr = self._action_array(actions)
        obs, rew, term, trunc, _ = self.task.step(arr)
        agents = self.agents
        out_obs = self._split(obs)
        rewards = {a: float(rew[0, self._index[a]]) for a in agents}
        terminations = {a: bool(term[0, self._index[a]]) for a in agents}
        truncations = {a: bool(trunc[0, self._index[a]]) for a in agents}
        infos = {a: {} for a in agents}
        if term[0].any() or trunc[0].any():
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return out_obs, rewards, terminations, truncations, infos

    # ---------------------------------------------------------- rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            import warnings

            warnings.warn("render() called without a render_mode; pass render_mode='rgb_array'", stacklevel=2)
            return None
        return self._output.emit(draw_frame(self.task, 0), self.render_mode)

    def close(self) -> None:
        self._output.close()


def _copy_space(space: spaces.Space) -> spaces.Space:
    """An independent copy (each agent's space can be seeded separately)."""
    import copy

    return copy.deepcopy(space)
