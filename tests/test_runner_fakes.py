"""Small fakes for the runner and leaderboard tests (this module holds no tests).

Importing it registers ``fake/Quadratic-v0`` (an episodic black-box task), ``fake/Walk-v0`` (its
step-based twin), the optimizer ``fake_es`` and the learner ``fake_learner``. Configs load it in
every worker through ``imports: [<path of this file>]``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import registry
from algos.base import BlackBoxOptimizer

PATH = str(Path(__file__).resolve())
TARGET = np.array([1.0, -0.5, 0.25])


class FakeQuadratic(gym.Env):
    """Episodic task: return = -||x - target||^2 (+ noise), success within 0.3, collision if x0 > 2."""

    def __init__(self, noise: float = 0.0, delay: float = 0.0, crash: bool = False) -> None:
        self.param_dim = 3
        self.noise = noise
        self.delay = delay
        self.crash = crash  # kill the whole process on the second evaluate call (a dying worker)
        self._calls = 0
        self.action_space = gym.spaces.Box(-10.0, 10.0, (3,), np.float64)
        self.observation_space = gym.spaces.Box(0.0, 0.0, (1,), np.float64)

    def evaluate(self, params: np.ndarray, seeds: int | list[int] | None = None) -> dict[str, np.ndarray]:
        params = np.asarray(params, dtype=np.float64)
        K = params.shape[0]
        if isinstance(seeds, int):
            children = np.random.SeedSequence(seeds).spawn(K)
        else:
            children = [np.random.SeedSequence(s) for s in (seeds or [None] * K)]
        eps = np.array([np.random.default_rng(c).normal() for c in children])
        if self.delay:
            time.sleep(self.delay)
        self._calls += 1
        if self.crash and self._calls > 1:
            os._exit(3)
        dist = np.sqrt(np.sum((params - TARGET) ** 2, axis=1))
        return {
            "return": -(dist**2) + self.noise * eps,
            "is_success": dist < 0.3,
            "length": np.full(K, 10),
            "collision": params[:, 0] > 2.0,
            "distance": dist,
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(1), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        out = self.evaluate(np.asarray(action)[None], seeds=int(self.np_random.integers(2**31)))
        return np.zeros(1), float(out["return"][0]), True, False, {"is_success": bool(out["is_success"][0])}


class FakeWalk(gym.Env):
    """Step-based task: move a point from 0 to 1 in 10 steps; reward -|x - 1|."""

    def __init__(self) -> None:
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.observation_space = gym.spaces.Box(-20.0, 20.0, (1,), np.float64)
        self.x, self.t = 0.0, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.normal(0, 0.05)), 0
        return np.array([self.x]), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.x += 0.2 * float(np.clip(np.asarray(action).reshape(-1)[0], -1, 1))
        self.t += 1
        done = self.t >= 10
        info = {"is_success": abs(self.x - 1) < 0.1} if done else {}
        return np.array([self.x]), -abs(self.x - 1.0), False, done, info


@dataclass(frozen=True)
class FakeESParams:
    popsize: int = 8
    elite: float = 0.25


class FakeES(BlackBoxOptimizer):
    """Isotropic elitist ES with a fixed shrink factor: enough to improve on the fake task."""

    name = "fake_es"

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any) -> None:
        super().__init__(dim, x0, sigma0, seed)
        self.hp = FakeESParams(**hyper)
        self._mean, self.sigma = self.x0.copy(), self.sigma0

    @property
    def mean(self) -> np.ndarray:
        return self._mean

    @property
    def cov(self) -> np.ndarray:
        return self.sigma**2 * np.eye(self.dim)

    def _ask(self) -> np.ndarray:
        return self._mean + self.sigma * self.rng.standard_normal((self.hp.popsize, self.dim))

    def _tell(self, X: np.ndarray, f: np.ndarray) -> dict[str, Any]:
        n = max(1, int(self.hp.elite * len(f)))
        self._mean = X[np.argsort(-f)[:n]].mean(axis=0)
        self.sigma *= 0.9
        return {"sigma": self.sigma}


class FakeLearner:
    """Step-based hill climbing on a linear policy a = w0 + w1·x; calls back once per episode batch."""

    def __init__(self, seed: int | None = None, episodes_per_iter: int = 2) -> None:
        self.rng = np.random.default_rng(seed)
        self.w = np.zeros(2)
        self.episodes_per_iter = episodes_per_iter

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.array([self.w[0] + self.w[1] * float(obs[0])])

    def _episode(self, env: gym.Env, w: np.ndarray) -> tuple[float, int, bool]:
        obs, _ = env.reset()
        total, steps, done, info = 0.0, 0, False, {}
        while not done:
            obs, r, term, trunc, info = env.step(np.array([w[0] + w[1] * float(obs[0])]))
            total, steps, done = total + float(r), steps + 1, bool(term or trunc)
        return total, steps, bool(info.get("is_success", False))

    def learn(self, env: gym.Env, total_steps: int, callback: Callable[[Mapping[str, Any]], bool]) -> FakeLearner:
        steps, best = 0, -np.inf
        while steps < total_steps:
            rets, succ = [], []
            for _ in range(self.episodes_per_iter):
                cand = self.w + 0.3 * self.rng.standard_normal(2)
                ret, n, ok = self._episode(env, cand)
                steps += n
                rets.append(ret)
                succ.append(ok)
                if ret > best:
                    best, self.w = ret, cand
            if not callback({"steps": steps, "episode_returns": rets, "episode_successes": succ}):
                break
        return self


def register() -> None:
    """(Re-)register the fakes; idempotent."""
    registry.register_task("fake/Quadratic-v0", "episodic", FakeQuadratic, description="fake", override=True)
    registry.register_task(
        "fake/Walk-v0", "episodic", FakeWalk, description="fake step-based", max_episode_steps=10, override=True
    )
    registry.register_algo("fake_es", "blackbox", FakeES, "fake ES", override=True)
    registry.register_algo("fake_learner", "learner", FakeLearner, "fake learner", override=True)


register()


def fake_config(tmp: Path, **overrides: Any) -> dict[str, Any]:
    """A small valid config dict using the fakes."""
    cfg: dict[str, Any] = {
        "name": "fake",
        "imports": [PATH],
        "seeds": 2,
        "budget": 64,
        "eval": {"every": 2, "episodes": 2},
        "tasks": {
            "quad": {"id": "fake/Quadratic-v0", "kwargs": {"noise": 0.1}, "sigma0": 1.0},
        },
        "algorithms": {"es": {"algo": "fake_es", "hyper": {"popsize": 8}}},
    }
    cfg.update(overrides)
    return cfg
