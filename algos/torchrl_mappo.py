"""MAPPO / IPPO with torchrl's own parts, as a runner learner on batched swarm envs.

Yu et al. (2022), *The surprising effectiveness of PPO in cooperative multi-agent games* (MAPPO: a
centralised critic over all agents' observations); de Witt et al. (2020) (IPPO: per-agent critics).
torchrl end to end: :class:`swarm_envs.torchrl.SwarmTorchRLEnv` over the env's core task (VMAS
layout), a ``MultiAgentMLP`` actor (decentralised, shared parameters, TanhNormal over the action
box) and critic (centralised for MAPPO, per agent for IPPO; both parameter-shared), ``Collector``,
``MultiAgentGAE`` inside ``MAPPOLoss`` / ``IPPOLoss`` and minibatch epochs with Adam and gradient
clipping. ``examples/torchrl_mappo.py`` is the command-line example over the same parts.

One iteration collects ``num_envs * horizon`` env steps (one step of one copy; ``N`` agent
transitions each); the callback gets ``iteration``, ``steps``, ``episode_returns`` /
``episode_lengths`` (the episodes that ended in the batch: undiscounted team return = the mean
over the alive agents of the per-agent rewards, summed) and the last minibatch's losses.
``act(obs, deterministic=True)`` is the actor's mode (``tanh`` of its location, mapped onto the
box), for batched observations ``(E, N, ...)``: the runner evaluates it as it evaluates swarm
TRPO. Any observation model: the networks read the per-agent entries flattened and concatenated
(:class:`FlatObservation`; a ``set`` observation as its padded rows, mask and local features).

Seeding: torchrl's modules initialise, and its TanhNormal samples, from torch's global generator,
so :meth:`learn` runs inside ``torch.random.fork_rng`` seeded from the learner's seed: the same
seed gives the same run, and the caller's global generator is left as it was.

Resuming (as swarm TRPO and SB3's learners; the runner continues an interrupted trial from
``<run_id>.state.pt``): ``learn(..., state_path=p)`` writes the full training state after
iterations — the loop's (:meth:`MAPPOTrainer.state_dict`: actor and critic, Adam, the minibatch
buffer with its sampler's leftover permutation, the collector's counters and carrier), torch's
forked generator after the iteration and the env's snapshot — through
:mod:`algos.common.state_file`; ``load_state(p, env)`` on a new learner and ``learn(env,
total_steps - learner.env_steps)`` go on bitwise. The state is applied when ``learn`` has built
the networks and the collector (whose construction resets the env), so the networks' fresh
initialisation is overwritten and the env is restored after that reset. :meth:`TorchRLMAPPO.save`
writes the actor alone, weights only (:data:`POLICY_FORMAT`), read by :func:`load_policy` and
``registry.load_policy``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from algos.common.checks import check_hyper, int_seed, positive_int, positive_number
from algos.common.state_file import atomic_torch_save, read_state, read_weights, write_state
from algos.common.threads import torch_threads


@dataclass(frozen=True)
class MAPPOConfig:
    """Hyper-parameters (defaults: ``examples/torchrl_mappo.py``'s, torchrl's MAPPO tutorial's)."""

    algo: str = "mappo"  # mappo | ippo
    num_envs: int = 8
    horizon: int = 100  # steps per copy per iteration
    hidden: int = 64
    depth: int = 2
    epochs: int = 4
    minibatch: int = 400
    lr: float = 3e-4
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.0
    max_grad_norm: float = 1.0
    torch_threads: int | None = 1

    def __post_init__(self) -> None:
        if self.algo not in ("mappo", "ippo"):
            raise ValueError(f"algo must be 'mappo' or 'ippo', got {self.algo!r}")
        for name in ("num_envs", "horizon", "hidden", "depth", "epochs", "minibatch"):
            positive_int(f"MAPPOConfig.{name}", getattr(self, name))
        for name in ("lr", "clip_epsilon", "max_grad_norm"):
            positive_number(f"MAPPOConfig.{name}", getattr(self, name))
        for name in ("gamma", "lmbda"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
                raise ValueError(f"MAPPOConfig.{name} must lie in [0, 1], got {v!r}")
        if isinstance(self.entropy_coeff, bool) or not isinstance(self.entropy_coeff, (int, float)) or not (
            math.isfinite(self.entropy_coeff) and self.entropy_coeff >= 0
        ):
            raise ValueError(f"MAPPOConfig.entropy_coeff must be a finite number >= 0, got {self.entropy_coeff!r}")


def observation_keys(env: Any) -> tuple[list[Any], list[int], int]:
    """``(keys, ranks, dim)``: the per-agent observation entries of a swarm torchrl ``env`` (one for
    flat models; the ``set`` model's ``neighbors``, ``mask``, ``local`` ... in sorted order), the
    number of per-agent dimensions of each and the length of their flat concatenation."""
    spec = env.observation_spec["agents", "observation"]
    agent_dims = len(env.observation_spec["agents"].shape)  # (E, N)
    if hasattr(spec, "keys") and not hasattr(spec, "space"):  # a Composite: the set model
        names = sorted(spec.keys())
        keys = [("agents", "observation", k) for k in names]
        shapes = [tuple(spec[k].shape[agent_dims:]) for k in names]
    else:
        keys, shapes = [("agents", "observation")], [tuple(spec.shape[agent_dims:])]
    return keys, [len(s) for s in shapes], int(sum(int(np.prod(s)) for s in shapes))


class FlatObservation(torch.nn.Module):
    """The per-agent observation entries, each flattened after the agent dimension, concatenated
    (what the ``MultiAgentMLP`` reads; a ``set`` observation becomes its padded rows, mask and local
    features in one vector)."""

    def __init__(self, ranks: list[int]) -> None:
        super().__init__()
        self.ranks = list(ranks)

    def forward(self, *xs: torch.Tensor) -> torch.Tensor:
        flat = [x.reshape(*x.shape[: x.ndim - r], -1) if r != 1 else x for x, r in zip(xs, self.ranks)]
        return flat[0] if len(flat) == 1 else torch.cat(flat, dim=-1)


class _OnFlat(torch.nn.Module):
    """``body(FlatObservation(*entries))``: a network over the flattened observation entries."""

    def __init__(self, ranks: list[int], body: torch.nn.Module) -> None:
        super().__init__()
        self.flat, self.body = FlatObservation(ranks), body

    def forward(self, *xs: torch.Tensor) -> Any:
        return self.body(self.flat(*xs))


def actor_trunk(ranks: list[int], obs_dim: int, n_agents: int, action_dim: int, hidden: int, depth: int) -> Any:
    """The actor's network: the flattened observation entries through a parameter-shared,
    decentralised ``MultiAgentMLP`` (``depth`` tanh layers of ``hidden``) to ``(loc, scale)``
    (``NormalParamExtractor``). Initialised from torch's global generator (torchrl's)."""
    from tensordict.nn import NormalParamExtractor
    from torch import nn
    from torchrl.modules import MultiAgentMLP

    return _OnFlat(ranks, nn.Sequential(
        MultiAgentMLP(n_agent_inputs=obs_dim, n_agent_outputs=2 * action_dim, n_agents=n_agents, centralized=False,
                      share_params=True, depth=depth, num_cells=hidden, activation_class=nn.Tanh),
        NormalParamExtractor(),
    ))  # fmt: skip


def build_modules(env: Any, algo: str, hidden: int, depth: int = 2) -> tuple[Any, Any, Any]:
    """``(actor, critic, trunk)`` for a :class:`~swarm_envs.torchrl.SwarmTorchRLEnv`: the TanhNormal
    actor over the action box, the critic (centralised for ``mappo``) and the actor's network from
    the observation entries to ``(loc, scale)``. Both read :class:`FlatObservation`. Initialised
    from torch's global generator (torchrl's)."""
    from tensordict.nn import TensorDictModule
    from torch import nn
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal

    N = env.n_agents
    keys, ranks, obs_dim = observation_keys(env)
    act_spec = env.full_action_spec_unbatched["agents", "action"]
    A = act_spec.shape[-1]
    trunk = actor_trunk(ranks, obs_dim, N, A, hidden, depth)
    actor_net = TensorDictModule(trunk, in_keys=keys, out_keys=[("agents", "loc"), ("agents", "scale")])
    actor = ProbabilisticActor(
        actor_net,
        in_keys=[("agents", "loc"), ("agents", "scale")],
        out_keys=[("agents", "action")],
        spec=env.full_action_spec_unbatched,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": act_spec.space.low, "high": act_spec.space.high},
        return_log_prob=True,
        log_prob_key=("agents", "sample_log_prob"),
    )
    critic_net = _OnFlat(ranks, MultiAgentMLP(
        n_agent_inputs=obs_dim, n_agent_outputs=1, n_agents=N, centralized=algo == "mappo", share_params=True,
        depth=depth, num_cells=hidden, activation_class=nn.Tanh,
    ))  # fmt: skip
    critic = TensorDictModule(critic_net, in_keys=keys, out_keys=[("agents", "state_value")])
    return actor, critic, trunk


def load_exact(module: torch.nn.Module, state: Mapping[str, torch.Tensor], what: str) -> None:
    """``module.load_state_dict(state)`` after checking that ``state`` has exactly the module's
    entries with their shapes (torchrl's ``TensorDictParams``, which hold ``MultiAgentMLP``'s
    weights, skip missing and unexpected keys silently); raises ``ValueError`` naming ``what``."""
    mine = module.state_dict()
    missing, unexpected = sorted(set(mine) - set(state)), sorted(set(state) - set(mine))
    if missing or unexpected:
        raise ValueError(f"{what}: missing {missing}, unexpected {unexpected}")
    shapes = [f"{k}: {tuple(state[k].shape)}, expected {tuple(v.shape)}" for k, v in mine.items()
              if tuple(state[k].shape) != tuple(v.shape)]  # fmt: skip
    if shapes:
        raise ValueError(f"{what}: wrong shapes ({'; '.join(shapes)})")
    module.load_state_dict(state)


class MAPPOTrainer:
    """torchrl's training loop for MAPPO / IPPO over a torchrl ``env``, with a state that continues it.

    Holds the loss module (``MAPPOLoss`` / ``IPPOLoss`` with its ``MultiAgentGAE``), Adam, the
    ``Collector`` (``frames_per_batch = num_envs * horizon``), the minibatch ``ReplayBuffer`` and the
    running returns of the episodes left unfinished. :meth:`rows` runs ``iterations`` rounds;
    :meth:`state_dict` / :meth:`load_state_dict` are the loop's part of a learner's training state:
    the loss module's parameters (actor and critic), Adam's moments and step counts, the buffer
    (storage, sampler permutation left over, writer cursor), the collector's frame / iteration /
    trajectory counters and its carrier (the tensordict of the current observations that the next
    step starts from: torchrl keeps it in ``Collector._carrier`` and saves it nowhere itself) and the
    running returns. The env's own state and torch's generator are the caller's (see
    :class:`TorchRLMAPPO`). The caller owns the seeding (torch's global generator)."""

    def __init__(self, env: Any, actor: Any, critic: Any, cfg: MAPPOConfig, iterations: int,
                 start_iteration: int = 0) -> None:  # fmt: skip
        from torchrl.collectors import Collector
        from torchrl.data import LazyTensorStorage, ReplayBuffer
        from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
        from torchrl.objectives.multiagent import IPPOLoss, MAPPOLoss

        self.cfg, self.iteration = cfg, int(start_iteration)
        Loss = MAPPOLoss if cfg.algo == "mappo" else IPPOLoss
        self.loss = Loss(actor_network=actor, critic_network=critic, clip_epsilon=cfg.clip_epsilon,
                         entropy_coeff=cfg.entropy_coeff)  # fmt: skip
        self.loss.set_keys(reward=("agents", "reward"), action=("agents", "action"),
                           sample_log_prob=("agents", "sample_log_prob"), value=("agents", "state_value"),
                           done="done", terminated="terminated")  # fmt: skip
        self.loss.make_value_estimator(gamma=cfg.gamma, lmbda=cfg.lmbda)
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=cfg.lr)
        E = env.num_envs
        self.frames = E * cfg.horizon
        # a feed-forward policy needs no InitTracker; the collector counts the whole run's frames, so a
        # resumed loop's counters (restored by load_state_dict) go on where the cut one stopped
        self.collector = Collector(env, actor, frames_per_batch=self.frames,
                                   total_frames=self.frames * (self.iteration + int(iterations)), device="cpu",
                                   auto_register_policy_transforms=False)  # fmt: skip
        self.collector._frames = self.frames * self.iteration
        self.collector._iter = self.iteration - 1
        self.minibatch = min(cfg.minibatch, self.frames)
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(self.frames), sampler=SamplerWithoutReplacement(),
                                   batch_size=self.minibatch)  # fmt: skip
        self.ep_return = torch.zeros(E, dtype=torch.float64)
        self.ep_length = torch.zeros(E, dtype=torch.int64)
        self._kept_carrier: Any = None

    def rows(self) -> Iterator[dict[str, Any]]:
        """Collect-and-update rounds until the collector's frames are spent; one dict per round
        (``iteration``, ``steps``, ``episode_returns``, ``episode_lengths``, ``loss_*``)."""
        from torch import nn

        cfg, loss, optim, frames = self.cfg, self.loss, self.optim, self.frames
        for batch in self.collector:
            rew = batch["next", "agents", "reward"].squeeze(-1)
            alive = batch["next", "agents", "alive"].squeeze(-1).to(rew.dtype)
            team = (rew * alive).sum(-1) / alive.sum(-1).clamp_min(1.0)  # (E, T)
            done = batch["next", "done"].squeeze(-1)
            returns: list[float] = []
            lengths: list[int] = []
            for t in range(team.shape[1]):
                self.ep_return += team[:, t].double()
                self.ep_length += 1
                d = done[:, t]
                returns += self.ep_return[d].tolist()
                lengths += self.ep_length[d].tolist()
                self.ep_return[d], self.ep_length[d] = 0.0, 0
            with torch.no_grad():
                loss.value_estimator(batch, params=loss.critic_network_params,
                                     target_params=loss.target_critic_network_params)  # fmt: skip
            self.buffer.extend(batch.reshape(-1))
            stats: dict[str, float] = {}
            for _ in range(cfg.epochs):
                for _ in range(frames // self.minibatch):
                    terms = loss(self.buffer.sample())
                    total = terms["loss_objective"] + terms["loss_critic"] + terms.get("loss_entropy", 0.0)
                    optim.zero_grad()
                    total.backward()
                    nn.utils.clip_grad_norm_(loss.parameters(), cfg.max_grad_norm)
                    optim.step()
                    stats = {k: float(v.detach()) for k, v in terms.items() if k.startswith("loss_")}
            self.collector.update_policy_weights_()
            self.iteration += 1
            yield {"iteration": self.iteration, "steps": self.iteration * frames, "episode_returns": returns,
                   "episode_lengths": lengths, **stats}  # fmt: skip

    def state_dict(self) -> dict[str, Any]:
        """The loop's state after its last round (copies; see the class docstring)."""
        import copy

        col = self.collector
        carrier = getattr(col, "_carrier", self._kept_carrier)
        if carrier is None:  # torchrl moved it: a resumed run could not continue the episodes bitwise
            raise RuntimeError("torchrl's Collector has no _carrier (the next step's tensordict); "
                               "this torchrl version's collector state cannot be saved")  # fmt: skip
        return {
            "iteration": self.iteration,
            "loss": {k: v.detach().clone() for k, v in self.loss.state_dict().items()},
            "optim": copy.deepcopy(self.optim.state_dict()),
            "buffer": copy.deepcopy(self.buffer.state_dict()),
            "collector": {"frames": int(col._frames), "iter": int(col._iter), "carrier": carrier.clone(),
                          "traj_pool": col._traj_pool.state_dict() if col.track_traj_ids else None},  # fmt: skip
            "ep_return": self.ep_return.clone(),
            "ep_length": self.ep_length.clone(),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Continue from :meth:`state_dict` of a loop over the same env and networks (made after
        this loop's construction, whose collector reset the env: the caller restores the env after)."""
        import copy

        if int(state["iteration"]) != self.iteration:
            raise ValueError(f"the loop state is after iteration {state['iteration']}, this loop starts at "
                             f"{self.iteration}")  # fmt: skip
        load_exact(self.loss, state["loss"], "the loss module's parameters (actor, critic)")
        self.optim.load_state_dict(copy.deepcopy(state["optim"]))
        self.buffer.load_state_dict(copy.deepcopy(state["buffer"]))
        col, saved = self.collector, state["collector"]
        col._frames, col._iter = int(saved["frames"]), int(saved["iter"])
        col._carrier = saved["carrier"].clone()
        if col.track_traj_ids and saved["traj_pool"] is not None:
            col._traj_pool.load_state_dict(saved["traj_pool"])
        self.ep_return.copy_(state["ep_return"])
        self.ep_length.copy_(state["ep_length"])

    def close(self) -> None:
        """Shut the collector down (its carrier is kept: :meth:`state_dict` still works)."""
        self._kept_carrier = getattr(self.collector, "_carrier", None)
        self.collector.shutdown()


def train_iterations(
    env: Any, actor: Any, critic: Any, cfg: MAPPOConfig, iterations: int
) -> Iterator[dict[str, Any]]:
    """Run ``iterations`` collect-and-update rounds of ``env.num_envs * cfg.horizon`` frames on the
    torchrl ``env`` (a :class:`MAPPOTrainer`); yields one dict per iteration (``iteration``,
    ``steps``, ``episode_returns``, ``episode_lengths``, ``loss_*``). The caller owns the seeding
    (torch's global generator)."""
    trainer = MAPPOTrainer(env, actor, critic, cfg, iterations)
    try:
        yield from trainer.rows()
    finally:
        trainer.close()


#: the training-state file (:meth:`TorchRLMAPPO.save_state`; a pickle) and the policy checkpoint
#: (:meth:`TorchRLMAPPO.save`; weights only)
STATE_FORMAT, STATE_VERSION = "pszoo-torchrl-mappo-state", 1
POLICY_FORMAT, POLICY_VERSION = "pszoo-torchrl-mappo-policy", 1


class MAPPOActor(torch.nn.Module):
    """The trained MAPPO / IPPO actor outside torchrl's modules: the network from the observation
    entries (flattened, :class:`FlatObservation`) to ``(loc, scale)`` and the action box. ``act`` is
    the policy's action (the TanhNormal's mode when ``deterministic``, else a sample) mapped onto
    the box, for batched observations ``(E, N, ...)`` with the ``N`` it was trained with (torchrl's
    ``MultiAgentMLP`` checks it). :meth:`config` and :meth:`from_config` rebuild it from a checkpoint."""

    kind = "torchrl_mappo"

    def __init__(self, net: torch.nn.Module, ranks: list[int], obs_dim: int, n_agents: int, low: Any, high: Any,
                 hidden: int = 64, depth: int = 2) -> None:  # fmt: skip
        super().__init__()
        self.ranks, self.obs_dim, self.n_agents = list(ranks), int(obs_dim), int(n_agents)
        self.hidden, self.depth = int(hidden), int(depth)
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32).clone())
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32).clone())
        self.net = net  # :func:`actor_trunk` of these sizes

    def config(self) -> dict[str, Any]:
        return {"kind": self.kind, "ranks": self.ranks, "obs_dim": self.obs_dim, "n_agents": self.n_agents,
                "action_shape": list(self.low.shape), "hidden": self.hidden, "depth": self.depth}  # fmt: skip

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> MAPPOActor:
        shape = tuple(int(x) for x in cfg["action_shape"])
        ranks, obs_dim, n, hidden, depth = (list(cfg["ranks"]), int(cfg["obs_dim"]), int(cfg["n_agents"]),
                                            int(cfg["hidden"]), int(cfg["depth"]))  # fmt: skip
        net = actor_trunk(ranks, obs_dim, n, shape[-1], hidden, depth)
        return cls(net, ranks, obs_dim, n, torch.zeros(shape), torch.zeros(shape), hidden, depth)

    @torch.no_grad()
    def act(self, obs: Any, deterministic: bool = True, generator: torch.Generator | None = None) -> np.ndarray:
        """Actions ``(E, N, A)`` (float64) for observations ``(E, N, ...)`` (a dict: its entries in
        sorted order, as the torchrl env's); shapes the network cannot read raise ``ValueError``."""
        if isinstance(obs, Mapping):
            xs = [torch.as_tensor(np.asarray(obs[k], dtype=np.float32)) for k in sorted(obs)]
        else:
            xs = [torch.as_tensor(np.asarray(obs, dtype=np.float32))]
        for x, r in zip(xs, self.ranks):
            if x.ndim != 2 + r or x.shape[1] != self.n_agents:
                raise ValueError(f"torchrl_mappo actor: observation entry of shape {tuple(x.shape)}; expected "
                                 f"(E, {self.n_agents}, ...) with {r} per-agent dimension(s) (it was trained with "
                                 f"{self.n_agents} agents)")  # fmt: skip
        try:
            loc, scale = self.net(*xs)
        except RuntimeError as exc:  # a per-agent length the first layer cannot take
            raise ValueError(f"torchrl_mappo actor cannot read these observations ({exc})") from None
        if deterministic:
            z = loc
        else:
            z = loc + scale * torch.randn(loc.shape, generator=generator, dtype=loc.dtype)
        a = self.low + (self.high - self.low) * (torch.tanh(z) + 1.0) / 2.0
        return a.numpy().astype(np.float64)


