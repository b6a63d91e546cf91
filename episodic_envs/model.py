"""The episodic model: what an episodic task is, without Gymnasium.

Every episodic task is an :class:`EpisodicModel` — its physics, contexts, reward and rendering —
and two generic Gymnasium envs run any model:

* :class:`episodic_envs.blackbox.BlackBoxEnv` — the action is the movement-primitive parameter
  vector, one ``step`` runs a whole episode, ``evaluate(params (K, D), seeds)`` runs K at once
  (:meth:`EpisodicModel.rollout`);
* :class:`episodic_envs.step_env.StepEnv` — the step-based twin: one control step per ``step``
  (:meth:`EpisodicModel.start_episode` gives a :class:`StepEpisode`).

Validation, seeding, the Gymnasium API and the result checks live in those envs once; a model only
states its task. Family bases implement the shared parts: :class:`episodic_envs.tasks.hole_reacher.
HoleReacherModel` (vectorised planar arms; the multi-arm task subclasses it) and
:class:`episodic_envs.mujoco_model.MujocoModel` (batched MuJoCo rollouts).

Contract of a model
-------------------
* ``param_dim`` (int >= 1) and ``param_bound`` (finite, positive, scalar or ``(param_dim,)``);
  ``n_steps`` (control steps per episode), ``render_fps``, ``step_render_fps``;
* ``rollout(params, rngs, return_trajectories) -> dict[str, np.ndarray]`` (the episode batch):
  ``params`` is ``(K, D)`` float64, finite and clipped to ``±param_bound``; ``rngs[k]`` is
  ``np.random.default_rng(episode_seed[k])`` and row ``k`` draws all of its randomness (context,
  noise) from it only, so rows do not depend on K or on each other. The batch holds at least
  ``"return"`` (K,) float (finite: physically invalid episodes end with a documented penalty),
  ``"is_success"`` (K,) bool and ``"length"`` (K,) int, plus task metrics as (K,) arrays; with
  ``return_trajectories`` also arrays with a leading K and more dimensions (``(K, T, ...)``);
* ``context_space`` (a ``gymnasium.spaces.Box``) and ``context_observation(seeds (K,)) ->
  (K, *shape)`` for contextual tasks (what a learner observes of an episode before acting);
  ``context_space = None`` for non-contextual ones;
* ``render_frames(params (D,), seed, every, size) -> list[(H, W, 3) uint8]``: frames of steps 0,
  every, 2 every, ... and always the final step of one episode;
* ``step_spaces() -> (observation_space, action_space)`` and ``start_episode(rng) -> StepEpisode``
  for the step-based twin (optional: a model without a twin raises ``NotImplementedError``);
* ``close()`` releases what the model holds (threads, renderers).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["EpisodicModel", "StepEpisode"]


class StepEpisode(ABC):
    """One running episode of a model's step-based twin (made by :meth:`EpisodicModel.start_episode`).

    :class:`~episodic_envs.step_env.StepEnv` validates the action (shape, finite) and the call order
    before :meth:`step`; ``reset_info`` is the info ``reset`` returns.
    """

    reset_info: dict[str, Any] = {}

    @abstractmethod
    def observation(self) -> np.ndarray:
        """The current observation (in the model's step observation space)."""

    @abstractmethod
    def step(self, action: np.ndarray) -> tuple[float, bool, bool, dict[str, Any]]:
        """Apply one control step of a finite ``action`` (float64, the action space's shape);
        returns ``(reward, terminated, truncated, info)``."""

    @abstractmethod
    def render(self, size: tuple[int, int]) -> np.ndarray:
        """An ``(H, W, 3)`` uint8 frame of the current state, ``size = (W, H)``."""

    def close(self) -> None:  # noqa: B027 (an optional hook: nothing to release by default)
        """Release what the episode holds (default: nothing)."""


class EpisodicModel(ABC):
    """Physics, contexts, reward and rendering of one episodic task (see the module docstring)."""

    param_dim: int
    param_bound: float | np.ndarray
    n_steps: int
    #: frames per second of :meth:`render_frames` (the black-box env's ``metadata``) and of the twin
    render_fps: int = 20
    step_render_fps: int = 20
    #: observation space of a contextual task's contexts; ``None``: non-contextual
    context_space: gym.spaces.Box | None = None

    @abstractmethod
    def rollout(
        self, params: np.ndarray, rngs: Sequence[np.random.Generator], return_trajectories: bool = False
    ) -> dict[str, np.ndarray]:
        """K episodes at once (the episode batch; see the module docstring)."""

    def context_observation(self, seeds: np.ndarray) -> np.ndarray:
        """Observations ``(K, *context_space.shape)`` of the contexts of the episodes with ``seeds``."""
        raise NotImplementedError(f"{type(self).__name__} is not contextual")

    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        """RGB frames of one episode: steps 0, every, 2 every, ... and the final step."""
        raise NotImplementedError(f"{type(self).__name__} does not implement rendering (render_frames)")

    def step_spaces(self) -> tuple[gym.spaces.Box, gym.spaces.Box]:
        """``(observation_space, action_space)`` of the step-based twin."""
        raise NotImplementedError(f"{type(self).__name__} has no step-based twin")

    def start_episode(self, rng: np.random.Generator) -> StepEpisode:
        """A new step-based episode whose context and noise are drawn from ``rng``."""
        raise NotImplementedError(f"{type(self).__name__} has no step-based twin")

    def close(self) -> None:  # noqa: B027 (an optional hook: nothing to release by default)
        """Release threads, simulators and renderers (default: nothing)."""
