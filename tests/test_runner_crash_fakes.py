"""A fake task for the worker-crash tests (this module holds no tests).

Importing it registers ``fake/Victim-v0``: the quadratic of ``fake/Quadratic-v0`` (no noise), whose
first evaluation in the first trial to reach it writes the worker's pid to ``pidfile`` and then
sleeps ``hold`` seconds — time for a test to SIGKILL exactly that worker. Every other trial (the
file exists) just evaluates. Configs load it in every worker through ``imports: [PATH]``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import registry

PATH = str(Path(__file__).resolve())
TARGET = np.array([1.0, -0.5, 0.25])


class Victim(gym.Env):
    """``return = -||x - target||^2``; the first trial to evaluate announces its pid and waits to be killed."""

    def __init__(self, pidfile: str = "", hold: float = 0.0, delay: float = 0.0) -> None:
        self.param_dim = 3
        self.pidfile, self.hold, self.delay = pidfile, hold, delay
        self._checked = False
        self.action_space = gym.spaces.Box(-10.0, 10.0, (3,), np.float64)
        self.observation_space = gym.spaces.Box(0.0, 0.0, (1,), np.float64)

    def _maybe_be_the_victim(self) -> None:
        if self._checked or not self.pidfile:
            return
        self._checked = True
        tmp = f"{self.pidfile}.{os.getpid()}"
        Path(tmp).write_text(str(os.getpid()))
        try:
            os.link(tmp, self.pidfile)  # atomic, and only one trial wins
        except FileExistsError:
            return
        finally:
            os.unlink(tmp)
        time.sleep(self.hold)

    def evaluate(self, params: np.ndarray, seeds: int | list[int] | None = None) -> dict[str, np.ndarray]:
        self._maybe_be_the_victim()
        if self.delay:
            time.sleep(self.delay)
        params = np.asarray(params, dtype=np.float64)
        dist = np.sqrt(np.sum((params - TARGET) ** 2, axis=1))
        return {
            "return": -(dist**2),
            "is_success": dist < 0.3,
            "length": np.full(params.shape[0], 10),
            "distance": dist,
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(1), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        out = self.evaluate(np.asarray(action)[None])
        return np.zeros(1), float(out["return"][0]), True, False, {}


registry.register_task("fake/Victim-v0", "episodic", Victim, description="fake, waits to be killed", override=True)