class TorchRLMAPPO:
    """torchrl MAPPO / IPPO as a runner learner (``learn(env, total_steps, callback)``, ``act``).

    Resumable as swarm TRPO and SB3's learners are (the runner continues an interrupted trial):
    :meth:`save_state` after any iteration, then :meth:`load_state` on a new learner and
    ``learn(env, total_steps - learner.env_steps)`` ends bitwise equal to an uncut run (parameters,
    Adam moments, rows). :meth:`save` writes the trained actor as a weights-only checkpoint that
    :func:`load_policy` (and ``registry.load_policy`` / ``registry.evaluate_policy``) reads back."""

    #: the runner hands it a batched swarm env (``registry.make_vec(id, num_envs=num_envs)``)
    task_kinds: ClassVar[tuple[str, ...]] = ("swarm",)
    #: :meth:`save_state` / :meth:`load_state_dict` continue a run bitwise (the runner resumes trials)
    resumable = True

    def __init__(self, seed: int = 0, **hyper: Any) -> None:
        check_hyper(MAPPOConfig, hyper)
        seed = int_seed(seed)
        self.config = MAPPOConfig(**hyper)
        self.seed = seed
        self.num_envs = self.config.num_envs
        self.iteration = 0
        self.env_steps = 0
        self.stop_reason: str | None = None
        self.actor: MAPPOActor | None = None
        self._trainer: MAPPOTrainer | None = None
        self._task: Any = None
        self._torch_rng: torch.Tensor | None = None  # torch's (forked) generator after the last iteration
        self._pending: Mapping[str, Any] | None = None  # a loaded training state, applied by learn
        self._meta: dict[str, Any] = {}

    def check_env(self, env: Any) -> None:
        """Raise unless ``env`` is a batched swarm env (any observation model: the ``set`` model's
        entries are flattened and concatenated, :class:`FlatObservation`)."""
        if getattr(env, "task", None) is None or not hasattr(env, "single_observation_space"):
            raise TypeError(f"torchrl_mappo needs a batched swarm env (registry.make_vec), got {type(env).__name__}")

    def learn(
        self,
        env: Any,
        total_steps: int,
        callback: Callable[[Mapping[str, Any]], bool] | None = None,
        *,
        state_path: str | Path | None = None,
        state_every: int = 1,
    ) -> TorchRLMAPPO:
        """Train on the batched swarm ``env``'s core task for at least ``total_steps`` env steps
        (whole iterations); the callback returns ``False`` to stop. With ``state_path`` the training
        state (:meth:`save_state`) is written there after every ``state_every``-th iteration (counted
        over the run) and after the last one, once the callback has seen it. One call per learner,
        or one per loaded state (:meth:`load_state`): it continues the saved run."""
        from swarm_envs.torchrl import SwarmTorchRLEnv

        if isinstance(total_steps, bool) or not isinstance(total_steps, (int, np.integer)) or total_steps < 1:
            raise ValueError(f"total_steps must be a positive int, got {total_steps!r}")
        positive_int("state_every", state_every)
        pending = self._pending
        if self._trainer is not None and pending is None:
            raise RuntimeError("torchrl_mappo.learn was already called; make a new learner for a new run "
                               "(or load_state a saved one to continue it)")  # fmt: skip
        self.check_env(env)
        if env.num_envs != self.num_envs:
            raise ValueError(f"env has {env.num_envs} copies, MAPPOConfig.num_envs is {self.num_envs}")
        if pending is not None:
            env.task.check_snapshot(pending["task"])
        cfg = self.config
        frames = env.num_envs * cfg.horizon
        iterations = -(-int(total_steps) // frames)
        ss = np.random.SeedSequence(self.seed)
        s_torch, s_env = (int(s.generate_state(1)[0]) for s in ss.spawn(2))
        with torch_threads(cfg.torch_threads), torch.random.fork_rng():
            torch.manual_seed(s_torch)
            tenv = SwarmTorchRLEnv.from_task(env.task, seed=s_env % (2**31))
            actor, critic, trunk = build_modules(tenv, cfg.algo, cfg.hidden, cfg.depth)
            spec = tenv.full_action_spec_unbatched["agents", "action"]
            _, ranks, obs_dim = observation_keys(tenv)
            # the trained network itself (torchrl's actor reads these parameters)
            self.actor = MAPPOActor(trunk, ranks, obs_dim, tenv.n_agents, spec.space.low, spec.space.high, cfg.hidden,
                                    cfg.depth)  # fmt: skip
            self._meta = {"task_id": getattr(env, "task_id", None),
                          "task_kwargs": dict(getattr(env, "task_kwargs", {}) or {}),
                          "obs_settings": _obs_settings(env.task), "n_agents_trained": int(tenv.n_agents)}  # fmt: skip
            self._trainer = trainer = MAPPOTrainer(tenv, actor, critic, cfg, iterations, start_iteration=self.iteration)
            self._task = env.task
            if pending is not None:  # after the collector's construction, which resets the env
                trainer.load_state_dict(pending["trainer"])
                env.task.restore(pending["task"])
                torch.set_rng_state(pending["torch_rng"])
                self._pending = None
            try:
                for row in trainer.rows():
                    self.iteration, self.env_steps = int(row["iteration"]), int(row["steps"])
                    self._torch_rng = torch.get_rng_state()
                    losses = [v for k, v in row.items() if k.startswith("loss_")]
                    if not all(math.isfinite(v) for v in losses):
                        self.stop_reason = f"diverged at iteration {row['iteration']}: non-finite loss"
                        if callback is not None:
                            callback({"iteration": row["iteration"], "steps": self.env_steps,
                                      "stop_reason": self.stop_reason})  # fmt: skip
                        break
                    stop = callback is not None and callback(row) is False
                    last = stop or trainer.collector._frames >= trainer.collector.total_frames
                    if state_path is not None and (last or self.iteration % state_every == 0):
                        self.save_state(state_path)
                    if stop:
                        break
            finally:
                trainer.close()
        return self

    @torch.no_grad()
    def act(self, obs: Any, deterministic: bool = True) -> np.ndarray:
        """Actions ``(E, N, A)`` for batched observations ``(E, N, D)``: the TanhNormal's mode
        (``deterministic``; else a sample from torch's global generator)."""
        if self.actor is None:
            raise RuntimeError("torchrl_mappo: learn() before act()")
        return self.actor.act(obs, deterministic=deterministic)

    # ------------------------------------------------------------ checkpoints
    def save(self, path: str | Path) -> Path:
        """Write the trained actor as a weights-only checkpoint (:data:`POLICY_FORMAT`: its network's
        config and weights, the action box, the task id / keywords and observation settings it was
        trained on, the hyper-parameters); :func:`load_policy` reads it."""
        if self.actor is None:
            raise RuntimeError("torchrl_mappo.save before learn(): nothing trained yet")
        from algos.policies.checkpoint import _plain

        payload = {
            "format": POLICY_FORMAT,
            "version": POLICY_VERSION,
            "policy": self.actor.config(),
            "state_dict": {k: v.detach().clone() for k, v in self.actor.state_dict().items()},
            "meta": _plain({"algo": "torchrl_mappo", "hyper": asdict(self.config), "seed": self.seed,
                            "iteration": self.iteration, "env_steps": self.env_steps, **self._meta}),  # fmt: skip
        }
        return atomic_torch_save(payload, path)

    def state_dict(self) -> dict[str, Any]:
        """The learner's full training state after its last iteration (copies): config and seed,
        the loop's state (:meth:`MAPPOTrainer.state_dict`: actor and critic parameters, Adam's
        moments, buffer, collector counters and carrier, running returns), torch's generator, the
        env's complete state (:meth:`~swarm_envs.core.SwarmTask.snapshot`: the episodes go on where
        they were, with the copies' numpy generators — the learner has none of its own), the
        iteration / step counters, the stop reason and the task metadata."""
        if self._trainer is None or self._torch_rng is None:
            raise RuntimeError("torchrl_mappo.state_dict before learn(): nothing to save yet")
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "config": asdict(self.config),
            "seed": self.seed,
            "trainer": self._trainer.state_dict(),
            "torch_rng": self._torch_rng.clone(),
            "task": self._task.snapshot(),
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "stop_reason": self.stop_reason,
            "meta": dict(self._meta),
        }

    def load_state_dict(self, state: Mapping[str, Any], env: Any = None) -> None:
        """Continue from :meth:`state_dict` of a learner with the same seed and hyper-parameters:
        checked now (anything else raises ``ValueError`` and changes nothing), applied when
        ``learn(env, ...)`` builds the networks and collector (``total_steps`` counts on from the
        state's ``env_steps``). ``env``, when given, is checked to fit the saved task state."""
        if self._trainer is not None:
            raise RuntimeError("torchrl_mappo.load_state_dict after learn(): make a new learner to resume")
        if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
            raise ValueError(f"not a torchrl_mappo training state (expected format {STATE_FORMAT!r})")
        if state.get("version") != STATE_VERSION:
            raise ValueError(f"torchrl_mappo training state version {state.get('version')!r}, expected {STATE_VERSION}")
        missing = sorted({"config", "seed", "trainer", "torch_rng", "task", "iteration", "env_steps"} - set(state))
        if missing:
            raise ValueError(f"the torchrl_mappo training state lacks {missing}")
        mine = asdict(self.config)
        saved = state["config"] if isinstance(state["config"], Mapping) else {}
        diff = [f"{k}: saved {saved.get(k)!r}, this learner {v!r}" for k, v in mine.items() if saved.get(k) != v]
        if state["seed"] != self.seed:
            diff.insert(0, f"seed: saved {state['seed']!r}, this learner {self.seed!r}")
        if diff:
            raise ValueError(f"the training state is of another learner ({'; '.join(diff)})")
        if env is not None:
            self.check_env(env)
            if env.num_envs != self.num_envs:
                raise ValueError(f"env has {env.num_envs} copies, the saved learner trained on {self.num_envs}")
            env.task.check_snapshot(state["task"])
        self.iteration, self.env_steps = int(state["iteration"]), int(state["env_steps"])
        self.stop_reason = state.get("stop_reason")
        self._meta = dict(state.get("meta") or {})
        self._pending = state

    def save_state(self, path: str | Path, extra: Mapping[str, Any] | None = None) -> Path:
        """Write :meth:`state_dict` (and ``extra``, e.g. a runner's rows) atomically to ``path``
        (:func:`algos.common.state_file.write_state`: a pickle; load only state files you wrote —
        the shareable artefact is the weights-only policy checkpoint of :meth:`save`)."""
        return write_state(path, self.state_dict(), extra)

    @staticmethod
    def read_state(path: str | Path) -> dict[str, Any]:
        """The ``{"state", "extra"}`` of a :meth:`save_state` file (changes no learner)."""
        return read_state(path, "torchrl_mappo training state")

    def load_state(self, path: str | Path, env: Any = None) -> dict[str, Any]:
        """Continue from a :meth:`save_state` file (see :meth:`load_state_dict`); returns its ``extra``.
        A missing, truncated or foreign file raises ``ValueError`` naming it."""
        payload = self.read_state(path)
        try:
            self.load_state_dict(payload["state"], env)
        except ValueError as exc:
            raise ValueError(f"training state {path}: {exc}") from None
        return payload["extra"]


