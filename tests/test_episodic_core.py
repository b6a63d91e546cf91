"""The BlackBoxEnv / StepEnv contract over an EpisodicModel (on a tiny stand-alone task) and the rendering helpers."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from episodic_envs.blackbox import BlackBoxEnv, episode_seeds
from episodic_envs.model import EpisodicModel, StepEpisode
from episodic_envs.rendering import load_params
from episodic_envs.step_env import StepEnv


class QuadraticModel(EpisodicModel):
    """return = -|p - target|^2 + noise, target drawn per episode: exercises the rng plumbing."""

    param_dim, param_bound, n_steps = 3, 2.0, 7

    def rollout(self, params: np.ndarray, rngs: list, return_trajectories: bool = False) -> dict[str, np.ndarray]:
        target = np.stack([r.normal(size=3) for r in rngs])
        ret = -np.sum((params - target) ** 2, axis=1)
        out = {"return": ret, "is_success": ret > -1.0, "length": np.full(len(params), 7), "dist": np.sqrt(-ret)}
        if return_trajectories:
            out["path"] = np.linspace(0, 1, 5)[None, :, None] * params[:, None, :]
        return out

    def render_frames(self, params: np.ndarray, seed: int, every: int, size: tuple[int, int]) -> list[np.ndarray]:
        return [np.full((4, 4, 3), int(10 * abs(params[0])) % 255, np.uint8)]

    def step_spaces(self) -> tuple[gym.spaces.Box, gym.spaces.Box]:
        return gym.spaces.Box(-np.inf, np.inf, (4,), np.float64), gym.spaces.Box(-1.0, 1.0, (3,), np.float64)

    def start_episode(self, rng: np.random.Generator) -> StepEpisode:
        return WalkEpisode(rng.normal(size=3))


class WalkEpisode(StepEpisode):
    """Twin of the quadratic: walk towards a drawn target for 7 steps (or until within 0.1 of it)."""

    def __init__(self, target: np.ndarray) -> None:
        self.target, self.pos, self.t = target, np.zeros(3), 0
        self.reset_info = {"target_norm": float(np.linalg.norm(target))}

    def observation(self) -> np.ndarray:
        return np.concatenate([self.pos, [self.t]])

    def step(self, action: np.ndarray) -> tuple[float, bool, bool, dict]:
        self.pos = self.pos + np.clip(action, -1.0, 1.0)
        self.t += 1
        dist = float(np.linalg.norm(self.pos - self.target))
        return -dist, dist < 0.1, self.t >= 7 and dist >= 0.1, {"dist": dist}

    def render(self, size: tuple[int, int]) -> np.ndarray:
        return np.full((size[1], size[0], 3), self.t, np.uint8)


def NoisyQuadratic(render_mode: str | None = None, return_trajectories: bool = False) -> BlackBoxEnv:  # noqa: N802
    return BlackBoxEnv(QuadraticModel(), render_mode=render_mode, return_trajectories=return_trajectories)


class BrokenModel(QuadraticModel):
    def rollout(self, params: np.ndarray, rngs: list, return_trajectories: bool = False) -> dict[str, np.ndarray]:
        out = super().rollout(params, rngs, return_trajectories)
        out["return"] = out["return"] * np.nan
        return out


class BadModel(QuadraticModel):
    def __init__(self, param_dim: int, param_bound: float) -> None:
        self.param_dim, self.param_bound = param_dim, param_bound


def test_passes_gymnasium_checker() -> None:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")  # a style hint
        check_env(NoisyQuadratic(), skip_render_check=True)


def test_step_equals_evaluate_row() -> None:
    env = NoisyQuadratic()
    env.reset(seed=3)
    p = np.array([0.1, -0.5, 1.5])
    obs, ret, terminated, truncated, info = env.step(p)
    assert terminated and not truncated and obs.shape == (1,)
    assert set(info) >= {"episode_seed", "is_success", "length", "dist"}
    again = env.evaluate(np.stack([p, -p]), seeds=[info["episode_seed"], 5])
    assert again["return"][0] == ret and again["dist"][0] == info["dist"]
    assert again["episode_seed"][0] == info["episode_seed"]


def test_seed_semantics() -> None:
    env = NoisyQuadratic()
    env.reset(seed=0)
    p = np.zeros((4, 3))
    a, b = env.evaluate(p, seeds=11), env.evaluate(p, seeds=11)
    np.testing.assert_array_equal(a["return"], b["return"])
    assert len(set(a["episode_seed"].tolist())) == 4
    assert not np.array_equal(a["return"], env.evaluate(p, seeds=12)["return"])
    # rows are independent of K: the first 2 children of SeedSequence(11) are the same
    np.testing.assert_array_equal(env.evaluate(p[:2], seeds=11)["return"], a["return"][:2])
    # seeds=None draws from np_random: reproducible after re-seeding
    env.reset(seed=5)
    c = env.evaluate(p)
    env.reset(seed=5)
    np.testing.assert_array_equal(env.evaluate(p)["return"], c["return"])
    np.testing.assert_array_equal(env.evaluate(p, seeds=c["episode_seed"])["return"], c["return"])


def test_params_are_clipped_to_bound() -> None:
    env = NoisyQuadratic()
    big = env.evaluate(np.full((1, 3), 100.0), seeds=[1])
    at_bound = env.evaluate(np.full((1, 3), 2.0), seeds=[1])
    assert big["return"][0] == at_bound["return"][0]
    np.testing.assert_array_equal(env.action_space.high, 2.0)


def test_bad_input_raises_and_leaves_state() -> None:
    env = NoisyQuadratic()
    env.reset(seed=1)
    state = env.np_random.bit_generator.state
    for bad, word in [
        (np.zeros(2), r"\(3,\)"),
        (np.zeros((1, 3)), r"\(3,\)"),
        (np.array([0.0, np.inf, 0.0]), "finite"),
        ("abc", "float array"),
    ]:
        with pytest.raises(ValueError, match=word):
            env.step(bad)
    for bad, word in [(np.zeros(3), r"\(K, 3\)"), (np.zeros((0, 3)), r"\(K, 3\)"), (np.full((2, 3), np.nan), "finite")]:
        with pytest.raises(ValueError, match=word):
            env.evaluate(bad)
    for seeds in ([1, 2], -1, [1.5, 2.0, 3.0], [True, False, True]):
        with pytest.raises(ValueError, match="seeds"):
            env.evaluate(np.zeros((3, 3)), seeds=seeds)
    assert env.np_random.bit_generator.state == state
    with pytest.raises(ValueError, match="param_bound"):
        BlackBoxEnv(BadModel(param_dim=2, param_bound=np.inf))
    with pytest.raises(ValueError, match="param_dim"):
        BlackBoxEnv(BadModel(param_dim=0, param_bound=1.0))
    with pytest.raises(ValueError, match="render_mode"):
        NoisyQuadratic(render_mode="human")


def test_non_finite_return_is_reported() -> None:
    with pytest.raises(RuntimeError, match="non-finite"):
        BlackBoxEnv(BrokenModel()).evaluate(np.zeros((1, 3)), seeds=0)


def test_trajectories_on_request() -> None:
    env = NoisyQuadratic(return_trajectories=True)
    env.reset(seed=0)
    info = env.step(np.ones(3))[4]
    assert info["trajectories"]["path"].shape == (5, 3)
    out = NoisyQuadratic().evaluate(np.ones((2, 3)), seeds=0, return_trajectories=True)
    assert out["path"].shape == (2, 5, 3)


def test_render_and_frames() -> None:
    env = NoisyQuadratic(render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (4, 4, 3)
    env.step(np.full(3, 1.0))
    assert env.render()[0, 0, 0] == 10
    with pytest.raises(ValueError, match="every"):
        env.render_frames(np.zeros(3), seed=0, every=0)
    with pytest.raises(ValueError, match="seed"):
        env.render_frames(np.zeros(3), seed=-2)


def test_step_env_contract() -> None:
    """The generic twin: Gymnasium's checker, seeding, call order, action checks, rendering, time limit."""
    env = StepEnv(QuadraticModel(), render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's style hints (unbounded observation box)
        check_env(StepEnv(QuadraticModel()), skip_render_check=True)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
    env.render_size = (6, 5)
    assert env.render().shape == (5, 6, 3) and env.episode is not None  # render before reset resets
    obs, info = env.reset(seed=4)
    again, info2 = StepEnv(QuadraticModel()).reset(seed=4)
    np.testing.assert_array_equal(obs, again)
    assert info == info2 and set(info) == {"target_norm"}
    for bad, word in [(np.zeros(2), r"\(3,\)"), (np.array([0.0, np.nan, 0.0]), "finite")]:
        with pytest.raises(ValueError, match=word):
            env.step(bad)
    assert env.episode.t == 0  # the bad actions changed nothing
    for t in range(7):
        obs, r, terminated, truncated, info = env.step(np.zeros(3))
        assert obs[-1] == t + 1 and r == -info["dist"]
    assert truncated and not terminated
    assert env.render()[0, 0, 0] == 7
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.zeros(3))
    with pytest.raises(NotImplementedError, match="twin"):
        StepEnv(NoTwin())


class NoTwin(EpisodicModel):
    param_dim, param_bound, n_steps = 1, 1.0, 1

    def rollout(self, params: np.ndarray, rngs: list, return_trajectories: bool = False) -> dict[str, np.ndarray]:
        raise AssertionError("not called")


def test_episode_seeds_helper() -> None:
    rng = np.random.default_rng(0)
    s = episode_seeds(3, 7, rng)
    assert s.dtype == np.int64 and np.all(s >= 0)
    np.testing.assert_array_equal(s, episode_seeds(3, 7, np.random.default_rng(99)))


def test_load_params(tmp_path: Path) -> None:
    np.testing.assert_array_equal(load_params(None, 3), np.zeros(3))
    np.save(tmp_path / "p.npy", np.arange(3.0))
    np.savetxt(tmp_path / "p.txt", np.arange(3.0))
    np.testing.assert_array_equal(load_params(tmp_path / "p.npy", 3), np.arange(3.0))
    np.testing.assert_array_equal(load_params(str(tmp_path / "p.txt"), 3), np.arange(3.0))
    with pytest.raises(ValueError, match="3 values"):
        load_params(np.zeros(4), 3)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_params(tmp_path / "missing.npy", 3)
