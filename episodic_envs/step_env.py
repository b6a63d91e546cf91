"""The generic step-based twin of an episodic task: one control step per ``step``.

:class:`StepEnv` runs any :class:`~episodic_envs.model.EpisodicModel` that has a twin
(:meth:`~episodic_envs.model.EpisodicModel.start_episode`). The model's
:class:`~episodic_envs.model.StepEpisode` holds the episode's state and physics; the env adds
Gymnasium's API once: seeding (``reset`` hands ``self.np_random`` to the model, which draws the
episode's context and noise from it), the order of calls (``step`` before ``reset`` or after the
episode ended raises ``RuntimeError``), action checks (wrong shape or NaN/inf raise ``ValueError``
naming the expected shape, before anything changes) and ``render()`` (``rgb_array`` at
``render_size = (width, height)``, default 480 x 360; before the first ``reset`` it resets).
Gymnasium's semantics: the time limit is ``truncated=True`` (and registered as
``spec.max_episode_steps``), an ending inside the task (a collision, an instability) is
``terminated=True``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from episodic_envs.model import EpisodicModel, StepEpisode

__all__ = ["StepEnv"]


class StepEnv(gym.Env):
    """Step-based Gymnasium env over an episodic ``model`` (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, model: EpisodicModel, *, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.model = model
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": model.step_render_fps}
        self.render_mode = render_mode
        self.render_size = (480, 360)
        self.observation_space, self.action_space = model.step_spaces()
        #: the running episode (``None`` before the first ``reset``)
        self.episode: StepEpisode | None = None
        self._done = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if self.episode is not None:
            self.episode.close()
        self.episode = self.model.start_episode(self.np_random)
        self._done = False
        return self.episode.observation(), dict(self.episode.reset_info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        reward, terminated, truncated, info = self.episode.step(a)
        self._done = bool(terminated or truncated)
        return self.episode.observation(), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.episode is None:
            self.reset()
        assert self.episode is not None
        return self.episode.render(self.render_size)

    def close(self) -> None:
        if self.episode is not None:
            self.episode.close()
            self.episode = None
        self.model.close()
        super().close()