def _obs_settings(task: Any) -> dict[str, Any]:
    from algos.policies.checkpoint import observation_settings

    return observation_settings(task)


def is_policy_file(path: str | Path) -> bool:
    """Whether ``path`` is a readable :meth:`TorchRLMAPPO.save` checkpoint (by its format field)."""
    try:
        payload = read_weights(path)
    except ValueError:
        return False
    return isinstance(payload, dict) and payload.get("format") == POLICY_FORMAT


def load_policy(path: str | Path, task: Any = None, threads: int | None = 1) -> Any:
    """Read a :meth:`TorchRLMAPPO.save` checkpoint as a :class:`~algos.policies.checkpoint.LoadedPolicy`
    (``act(obs, deterministic=True)``, ``check_task``; with ``task`` it is checked to fit). A missing,
    empty, truncated or corrupt file, another format or version, weights that do not fit the stored
    network and non-finite weights raise :class:`~algos.policies.checkpoint.CheckpointError` naming
    the file."""
    from algos.policies.checkpoint import CheckpointError, LoadedPolicy, check_finite_weights

    path = Path(path)
    payload = read_weights(path, CheckpointError, f"written by TorchRLMAPPO.save (format {POLICY_FORMAT!r})")
    if not isinstance(payload, dict) or payload.get("format") != POLICY_FORMAT:
        got = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(f"{path} is not a {POLICY_FORMAT} checkpoint (format {got!r})")
    if payload.get("version") != POLICY_VERSION:
        raise CheckpointError(f"checkpoint {path} has version {payload.get('version')!r}, expected {POLICY_VERSION}")
    cfg, state = payload.get("policy"), payload.get("state_dict")
    kind = cfg.get("kind") if isinstance(cfg, Mapping) else None
    if kind != MAPPOActor.kind:
        raise CheckpointError(f"checkpoint {path} is corrupt: policy kind {kind!r}, expected {MAPPOActor.kind!r}")
    if not isinstance(state, Mapping) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"checkpoint {path} is corrupt: 'state_dict' must map names to tensors")
    check_finite_weights(state, path)
    try:
        actor = MAPPOActor.from_config(cfg)
        load_exact(actor, state, "the actor's weights")
    except Exception as exc:
        raise CheckpointError(f"checkpoint {path} is corrupt: cannot rebuild the policy ({exc})") from None
    actor.eval()
    loaded = LoadedPolicy(actor, payload.get("meta", {}), path, threads=threads)
    if task is not None:
        loaded.check_task(task)
    return loaded


__all__ = [
    "POLICY_FORMAT", "STATE_FORMAT", "FlatObservation", "MAPPOActor", "MAPPOConfig", "MAPPOTrainer", "TorchRLMAPPO",
    "actor_trunk", "build_modules", "is_policy_file", "load_exact", "load_policy", "observation_keys",
    "train_iterations",
]  # fmt: skip
