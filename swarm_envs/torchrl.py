"""torchrl ``EnvBase`` over the batched swarm core, in VMAS's multi-agent layout.

``SwarmTorchRLEnv(task_cls, num_envs=E, seed=..., **task_kwargs)`` (ids through
``registry.make_torchrl(id, num_envs=E)``) is one torchrl env with ``batch_size [E]``:

* ``("agents", "observation")`` ``(E, N, D)`` float32 for the flat observation models; for the
  ``set`` model a nested entry with ``neighbors (E, N, K, F)``, ``mask (E, N, K)`` and the optional
  ``local`` / ``evaders`` / ``evader_mask`` of :mod:`swarm_envs.observations`;
* ``("agents", "action")`` ``(E, N, 2)`` bounded by ``[-1, 1]`` (the core clips, as everywhere);
* ``("agents", "reward")`` ``(E, N, 1)``; ``("agents", "alive")`` ``(E, N, 1)`` bool (inactive
  agent slots when a copy runs fewer agents than its capacity);
* ``done`` / ``terminated`` / ``truncated`` ``(E, 1)`` at the root: a copy's agents end together
  (capture or time limit). torchrl's multi-agent losses read per-agent flags: expand them with
  :func:`expand_done` (what VMAS users do by hand), e.g. for ``MultiAgentGAE`` / ``ClipPPOLoss``.

Partial resets: torchrl passes ``"_reset"`` ``(E, 1)`` and only those copies are reset (the core's
``reset_mask``); the others keep their state and observation. Seeding: ``set_seed(s)`` seeds the
next full reset (copy ``i`` gets ``s + i``, bitwise the single env reset with that seed); a
``seed`` given to the constructor does the same. Requires ``torchrl`` (extra ``[torchrl]``).

Speed: the step's TensorDicts are built without tensordict's per-entry validation (every entry is
made here with its spec's shape, dtype and device; ``check_env_specs`` is tested for every preset)
and torchrl's post-step completion pass, a no-op on this output, is skipped unless
``run_type_checks`` is set (then torchrl's completion and type checks run).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from swarm_envs.core import SwarmTask, make_task

_DONE_KEYS = ("done", "terminated", "truncated")


def expand_done(td: TensorDictBase, n_agents: int, group: str = "agents") -> TensorDictBase:
    """Copy the root ``done`` / ``terminated`` / ``truncated`` of ``td`` and ``td["next"]`` to
    ``(group, key)`` with the agent dimension (``(..., N, 1)``), as torchrl's multi-agent value
    estimators expect next to per-agent rewards. In place; returns ``td``."""
    for sub in (td, td.get("next", None)):
        if sub is None:
            continue
        for key in _DONE_KEYS:
            if key in sub.keys():
                flag = sub.get(key)
                sub.set((group, key), flag.unsqueeze(-2).expand(*flag.shape[:-1], n_agents, 1))
    return td


class SwarmTorchRLEnv(EnvBase):
    """``E`` copies of a swarm task as one batched torchrl env (VMAS layout; see the module docstring)."""

    batch_locked = True

    def __init__(
        self,
        task_cls: type[SwarmTask],
        num_envs: int = 1,
        seed: int | None = None,
        device: str | torch.device = "cpu",
        **kwargs: Any,
    ) -> None:
        task = make_task(task_cls, num_envs, **kwargs)
        super().__init__(device=device, batch_size=torch.Size([task.num_envs]))
        self.task = task
        self.num_envs, self.n_agents = task.num_envs, task.n_agents
        self._pending_seed = seed
        self._agent_batch = torch.Size([task.num_envs, task.n_agents])
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _obs_spec(self, space: Any) -> Any:
        E, N = self.num_envs, self.n_agents
        from gymnasium import spaces

        if isinstance(space, spaces.Dict):
            return Composite({k: self._obs_spec(s) for k, s in space.spaces.items()}, shape=(E, N), device=self.device)
        return Unbounded(shape=(E, N, *space.shape), dtype=torch.float32, device=self.device)

    def _make_specs(self) -> None:
        E, N = self.num_envs, self.n_agents
        A = int(np.prod(self.task.action_space.shape))
        agents = dict(observation=self._obs_spec(self.task.observation_space))
        agents["alive"] = Categorical(2, shape=(E, N, 1), dtype=torch.bool, device=self.device)
        self.observation_spec = Composite(
            agents=Composite(agents, shape=(E, N), device=self.device), shape=(E,), device=self.device
        )
        low, high = (
            torch.as_tensor(x, dtype=torch.float32) for x in (self.task.action_space.low, self.task.action_space.high)
        )
        action = Bounded(
            low.expand(E, N, A), high.expand(E, N, A), shape=(E, N, A), dtype=torch.float32, device=self.device
        )
        self._action_low, self._action_span = action.space.low.clone(), (action.space.high - action.space.low).clone()
        self.action_spec = Composite(
            agents=Composite(action=action, shape=(E, N), device=self.device), shape=(E,), device=self.device
        )
        reward = Unbounded(shape=(E, N, 1), dtype=torch.float32, device=self.device)
        self.reward_spec = Composite(
            agents=Composite(reward=reward, shape=(E, N), device=self.device), shape=(E,), device=self.device
        )
        flags = {k: Categorical(2, shape=(E, 1), dtype=torch.bool, device=self.device) for k in _DONE_KEYS}
        self.done_spec = Composite(flags, shape=(E,), device=self.device)

    # ------------------------------------------------------------- conversion
    def _tensor(self, x: np.ndarray, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=dtype, device=self.device)

    def _agents_entries(self, obs: Any, alive: np.ndarray) -> dict[str, Any]:
        """``observation`` (a tensor, or a TensorDict for the ``set`` model) and ``alive`` of the agents."""
        if isinstance(obs, dict):
            ob: Any = TensorDict._new_unsafe(
                {k: self._tensor(v) for k, v in obs.items()}, batch_size=self._agent_batch, device=self.device
            )
        else:
            ob = self._tensor(obs)
        return {"observation": ob, "alive": self._tensor(alive, torch.bool).unsqueeze(-1)}

    def _agents_td(self, obs: Any, alive: np.ndarray, **extra: torch.Tensor) -> TensorDict:
        """The ``agents`` TensorDict ``(E, N)``. Built without per-entry validation (``_new_unsafe``):
        every entry is made here with the spec's shape, dtype and device (the spec tests check it)."""
        entries = self._agents_entries(obs, alive)
        entries.update(extra)
        return TensorDict._new_unsafe(entries, batch_size=self._agent_batch, device=self.device)

    # --------------------------------------------------------------- EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(self.num_envs).cpu().numpy().astype(bool)
        if mask is None or mask.all():
            seed, self._pending_seed = self._pending_seed, None
            obs, info = self.task.reset(seed=seed)
        else:
            obs, info = self.task.reset(options={"reset_mask": mask})
        falses = torch.zeros((self.num_envs, 1), dtype=torch.bool, device=self.device)
        out = {"agents": self._agents_td(obs, info["alive"])}
        out.update({key: falses.clone() for key in _DONE_KEYS})
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get(("agents", "action"))
        a = action.detach().cpu().numpy().astype(np.float64, copy=False)
        obs, rew, term, trunc, info = self.task.step(a)
        t, tr = term[:, :1], trunc[:, :1]
        flags = np.concatenate([t | tr, t, tr & ~t], axis=1)  # one conversion for the three flags
        done, terminated, truncated = self._tensor(flags, torch.bool).split(1, dim=1)
        agents = self._agents_td(obs, info["alive"], reward=self._tensor(rew).unsqueeze(-1))
        out = {"agents": agents, "done": done, "terminated": terminated, "truncated": truncated}
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=self.device)

    def _step_proc_data(self, next_tensordict_out: TensorDictBase) -> TensorDictBase:
        """torchrl's post-step completion (reshaping rewards, filling missing done keys) is a no-op on
        :meth:`_step`'s output, which has every reward / done entry of the specs with their shapes;
        skipped unless ``run_type_checks`` is on."""
        if self.run_type_checks:
            return super()._step_proc_data(next_tensordict_out)
        return next_tensordict_out

    def rand_action(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        """Uniform random actions in the action box (the spec's own distribution, drawn in one call)."""
        action = torch.rand(self._action_low.shape, device=self.device) * self._action_span + self._action_low
        if tensordict is None:
            tensordict = TensorDict(batch_size=self.batch_size, device=self.device)
        tensordict.set(("agents", "action"), action)
        return tensordict

    def _set_seed(self, seed: int | None) -> None:
        self._pending_seed = seed


__all__ = ["SwarmTorchRLEnv", "expand_done"]
