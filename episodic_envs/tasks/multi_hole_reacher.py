"""Multi-arm hole reacher: n planar 5-link arms reach into one shared hole (thesis 6.1.3).

Layout (the thesis gives no coordinates; these are ours): the hole is centred at x = 0 and is
``slot_width * n_arms`` wide (0.2 m per arm, like the single-arm hole), depth 1 m (``noisy``:
U(0.98, 1.02)). Goal i lies in the centre of slot i, 0.1 m below the entrance (as the single-arm
goal (2, -0.1)). ``ceil(n/2)`` arms stand left of the hole, the rest right of it; the arm nearest
to the hole on each side gets the outermost slot of its side, the next one the slot beside it, and
so on (farther arms reach over nearer ones). Arm bases are ``base_gap`` (1.5 m) from the hole
edge and ``base_spacing`` (0.75 m) apart. Every arm is the thesis single arm (velocity-commanded
joints following a ProMP with 3 basis per joint, exact zero start, upright start).

Arms may not collide with each other, with the ground/hole or with themselves; joints beyond
±pi count as a collision. Any collision ends the episode for all arms.

Weight layout (factorized MORE works on these blocks): **arm-major**, 15 parameters per arm:
``params[a*15:(a+1)*15]`` belong to arm ``a`` (arms ordered left to right by base), and inside a
block the single-arm ProMP layout (DoF-major: ``[a*15 + j*3 : a*15 + (j+1)*3]`` = joint j of arm a).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from episodic_envs import planar
from episodic_envs.blackbox import BlackBoxEnv
from episodic_envs.step_env import StepEnv
from episodic_envs.tasks.hole_reacher import THESIS, Context, HoleReacherConfig, HoleReacherModel, make_config

__all__ = ["MultiHoleReacherEnv", "MultiHoleReacherModel", "MultiHoleReacherProMPEnv", "multi_arm_layout"]

#: Action-cost weight of the 6.1.3 reward.
ACTION_COST = 1e-5
#: Single-arm config fields the multi-arm layout fixes (not overridable).
_FIXED_FIELDS = ("hole_x", "hole_width", "goal_y", "random_start", "reward")


def multi_arm_layout(
    n_arms: int, slot_width: float = 0.2, base_gap: float = 1.5, base_spacing: float = 0.75, goal_y: float = -0.1
) -> tuple[np.ndarray, np.ndarray, float]:
    """Arm bases ``(n, 2)``, goals ``(n, 2)`` (both ordered left to right by base) and hole width."""
    if isinstance(n_arms, bool) or not isinstance(n_arms, (int, np.integer)) or n_arms < 1:
        raise ValueError(f"n_arms must be a positive int, got {n_arms!r}")
    for name, v in (("slot_width", slot_width), ("base_gap", base_gap), ("base_spacing", base_spacing)):
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a finite positive number, got {v!r}")
    width = slot_width * n_arms
    slots = -width / 2 + slot_width * (np.arange(n_arms) + 0.5)
    n_left = (n_arms + 1) // 2
    bases, goals = [], []
    for j in reversed(range(n_left)):  # farthest left arm first
        bases.append((-width / 2 - base_gap - base_spacing * j, 0.0))
        goals.append((slots[j], goal_y))
    for j in range(n_arms - n_left):  # nearest right arm first
        bases.append((width / 2 + base_gap + base_spacing * j, 0.0))
        goals.append((slots[n_arms - 1 - j], goal_y))
    return np.array(bases), np.array(goals), width


class MultiHoleReacherModel(HoleReacherModel):
    """n arms of the single-arm model sharing one hole; reward of thesis 6.1.3 (sparse in time)."""

    def __init__(
        self,
        n_arms: int = 4,
        noisy: bool | None = None,
        slot_width: float = 0.2,
        base_gap: float = 1.5,
        base_spacing: float = 0.75,
        **overrides: Any,
    ) -> None:
        fixed = sorted(set(overrides) & set(_FIXED_FIELDS))
        if fixed:
            raise TypeError(f"multi-arm hole reacher: {fixed} are set by the layout and cannot be overridden")
        arm_fields = {f.name for f in dataclasses.fields(HoleReacherConfig)} - set(_FIXED_FIELDS)
        unknown = sorted(set(overrides) - arm_fields)
        if unknown:
            own = {"n_arms", "noisy", "slot_width", "base_gap", "base_spacing", "render_mode", "return_trajectories"}
            said = ", ".join(f"unexpected keyword argument {u!r}" for u in unknown)  # Python's wording
            raise TypeError(f"multi-arm hole reacher: {said}; allowed: {sorted(own | arm_fields)}")
        self.bases, self.goals, width = multi_arm_layout(n_arms, slot_width, base_gap, base_spacing)
        config = make_config(THESIS, noisy=noisy, hole_x=0.0, hole_width=width, **overrides)
        super().__init__(config, n_arms=int(n_arms))

    @property
    def deterministic(self) -> bool:
        return self.cfg.depth_noise is None

    def sample_context(self, rng: np.random.Generator) -> dict[str, Any]:
        c = self.cfg
        depth = c.hole_depth if c.depth_noise is None else rng.uniform(*c.depth_noise)
        q0 = np.zeros(self.n_dof)
        q0[:: c.n_links] = np.pi / 2
        return {
            "hole_x": 0.0,
            "hole_width": float(c.hole_width),
            "hole_depth": float(depth),
            "goal": self.goals,
            "bases": self.bases,
            "q0": q0,
        }

    def joints(self, q: np.ndarray, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions ``(..., n_arms, n_links+1, 2)`` and link angles ``(..., n_arms, n_links)``."""
        arms = q.reshape(q.shape[:-1] + (self.n_arms, self.cfg.n_links))
        return planar.forward_kinematics(arms, self.link_lengths, base=self.bases, return_angles=True)

    def collisions(self, joints: np.ndarray, angles: np.ndarray, q: np.ndarray, ctx: Context) -> dict[str, np.ndarray]:
        c = self.cfg
        hole = {k: np.asarray(ctx[k])[..., None] for k in ("hole_x", "hole_width", "hole_depth")}
        return {
            "soil_collision": planar.fold(
                np.logical_or,
                planar.soil_collision(
                    joints, hole["hole_x"], hole["hole_width"], hole["hole_depth"], c.collision_samples
                ),
            ),
            "self_collision": planar.fold(np.logical_or, planar.self_collision(joints, angles)),
            "arm_collision": planar.arm_arm_collision(joints),
            "joint_limit": planar.joint_limit_violation(q, -c.joint_limit, c.joint_limit),
        }

    def reward(
        self, joints: np.ndarray, u: np.ndarray, u_prev: np.ndarray, collided: np.ndarray, terminal: np.ndarray,
        ctx: Context,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """6.1.3: r_t = -1e-5 tau_t, plus at the final/colliding step R_task = 0.25 exp(-d) after a
        collision, else 0.25 + exp(-d), with d the mean end-effector-to-goal distance."""
        ee = joints[..., -1, :]
        diff = ee - ctx["goal"]
        mean_dist = planar.fold(np.add, np.sqrt(diff[..., 0] ** 2 + diff[..., 1] ** 2)) / self.n_arms
        near = np.exp(-mean_dist)
        task = np.where(collided, 0.25 * near, 0.25 + near)
        r = np.where(terminal, task, 0.0) - ACTION_COST * planar.sum_sq(u)
        half = 0.5 * np.asarray(ctx["hole_width"])[..., None]
        inside = (np.abs(ee[..., 0] - np.asarray(ctx["hole_x"])[..., None]) < half) & (ee[..., 1] < 0)
        return r, terminal & ~collided & planar.fold(np.logical_and, inside)

    def ee_height(self, joints: np.ndarray) -> np.ndarray:
        return planar.fold(np.add, joints[..., -1, 1]) / self.n_arms

    def final_metrics(self, joints: np.ndarray, ctx: Context) -> dict[str, np.ndarray]:
        ee = joints[..., -1, :]
        return {
            "mean_goal_dist": np.linalg.norm(ee - ctx["goal"], axis=-1).mean(axis=-1),
            "mean_ee_height": ee[..., 1].mean(axis=-1),
        }

    @property
    def block_size(self) -> int:
        """Parameters per arm (one block of factorized MORE)."""
        return self.cfg.n_basis * self.cfg.n_links


class MultiHoleReacherProMPEnv(BlackBoxEnv):
    """n-arm hole reacher as a black-box ProMP task (thesis 6.1.3, factorized MORE's benchmark).

    ## Description
    ``n_arms`` planar 5-link arms (1 m links) stand on both sides of one hole and must each reach
    their goal point inside it, without touching each other, the ground, the hole or themselves.
    Layout in the module docstring.

    ## Action Space
    ``Box(-2 pi, 2 pi, (15 n_arms,), float64)``; arm-major blocks of 15 (ProMP, 3 basis x 5
    joints, DoF-major inside a block). n = 4: 60, n = 8: 120 parameters (Table 6.1).

    ## Observation Space
    ``Box(-1, 1, (1,))``, always 0 (non-contextual).

    ## Rewards
    Sparse in time (6.1.3): r_t = -1e-5 tau_t (tau_t = sum of squared commands of all arms); at the
    final step R_task = 0.25 + exp(-d), at a colliding step R_task = 0.25 exp(-d), d = the mean
    distance of the end-effectors to their goals. (The thesis writes exp(-n_g d / n) without
    defining n_g; we take n_g = n, one goal per arm.)

    ## Starting State
    All arms upright and at rest.

    ## Episode End
    After 200 steps or at the first collision of any arm (incl. joints beyond ±pi).

    ## Arguments
    ``n_arms`` (4), ``noisy`` (depth ~ U(0.98, 1.02)), ``slot_width`` (0.2), ``base_gap`` (1.5),
    ``base_spacing`` (0.75), single-arm :class:`~episodic_envs.tasks.hole_reacher.HoleReacherConfig`
    fields except the layout's, ``render_mode="rgb_array"``, ``return_trajectories``.

    Info / ``evaluate`` keys: ``return``, ``is_success`` (no collision, every end-effector inside
    the hole below ground at the end), ``length``, ``collision``, ``soil_collision``,
    ``self_collision``, ``arm_collision``, ``joint_limit``, ``mean_goal_dist``,
    ``mean_ee_height``, ``max_depth`` (of the mean end-effector height), ``action_cost``.

    ## Example
    >>> import gymnasium as gym, numpy as np, registry
    >>> env = gym.make("pszoo/MultiHoleReacherProMP-v0", n_arms=8)
    >>> env.unwrapped.param_dim
    120
    """

    def __init__(
        self,
        n_arms: int = 4,
        noisy: bool | None = None,
        render_mode: str | None = None,
        return_trajectories: bool = False,
        **kwargs: Any,
    ) -> None:
        model = MultiHoleReacherModel(n_arms, noisy, **kwargs)
        super().__init__(model, render_mode=render_mode, return_trajectories=return_trajectories)

    @property
    def block_size(self) -> int:
        """Parameters per arm (one block of factorized MORE)."""
        return self.model.block_size


class MultiHoleReacherEnv(StepEnv):
    """Step-based twin of :class:`MultiHoleReacherProMPEnv`: one control step per ``step``.

    ## Description
    The same arms, hole, physics, collisions and reward; the agent outputs the joint commands.

    ## Action Space
    ``Box(-2 pi, 2 pi, (5 n_arms,), float32)`` joint velocity commands, arm-major; clipped.

    ## Observation Space
    ``Box((10 n_arms + 1,), float32)``: joint angles (arm-major), joint velocities, t / n_steps.

    ## Rewards
    As the ProMP version (6.1.3, sparse in time).

    ## Starting State
    All arms upright and at rest.

    ## Episode End
    ``terminated`` at a collision; ``truncated`` after 200 steps.

    ## Arguments
    As :class:`MultiHoleReacherProMPEnv` (ProMP fields are ignored).

    ## Example
    >>> import gymnasium as gym, registry
    >>> env = gym.make("pszoo/MultiHoleReacher-v0", n_arms=2)
    >>> env.reset(seed=0)[0].shape
    (21,)
    """

    def __init__(
        self, n_arms: int = 4, noisy: bool | None = None, render_mode: str | None = None, **kwargs: Any
    ) -> None:
        super().__init__(MultiHoleReacherModel(n_arms, noisy, **kwargs), render_mode=render_mode)
