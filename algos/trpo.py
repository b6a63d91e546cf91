"""Swarm TRPO: parameter-shared TRPO over a batched swarm env (thesis 4.3.6).

Schulman et al. (2015), *Trust region policy optimization*; Gupta, Egorov, Kochenderfer (2017),
parameter sharing; Hüttenrauch, Šošić, Neumann (2019), *Deep reinforcement learning for swarm
systems*, JMLR. Faithful to the thesis author's implementation (OpenAI baselines' ``trpo_mpi`` with
10 MPI workers), with the env copies of one batched env taking the place of the workers:

1. **Sampling.** ``num_envs`` copies run ``horizon`` steps each; every agent acts with the one
   shared Gaussian policy (one batched torch forward pass per step for all ``E x N`` agents). The
   transitions of ``sub_agents`` agents per copy, drawn once per run, are kept (163,840 agent
   transitions per iteration with the thesis's 10 x 2048 x 8). Episodes that end are reset at once
   (no wasted step); the iteration's finished episodes give the thesis's average return
   ``G_bar`` (mean undiscounted return; every agent gets the same team reward, so an episode's
   return is the mean over its agents' returns).
2. **Advantages.** GAE(gamma, lambda) per agent segment; a time-limit truncation bootstraps from the
   value of the final observation, a termination (capture) does not. Advantages are standardised.
   No observation or reward normalisation.
3. **Policy step.** Gradient of the surrogate ``mean(ratio * A)``; natural direction by 10
   conjugate-gradient iterations on Fisher-vector products (Hessian of the mean KL, on every 5th
   sample, damping 0.1); step scaled to ``KL = max_kl``; backtracking line search (up to 10
   halvings) accepting the first step with a finite loss, ``KL <= 1.5 max_kl`` and an improved
   surrogate, otherwise keeping the old parameters.
4. **Value step.** Adam (lr 1e-3), 5 epochs over minibatches of 64 samples *per worker* — here
   ``64 * num_envs`` samples averaged in one step, as the original's 10 workers averaged their
   64-sample gradients — on the TD(lambda) returns; the partial last minibatch is dropped.

Hyper-parameters are :class:`TRPOConfig` (defaults = the original's settings). Everything random
comes from the learner's seed (torch and numpy generators); the same seed gives bitwise-identical
training curves.

Resumable: :meth:`TRPO.save_state` / :meth:`TRPO.load_state` (or ``learn(..., state_path=...)``)
keep the full training state — weights, the value fit's Adam moments, every generator, the
sub-agent choice, the counters and the running episodes with the env's own state — so a run cut
after any iteration and resumed ends bitwise equal to an uncut one.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from algos.allocator import keep_buffers_in_heap
from algos.common.checks import check_hyper, int_seed, positive_int, positive_number
from algos.common.state_file import read_state, write_state
from algos.common.threads import torch_threads
from algos.policies import SwarmPolicy, layout_of, make_policy, obs_to_torch, policy_class, select
from algos.policies.checkpoint import observation_settings, save_checkpoint
from algos.policies.native_set import NativeSetNet, native_unsupported
from swarm_envs.core import team_reward

#: env copies of the env the runner builds for a learner whose ``num_envs`` is None (the original's 10 MPI workers)
DEFAULT_NUM_ENVS = 10
#: the resumable training state (:meth:`TRPO.save_state`)
STATE_FORMAT, STATE_VERSION = "pszoo-trpo-state", 1


class TrainingDiverged(RuntimeError):
    """A non-finite loss, gradient or advantage: the run stops, the last good parameters are kept."""


@dataclass(frozen=True)
class TRPOConfig:
    """Swarm TRPO hyper-parameters (defaults: the thesis author's original settings)."""

    policy: str = "nn_mean"  # see algos.policies.POLICY_KINDS
    #: env copies (the original's MPI workers); None: the env's (the runner then builds DEFAULT_NUM_ENVS)
    num_envs: int | None = None
    horizon: int = 2048  # steps per copy per iteration
    sub_agents: int | None = 8  # agents per copy whose transitions are used (None: all)
    max_kl: float = 0.01
    cg_iters: int = 10
    cg_damping: float = 0.1
    fvp_every: int = 5  # Fisher-vector products on every k-th sample
    ls_steps: int = 10
    ls_kl_factor: float = 1.5
    gamma: float = 0.99
    lam: float = 0.98
    ent_coef: float = 0.0
    vf_lr: float = 1e-3
    vf_epochs: int = 5
    vf_minibatch: int = 64  # per env copy (worker)
    hidden: int = 64
    alpha: float = 1.0  # softmax pooling temperature
    chunk: int = 1024  # samples per forward pass in the update (cache-sized; speed, not maths)
    torch_threads: int | None = 1  # torch.set_num_threads during learn (None: leave as is)
    heap_buffers: bool = True  # keep large freed buffers in glibc's heap (algos.allocator; speed, not maths)
    #: the native kernels (algos.policies.native_set) where the policy allows (nn_mean without an evader set):
    #: rollout and critic forward passes, the policy gradient's backward, Gauss-Newton Fisher products, the
    #: value fit; the same maths as the eager torch path (False, the reference) up to float32 summation order
    native: bool = True
    #: with the native kernels, the value fit runs in a second thread beside the policy step (the same
    #: numbers; it uses a second core where one is free)
    value_fit_thread: bool = True

    def __post_init__(self) -> None:
        if self.num_envs is not None:
            positive_int("TRPOConfig.num_envs (or None)", self.num_envs)
        ints = (
            "horizon",
            "cg_iters",
            "fvp_every",
            "ls_steps",
            "vf_epochs",
            "vf_minibatch",
            "hidden",
            "chunk",
        )
        for name in ints:
            positive_int(f"TRPOConfig.{name}", getattr(self, name))
        if self.sub_agents is not None:
            positive_int("TRPOConfig.sub_agents (or None)", self.sub_agents)
        for name in ("max_kl", "cg_damping", "ls_kl_factor", "vf_lr"):
            positive_number(f"TRPOConfig.{name}", getattr(self, name))
        for name in ("gamma", "lam"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
                raise ValueError(f"TRPOConfig.{name} must lie in [0, 1], got {v!r}")
        for name in ("heap_buffers", "native", "value_fit_thread"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"TRPOConfig.{name} must be a bool, got {getattr(self, name)!r}")
        if self.torch_threads is not None and (not isinstance(self.torch_threads, int) or self.torch_threads < 1):
            raise ValueError(f"TRPOConfig.torch_threads must be a positive int or None, got {self.torch_threads!r}")


# --------------------------------------------------------------------------- maths
def conjugate_gradient(
    fvp: Callable[[torch.Tensor], torch.Tensor], b: torch.Tensor, iters: int, residual_tol: float = 1e-10
) -> torch.Tensor:
    """Approximately solve ``F x = b`` for SPD ``F`` given as a product ``fvp(p) = F p``."""
    x = torch.zeros_like(b)
    r, p = b.clone(), b.clone()
    rdotr = torch.dot(r, r)
    for _ in range(iters):
        z = fvp(p)
        v = rdotr / torch.dot(p, z)
        x += v * p
        r -= v * z
        new = torch.dot(r, r)
        p = r + (new / rdotr) * p
        rdotr = new
        if rdotr < residual_tol:
            break
    return x


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminated: np.ndarray,
    ends: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """Generalised advantage estimates along axis 0 (time) for every column (agent segment).

    ``values[t] = V(s_t)``; ``next_values[t] = V(s_{t+1})`` — the value of the final observation when
    step ``t`` was truncated; ``terminated[t]``: step ``t`` ended the episode in a terminal state (no
    bootstrap); ``ends[t]``: step ``t`` ended the episode (terminated or truncated; the recursion
    restarts). The last row is bootstrapped from ``next_values[-1]`` unless it ended.
    """
    adv = np.zeros(rewards.shape, dtype=np.float64)
    last = np.zeros(rewards.shape[1:], dtype=np.float64)
    for t in range(rewards.shape[0] - 1, -1, -1):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - terminated[t]) - values[t]
        last = delta + gamma * lam * (1.0 - ends[t]) * last
        adv[t] = last
    return adv


def gaussian_kl(mu0: torch.Tensor, logstd0: torch.Tensor, mu1: torch.Tensor, logstd1: torch.Tensor) -> torch.Tensor:
    """``KL(N(mu0, s0) || N(mu1, s1))`` per row, summed over the action dimensions."""
    var0, var1 = torch.exp(2 * logstd0), torch.exp(2 * logstd1)
    return (logstd1 - logstd0 + (var0 + (mu0 - mu1) ** 2) / (2 * var1) - 0.5).sum(dim=-1)


def gaussian_logp(a: torch.Tensor, mu: torch.Tensor, logstd: torch.Tensor) -> torch.Tensor:
    return (-0.5 * ((a - mu) / logstd.exp()) ** 2 - logstd - 0.5 * math.log(2 * math.pi)).sum(dim=-1)


def _flat(tensors: list[torch.Tensor]) -> torch.Tensor:
    return torch.cat([t.reshape(-1) for t in tensors])


class FlatAdam:
    """Adam on one flat tensor with exactly the arithmetic of ``torch.optim.Adam(foreach=True)`` at
    its defaults besides ``lr`` (betas 0.9 / 0.999, eps 1e-8, no weight decay, amsgrad or maximize):
    the same tensor ops in the same order (on CPU the foreach kernels loop over these ops), so the
    same numbers bit for bit — without the optimizer's per-step grouping and bookkeeping, which
    costs more than the update itself on the value fit's few thousand weights. ``step()`` uses
    ``param.grad``."""

    def __init__(self, param: torch.Tensor, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.param, self.lr, self.eps = param, float(lr), float(eps)
        self.beta1, self.beta2 = (float(b) for b in betas)
        self.steps = 0
        self.exp_avg = torch.zeros_like(param, memory_format=torch.preserve_format)
        self.exp_avg_sq = torch.zeros_like(param, memory_format=torch.preserve_format)

    @torch.no_grad()
    def step(self) -> None:
        grad = self.param.grad
        self.steps += 1
        k = float(self.steps)  # torch keeps the count in a float32 tensor: exact integers
        self.exp_avg.lerp_(grad, 1 - self.beta1)
        self.exp_avg_sq.mul_(self.beta2)
        self.exp_avg_sq.addcmul_(grad, grad, value=1 - self.beta2)
        step_size = (self.lr / (1 - self.beta1**k)) * -1
        denom = torch.sqrt(self.exp_avg_sq)
        denom.div_((1 - self.beta2**k) ** 0.5)
        denom.add_(self.eps)
        self.param.addcdiv_(self.exp_avg, denom, value=step_size)


def _share_flat(params: list[torch.nn.Parameter]) -> torch.nn.Parameter:
    """One flat parameter whose storage the ``params`` become views of (their values unchanged).

    An optimizer over the flat parameter runs each of its element-wise update ops once instead
    of once per tensor: the same arithmetic per element, so the same numbers, with a fraction
    of the per-op overhead on the value fit's small tensors. Its ``.grad`` is set from the
    ``params``' gradients (:func:`_gather_grad`)."""
    flat = torch.nn.Parameter(torch.cat([p.detach().reshape(-1) for p in params]))
    i = 0
    for p in params:
        n = p.numel()
        p.data = flat.data[i : i + n].view_as(p)
        i += n
    return flat


def _gather_grad(flat: torch.nn.Parameter, params: list[torch.nn.Parameter]) -> None:
    """``flat.grad`` = the ``params``' gradients, flattened (zeros where a parameter got none)."""
    flat.grad = _flat([p.grad if p.grad is not None else torch.zeros_like(p) for p in params])


def _set_flat(params: list[torch.nn.Parameter], flat: torch.Tensor) -> None:
    with torch.no_grad():
        i = 0
        for p in params:
            n = p.numel()
            p.copy_(flat[i : i + n].view_as(p))
            i += n


_torch_threads = torch_threads  # the former private name (benchmarks/perf uses it)


# -------------------------------------------------------------------------- buffer
@dataclass
class Batch:
    """One iteration's samples, flattened to ``B = horizon * E * S`` rows (time-major)."""

    obs: dict[str, torch.Tensor] | torch.Tensor
    actions: torch.Tensor
    old_mean: torch.Tensor
    old_logp: torch.Tensor  # log-probability of the actions under the sampling policy
    advantages: torch.Tensor
    returns: torch.Tensor
    values: torch.Tensor

    def __len__(self) -> int:
        return int(self.actions.shape[0])


class _Rollout:
    """Preallocated arrays ``(T, E, S, ...)`` for the sampled agents of one iteration."""

    def __init__(self, obs_example: Any, T: int, E: int, S: int, A: int) -> None:
        def alloc(x: np.ndarray) -> np.ndarray:
            return np.empty((T, E, S, *x.shape[2:]), dtype=np.float32)

        self.is_dict = isinstance(obs_example, Mapping)
        self.obs = {k: alloc(v) for k, v in obs_example.items()} if self.is_dict else alloc(obs_example)
        self.actions = np.empty((T, E, S, A), np.float32)
        self.mean = np.empty((T, E, S, A), np.float32)
        self.values = np.empty((T, E, S), np.float64)
        self.next_values = np.empty((T, E, S), np.float64)
        self.rewards = np.empty((T, E, S), np.float64)
        self.terminated = np.zeros((T, E), np.float64)
        self.ends = np.zeros((T, E), np.float64)
        #: step -> (truncated copies (E,), final observations of the sampled agents (E, S, ...))
        self.final_obs: dict[int, tuple[np.ndarray, Any]] = {}
        self.last_obs: Any = None
        self._flat_rows: np.ndarray | None = None  # rows as flat (env * N + agent) indices, set on first store

    def store_obs(self, t: int, obs: Any, rows: tuple[np.ndarray, np.ndarray]) -> None:
        """``buf[t] = obs[rows]`` for every observation array: one ``take`` into the buffer per array
        (the same copy without the fancy-index temporary)."""
        if self._flat_rows is None:
            env_idx, agents = rows
            n = next(iter(obs.values())).shape[1] if self.is_dict else obs.shape[1]
            self._flat_rows = (np.broadcast_to(env_idx, agents.shape) * n + agents).ravel()
        for buf, x in ((b, obs[k]) for k, b in self.obs.items()) if self.is_dict else ((self.obs, obs),):
            dst = buf[t].reshape(self._flat_rows.size, *buf.shape[3:])
            if x.dtype == buf.dtype and x.flags.c_contiguous:
                np.take(x.reshape(-1, *x.shape[2:]), self._flat_rows, axis=0, out=dst)
            else:
                buf[t] = x[rows]


def _take(obs: Any, rows: tuple[np.ndarray, np.ndarray]) -> Any:
    """The sampled agents' rows ``(E, S, ...)`` of batched observations ``(E, N, ...)`` (a copy)."""
    if isinstance(obs, Mapping):
        return {k: np.ascontiguousarray(v[rows]) for k, v in obs.items()}
    return np.ascontiguousarray(obs[rows])


# ------------------------------------------------------------------------- learner
class _EpisodeStream:
    """The episodes a ``learn`` call left running: the env, its last observation and the running
    returns / lengths; a fingerprint of the env's state (step counters and positions) tells whether
    anything stepped or reset the env since."""

    def __init__(self, env: Any, obs: Any, ep_ret: np.ndarray, ep_len: np.ndarray) -> None:
        self.env, self.obs, self.ep_ret, self.ep_len = env, obs, ep_ret.copy(), ep_len.copy()
        self._print = self._fingerprint(env)

    @staticmethod
    def _fingerprint(env: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.array(env.task.t, copy=True), np.array(env.task.pos, copy=True)

    def continues(self, env: Any) -> bool:
        """Whether ``env`` is the same env, untouched since."""
        if env is not self.env:
            return False
        t, pos = self._fingerprint(env)
        return np.array_equal(t, self._print[0]) and np.array_equal(pos, self._print[1])


class _Job:
    """``fn()`` in a thread of its own; :meth:`result` joins it and returns (or raises) what it did."""

    def __init__(self, fn: Callable[[], Any]) -> None:
        self._out: list[Any] = []
        self._err: list[BaseException] = []

        def target() -> None:
            try:
                self._out.append(fn())
            except BaseException as exc:  # re-raised in the caller's thread
                self._err.append(exc)

        self._thread = threading.Thread(target=target, name="trpo-value-fit", daemon=True)
        self._thread.start()

    def result(self) -> Any:
        self._thread.join()
        if self._err:
            raise self._err[0]
        return self._out[0]


class TRPO:
    """Parameter-shared swarm TRPO; the runner's ``Learner`` (``learn(env, total_steps, callback)``).

    ``env`` is a batched swarm env (``registry.make_vec(id, num_envs=E)``): actions ``(E, N, A)``,
    ``obs`` ``(E, N, ...)``; the learner takes ``E`` from the first env it trains on (a
    ``num_envs`` given in the config must match it; every later env must have the same ``E``).
    ``total_steps`` counts env steps (one step of one copy);
    learning runs whole iterations of ``num_envs * horizon`` env steps until the budget is reached or
    the callback returns ``False``. The callback gets one dict per iteration (see :meth:`learn`).
    """

    #: the task kinds it trains on: the runner builds a batched swarm env with ``num_envs`` copies
    task_kinds: ClassVar[tuple[str, ...]] = ("swarm",)
    #: :meth:`save_state` / :meth:`load_state_dict` continue a run bitwise (the runner resumes trials)
    resumable = True

    def __init__(self, seed: int = 0, **hyper: Any) -> None:
        check_hyper(TRPOConfig, hyper)
        seed = int_seed(seed)
        self.config = TRPOConfig(**hyper)
        from algos.policies import POLICY_KINDS

        if self.config.policy not in POLICY_KINDS:
            raise ValueError(f"unknown policy kind {self.config.policy!r}; expected one of {sorted(POLICY_KINDS)}")
        self.seed = seed
        ss = np.random.SeedSequence(self.seed)
        s_init, s_torch, s_np, s_env, s_resets = (int(s.generate_state(1)[0]) for s in ss.spawn(5))
        self._init_seed = s_init
        self._torch_gen = torch.Generator().manual_seed(s_torch)
        self._rng = np.random.default_rng(s_np)
        self._env_seed = s_env % (2**31)  # the first reset's seed
        self._reset_rng = np.random.default_rng(s_resets)  # seeds of later resets (a new env in a later learn)
        self._stream: _EpisodeStream | None = None
        self.policy: SwarmPolicy | None = None
        self._vf_opt: FlatAdam | None = None
        self._vf_flat: torch.nn.Parameter | None = None  # the critic's parameters as one tensor (Adam's)
        self._native: tuple[NativeSetNet, NativeSetNet] | None = None  # (actor, critic) kernels (TRPOConfig.native)
        self._meta: dict[str, Any] = {}
        self.iteration = 0
        self.env_steps = 0
        self.stop_reason: str | None = None
        self._resets = 0  # env resets by learn() (not the resets of finished episodes)
        self._copies: int | None = None  # env copies this learner was set up with

    @property
    def num_envs(self) -> int:
        """Env copies: ``TRPOConfig.num_envs``; when that is None, the env's once set up (before:
        :data:`DEFAULT_NUM_ENVS`, what the runner builds)."""
        if self.config.num_envs is not None:
            return self.config.num_envs
        return self._copies if self._copies is not None else DEFAULT_NUM_ENVS

    # ------------------------------------------------------------------ setup
    def check_env(self, env: Any) -> int | None:
        """Raise unless ``env`` is a batched swarm env (any number of copies) whose observations this
        learner's policy can read; returns the number of local features of a flat observation
        (``None`` for ``set``)."""
        task = getattr(env, "task", None)
        if task is None or not hasattr(env, "single_observation_space"):
            raise TypeError(
                f"TRPO needs a batched swarm env (registry.make_vec(id, num_envs=...)), got {type(env).__name__}"
            )
        local_dim = task.obs_model.local.size if task.obs_model.model != "set" else None
        layout_of(self.config.policy, env.single_observation_space, local_dim)
        return local_dim

    def _setup(self, env: Any) -> None:
        local_dim = self.check_env(env)
        want = self.config.num_envs if self._copies is None else self._copies
        if want is not None and env.num_envs != want:
            what = "TRPOConfig.num_envs is" if self._copies is None else "this learner was set up with"
            raise ValueError(f"env has {env.num_envs} copies, {what} {want}")
        self._copies = int(env.num_envs)
        task = env.task
        settings = observation_settings(task)
        if self.policy is None:
            self.policy = make_policy(
                self.config.policy,
                env.single_observation_space,
                env.single_action_space,
                local_dim=local_dim,
                hidden=self.config.hidden,
                alpha=self.config.alpha,
                seed=self._init_seed,
            )
            self._vf_flat = _share_flat(self.policy.critic_parameters())
            self._vf_opt = FlatAdam(self._vf_flat, lr=self.config.vf_lr)
            self._bind_native()
            N = task.n_agents
            S = N if self.config.sub_agents is None else min(self.config.sub_agents, N)
            if S == N:  # all agents, in order
                self._agents = np.tile(np.arange(N), (env.num_envs, 1))
            else:  # drawn once per run, per copy (the original's per-worker draw)
                self._agents = np.stack([self._rng.choice(N, S, replace=False) for _ in range(env.num_envs)])
            self._meta = {
                "task_id": getattr(env, "task_id", None),
                "task_kwargs": dict(getattr(env, "task_kwargs", {}) or {}),
                "obs_settings": settings,
                "n_agents_trained": N,
            }
        elif settings != self._meta["obs_settings"]:
            raise ValueError("this learner was set up for another task or observation setting")

    def _bind_native(self) -> None:
        """The native kernels of the policy (``TRPOConfig.native`` and a policy they implement), else None."""
        use = self.config.native and native_unsupported(self.policy) is None
        self._native = (NativeSetNet(self.policy.actor), NativeSetNet(self.policy.critic)) if use else None

    @property
    def uses_native(self) -> bool:
        """Whether training runs the native kernels (``TRPOConfig.native`` and a policy they implement)."""
        return self._native is not None

    # ------------------------------------------------------------------ learn
    def learn(
        self,
        env: Any,
        total_steps: int,
        callback: Callable[[Mapping[str, Any]], bool] | None = None,
        *,
        state_path: str | Path | None = None,
        state_every: int = 1,
    ) -> TRPO:
        """Train for ``total_steps`` env steps (whole iterations).

        With ``state_path``, the full training state (:meth:`save_state`) is written there after
        every ``state_every``-th iteration (counted over the learner's life) and after the last one,
        once the callback has seen it; an interrupted run goes on with :meth:`load_state` and
        ``learn(env, total_steps - learner.env_steps, ...)`` and ends bitwise as if never cut.

        The callback receives per iteration: ``iteration``, ``steps`` (env steps so far),
        ``agent_transitions`` (all agents' transitions so far), ``samples`` (transitions used by this
        update), ``episode_returns`` / ``episode_lengths`` (episodes finished in this iteration; for
        tasks that can terminate also ``episode_successes``: ended before the time limit = capture),
        ``kl``, ``entropy``, ``surrogate_gain``, ``line_search_steps``, ``value_loss``,
        ``explained_variance``, ``sample_time``, ``update_time``, ``wall_time``. It returns
        ``False`` to stop. A non-finite action, advantage, loss or gradient stops the run: the
        parameters are left at their last finite values, :attr:`stop_reason` says what happened and
        the callback gets one last dict with ``steps`` and ``stop_reason``.

        The first call resets ``env`` with a seed derived from the learner's seed. A later call on
        the same env, untouched since, continues the running episodes (as SB3's
        ``reset_num_timesteps=False``); on another env, or one that was stepped or reset in between,
        it resets with a fresh seed from the learner's generator, so no call replays an earlier
        call's starts and the whole sequence of calls is reproducible from the seed.
        """
        if isinstance(total_steps, bool) or not isinstance(total_steps, (int, np.integer)) or total_steps < 1:
            raise ValueError(f"total_steps must be a positive int, got {total_steps!r}")
        positive_int("state_every", state_every)
        if self.config.heap_buffers:
            keep_buffers_in_heap()
        with torch_threads(self.config.torch_threads):
            self._setup(env)
            t0 = time.perf_counter()
            obs, ep_ret, ep_len = self._episodes(env)
            self._stream = None  # until this call ends with the env where it left it
            start = self.env_steps
            while self.env_steps - start < total_steps and self.stop_reason is None:
                ts = time.perf_counter()
                try:
                    buf, obs, finished = self._sample(env, obs, ep_ret, ep_len)
                    tu = time.perf_counter()
                    stats = self._update(buf)
                except TrainingDiverged as exc:
                    self.stop_reason = f"diverged at iteration {self.iteration + 1}: {exc}"
                    if callback is not None:
                        callback(
                            {"iteration": self.iteration, "steps": self.env_steps, "stop_reason": self.stop_reason}
                        )
                    break
                self.iteration += 1
                info = {
                    "iteration": self.iteration,
                    "steps": self.env_steps,
                    "agent_transitions": self.env_steps * env.n_agents,
                    "samples": int(buf.actions.size // buf.actions.shape[-1]),
                    "episode_returns": [r for r, _, _ in finished],
                    "episode_lengths": [n for _, n, _ in finished],
                    "sample_time": tu - ts,
                    "update_time": time.perf_counter() - tu,
                    "wall_time": time.perf_counter() - t0,
                    **stats,
                }
                if env.task.can_terminate:  # pursuit: an episode that ended before the time limit caught the evader
                    info["episode_successes"] = [c for _, _, c in finished]
                self._stream = _EpisodeStream(env, obs, ep_ret, ep_len)
                stop = callback is not None and callback(info) is False
                last = stop or self.env_steps - start >= total_steps
                if state_path is not None and (last or self.iteration % state_every == 0):
                    self.save_state(state_path)
                if stop:
                    break
        return self

    def _episodes(self, env: Any) -> tuple[Any, np.ndarray, np.ndarray]:
        """Where a ``learn`` call starts: the episodes the last call left running, when it trained on
        this ``env`` and nothing has stepped or reset it since; otherwise a reset, seeded with
        ``_env_seed`` the first time and with a fresh seed from ``_reset_rng`` after that (so a later
        call never replays the first call's starts, and a learner's seed fixes every start)."""
        stream = self._stream
        if stream is not None and stream.continues(env):
            return stream.obs, stream.ep_ret.copy(), stream.ep_len.copy()
        seed = self._env_seed if self._resets == 0 else int(self._reset_rng.integers(2**31))
        self._resets += 1
        obs, _ = env.reset(seed=seed)
        return obs, np.zeros(env.num_envs), np.zeros(env.num_envs, dtype=np.int64)

    def _sample(self, env: Any, obs: Any, ep_ret: np.ndarray, ep_len: np.ndarray):
        """Run ``horizon`` steps of every copy; returns the buffer, the last obs and finished episodes.

        Only the actor runs per step; the critic does not change while sampling, so the values of
        the stored observations are computed afterwards in large batches (:meth:`_values`).
        """
        policy, cfg = self.policy, self.config
        E, N, T = env.num_envs, env.n_agents, cfg.horizon
        A = policy.action_dim
        S = self._agents.shape[1]
        rows = (np.arange(E)[:, None], self._agents)  # (E, S) index into (E, N)
        buf = _Rollout(obs, T, E, S, A)
        std = policy.log_std.detach().exp()
        finished: list[tuple[float, int, bool]] = []
        weights = self._native[0].flat_params() if self._native is not None else None  # fixed while sampling
        with torch.inference_mode():
            for t in range(T):
                if self._native is not None:
                    mu = self._native[0].forward(obs, weights)
                else:
                    x, _ = obs_to_torch(obs, policy.layout)
                    mu = policy.mean(x)
                a = mu + std * torch.randn(mu.shape, generator=self._torch_gen)
                an = a.numpy().reshape(E, N, A)
                if not np.isfinite(an).all():
                    raise TrainingDiverged(f"the policy produced non-finite actions at iteration {self.iteration + 1}")
                buf.store_obs(t, obs, rows)
                buf.actions[t] = an[rows]
                buf.mean[t] = mu.numpy().reshape(E, N, A)[rows]
                obs, rew, term, trunc, info = env.step(an)
                buf.rewards[t] = rew[rows]
                ep_ret += team_reward(rew, info["alive"])
                ep_len += 1
                done_term, done_trunc = term[:, 0], trunc[:, 0]
                done = done_term | done_trunc
                if done.any():
                    buf.terminated[t], buf.ends[t] = done_term, done
                    if done_trunc.any():  # keep the final observation: the time limit bootstraps from it
                        buf.final_obs[t] = (done_trunc, _take(obs, rows))
                    for e in np.flatnonzero(done):
                        finished.append((float(ep_ret[e]), int(ep_len[e]), bool(done_term[e])))
                    ep_ret[done], ep_len[done] = 0.0, 0
                    obs, _ = env.reset(options={"reset_mask": done})
        buf.last_obs = _take(obs, rows)
        self.env_steps += T * E
        return buf, obs, finished

    def _values(self, obs: Any) -> np.ndarray:
        """Critic values of stored observations ``(..., S, ...)`` -> ``(...)`` in chunks."""
        x, lead = obs_to_torch(obs, self.policy.layout)
        n = int(np.prod(lead))
        if self._native is not None:
            return self._native[1].forward(x).numpy().astype(np.float64).reshape(lead)
        out = np.empty(n, np.float64)
        with torch.inference_mode():
            for sl in self._chunks(n):
                out[sl] = self.policy.value(select(x, sl)).numpy()
        return out.reshape(lead)

    # ----------------------------------------------------------------- update
    def _batch(self, buf: _Rollout) -> Batch:
        cfg = self.config
        T, E, S = buf.values.shape
        buf.values[:] = self._values(buf.obs)
        buf.next_values[:-1] = buf.values[1:]
        buf.next_values[-1] = self._values(buf.last_obs)
        for t, (mask, final) in buf.final_obs.items():
            buf.next_values[t][mask] = self._values(final)[mask]
        term = np.broadcast_to(buf.terminated[..., None], (T, E, S)).reshape(T, E * S)
        ends = np.broadcast_to(buf.ends[..., None], (T, E, S)).reshape(T, E * S)
        adv = gae(
            buf.rewards.reshape(T, -1),
            buf.values.reshape(T, -1),
            buf.next_values.reshape(T, -1),
            term,
            ends,
            cfg.gamma,
            cfg.lam,
        )
        ret = adv + buf.values.reshape(T, -1)
        if not (np.isfinite(adv).all() and np.isfinite(ret).all()):
            raise TrainingDiverged("non-finite advantages (the value function diverged)")
        flat_adv = adv.ravel()
        std = flat_adv.std()
        flat_adv = (flat_adv - flat_adv.mean()) / (std if std > 0 else 1.0)

        def flat(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(x.reshape(T * E * S, *x.shape[3:])))

        obs = {k: flat(v) for k, v in buf.obs.items()} if buf.is_dict else flat(buf.obs)
        actions, old_mean = flat(buf.actions), flat(buf.mean)
        return Batch(
            obs=obs,
            actions=actions,
            old_mean=old_mean,
            old_logp=gaussian_logp(actions, old_mean, self.policy.log_std.detach()),
            advantages=torch.from_numpy(flat_adv.astype(np.float32)),
            returns=torch.from_numpy(ret.ravel().astype(np.float32)),
            values=torch.from_numpy(buf.values.ravel().astype(np.float32)),
        )

    def _chunks(self, n: int) -> Iterator[slice]:
        size = self.config.chunk
        for i in range(0, n, size):
            yield slice(i, min(n, i + size))

    def _losses(self, b: Batch, old_logstd: torch.Tensor, grad: bool = False) -> tuple[float, float, float]:
        """Surrogate, mean KL(old || new) and entropy over the batch; with ``grad`` accumulates the
        gradient of the objective (surrogate + entropy bonus) into the actor's ``.grad``."""
        policy, n = self.policy, len(b)
        logstd = policy.log_std
        if self._native is not None:
            return self._losses_native(b, old_logstd, grad)
        surr = kl = 0.0
        for sl in self._chunks(n):
            with torch.set_grad_enabled(grad):
                mu = policy.mean(select(b.obs, sl))
                ratio = torch.exp(gaussian_logp(b.actions[sl], mu, logstd) - b.old_logp[sl])
                s = (ratio * b.advantages[sl]).sum() / n
                if grad:
                    s.backward()
                surr += float(s.detach())
                if not grad:
                    kl += float(gaussian_kl(b.old_mean[sl], old_logstd, mu, logstd).sum()) / n
        entropy = float((logstd.detach() + 0.5 * math.log(2 * math.pi * math.e)).sum())
        return surr, kl, entropy

    def _losses_native(self, b: Batch, old_logstd: torch.Tensor, grad: bool) -> tuple[float, float, float]:
        """:meth:`_losses` on the native kernels: the action means of the whole batch in one pass; with
        ``grad`` autograd runs only from the means on (``d surrogate / d mu`` and ``d / d log_std``) and
        the kernel's backward pass takes the means' gradient to the network's parameters."""
        policy, n = self.policy, len(b)
        actor = self._native[0]
        logstd = policy.log_std
        mu = actor.forward(b.obs)
        with torch.set_grad_enabled(grad):
            if grad:
                mu.requires_grad_(True)
            ratio = torch.exp(gaussian_logp(b.actions, mu, logstd) - b.old_logp)
            s = (ratio * b.advantages).sum() / n
            if grad:
                s.backward()
                net = actor.vjp(b.obs, mu.grad).to(torch.float32)
                i = 0
                for p in actor.params_list:
                    k = p.numel()
                    g = net[i : i + k].view_as(p)
                    p.grad = g.clone() if p.grad is None else p.grad + g
                    i += k
            surr = float(s.detach())
        kl = float(gaussian_kl(b.old_mean, old_logstd, mu.detach(), logstd.detach()).sum()) / n if not grad else 0.0
        entropy = float((logstd.detach() + 0.5 * math.log(2 * math.pi * math.e)).sum())
        return surr, kl, entropy

    def _fvp_factory(self, b: Batch, old_logstd: torch.Tensor) -> Callable[[torch.Tensor], torch.Tensor]:
        """``v -> (H_KL + damping I) v`` on every ``fvp_every``-th sample.

        ``H_KL`` is the Hessian of the mean KL(old || new) at the current (= old) parameters, the
        Fisher matrix. The KL gradients are built once per chunk with their graphs kept, so every
        product is one backward pass per chunk."""
        policy, cfg = self.policy, self.config
        params = policy.actor_parameters()
        n = len(range(0, len(b), cfg.fvp_every))
        obs = select(b.obs, slice(0, len(b), cfg.fvp_every))
        if self._native is not None:
            return self._fvp_native(obs, n, old_logstd)
        grads = []
        for sl in self._chunks(n):
            mu = policy.mean(select(obs, sl))
            kl = gaussian_kl(mu.detach(), old_logstd, mu, policy.log_std).sum() / n
            grads.append(_flat(list(torch.autograd.grad(kl, params, create_graph=True))))

        def fvp(v: torch.Tensor) -> torch.Tensor:
            out = cfg.cg_damping * v
            for g in grads:
                out = out + _flat(list(torch.autograd.grad(torch.dot(g, v), params, retain_graph=True)))
            return out

        return fvp

    def _fvp_native(self, obs: Any, n: int, old_logstd: torch.Tensor) -> Callable[[torch.Tensor], torch.Tensor]:
        """The Fisher-vector product on the native kernels: ``(H_KL + damping I) v`` with the mean
        network's block ``J^T diag(1 / (n sigma^2)) J`` (the Gauss-Newton form of the KL's Hessian at the
        current parameters, :mod:`algos.policies.native_set`) and the log-std block ``2 I`` (the
        Hessian of the mean KL in ``log_std`` there; the mixed block is 0)."""
        actor, cfg = self._native[0], self.config
        obs = {k: v.contiguous() for k, v in obs.items()}
        coef = (torch.exp(-2.0 * old_logstd) / n).to(torch.float32)
        params = actor.flat_params()
        P = actor.P

        def fvp(v: torch.Tensor) -> torch.Tensor:
            out = cfg.cg_damping * v
            out[:P] += actor.gn_fvp(obs, v[:P], coef, params).to(v.dtype)
            out[P:] += 2.0 * v[P:]
            return out

        return fvp

    def _update(self, buf: _Rollout) -> dict[str, Any]:
        """One TRPO update: the policy step, then the value fit. With the native kernels and
        ``TRPOConfig.value_fit_thread`` the value fit runs in a second thread beside the policy step
        (both in native code without the GIL): the two read the same batch and touch disjoint
        parameters and the value fit's permutations are drawn first, so the numbers are those of the
        sequential order."""
        cfg, policy = self.config, self.policy
        b = self._batch(buf)
        critic_before = {k: v.clone() for k, v in policy.critic.state_dict().items()}
        job = None
        if self._native is not None and cfg.value_fit_thread:
            opt = self._vf_opt
            opt_before = (opt.steps, opt.exp_avg.clone(), opt.exp_avg_sq.clone())
            job = _Job(self._fit_value_native(b))
        try:
            stats = self._policy_step(b)
        except TrainingDiverged:
            if job is not None:  # as the sequential order: no value fit after a diverged policy step
                job.result()
                policy.critic.load_state_dict(critic_before)
                opt.steps = opt_before[0]
                opt.exp_avg.copy_(opt_before[1])
                opt.exp_avg_sq.copy_(opt_before[2])
            raise
        stats.update(job.result() if job is not None else self._fit_value(b))
        if not math.isfinite(stats["value_loss"]):
            policy.critic.load_state_dict(critic_before)
            raise TrainingDiverged("non-finite value loss")
        return stats

    def _policy_step(self, b: Batch) -> dict[str, Any]:
        """The natural-gradient step with line search on the actor; its stats."""
        cfg, policy = self.config, self.policy
        params = policy.actor_parameters()
        old_logstd = policy.log_std.detach().clone()
        entropy_bonus = cfg.ent_coef  # the objective's entropy term is state independent

        for p in params:
            p.grad = None
        surr_before, _, entropy = self._losses(b, old_logstd, grad=True)
        g = _flat([p.grad if p.grad is not None else torch.zeros_like(p) for p in params])
        if entropy_bonus:
            g[-policy.action_dim :] += entropy_bonus
        for p in params:
            p.grad = None
        stats: dict[str, Any] = {"surrogate_gain": 0.0, "line_search_steps": 0, "kl": 0.0, "entropy": entropy}
        if not (math.isfinite(surr_before) and torch.isfinite(g).all()):
            raise TrainingDiverged("non-finite surrogate loss or policy gradient")
        if not torch.allclose(g, torch.zeros_like(g)):
            fvp = self._fvp_factory(b, old_logstd)
            step_dir = conjugate_gradient(fvp, g, cfg.cg_iters)
            shs = 0.5 * torch.dot(step_dir, fvp(step_dir))
            full = step_dir / torch.sqrt(shs / cfg.max_kl)
            del fvp
            before = _flat([p.detach() for p in params]).clone()
            obj_before = surr_before + entropy_bonus * entropy
            accepted = False
            if torch.isfinite(full).all() and float(shs) > 0:
                frac = 1.0
                for k in range(cfg.ls_steps):
                    _set_flat(params, before + frac * full)
                    surr, kl, ent = self._losses(b, old_logstd)
                    improve = surr + entropy_bonus * ent - obj_before
                    ok = math.isfinite(surr) and math.isfinite(kl)
                    if ok and kl <= cfg.ls_kl_factor * cfg.max_kl and improve >= 0:
                        stats.update(surrogate_gain=improve, line_search_steps=k + 1, kl=kl, entropy=ent)
                        accepted = True
                        break
                    frac *= 0.5
            if not accepted:
                _set_flat(params, before)
                if not torch.isfinite(full).all():
                    raise TrainingDiverged("non-finite natural-gradient step (conjugate gradient)")
        return stats

    def _explained_variance(self, b: Batch) -> float:
        var = float(b.returns.var())
        return float("nan") if var == 0 else 1.0 - float((b.returns - b.values).var()) / var

    def _fit_value_native(self, b: Batch) -> Callable[[], dict[str, float]]:
        """The native value fit with its permutations drawn now (the generator's order of the eager
        path); returns the call that runs it."""
        cfg, n = self.config, len(b)
        mb = min(cfg.vf_minibatch * self.num_envs, n)
        perms = torch.stack([torch.randperm(n, generator=self._torch_gen) for _ in range(cfg.vf_epochs)])
        ev = self._explained_variance(b)
        opt, critic = self._vf_opt, self._native[1]

        def run() -> dict[str, float]:
            opt.steps, mb_losses = critic.value_fit(b.obs, b.returns, perms, mb, self._vf_flat.data, opt.exp_avg,
                                                    opt.exp_avg_sq, opt.steps, opt.lr, (opt.beta1, opt.beta2),
                                                    opt.eps)  # fmt: skip
            loss = float(np.mean(mb_losses)) if mb_losses.size else float("nan")
            return {"value_loss": loss, "explained_variance": ev}

        return run

    def _fit_value(self, b: Batch) -> dict[str, float]:
        cfg, policy = self.config, self.policy
        if self._native is not None:
            return self._fit_value_native(b)()
        n = len(b)
        ret = b.returns
        ev = self._explained_variance(b)
        mb = min(cfg.vf_minibatch * self.num_envs, n)  # the original's 64 per worker, averaged over workers
        params = policy.critic_parameters()
        losses = []
        for _ in range(cfg.vf_epochs):
            perm = torch.randperm(n, generator=self._torch_gen)
            obs, target = select(b.obs, perm), ret[perm]  # one shuffled copy per epoch: contiguous minibatches
            for i in range(0, n - mb + 1, mb):
                part = slice(i, i + mb)
                loss = ((policy.value(select(obs, part)) - target[part]) ** 2).mean()
                for p in params:
                    p.grad = None
                loss.backward()
                _gather_grad(self._vf_flat, params)
                self._vf_opt.step()
                losses.append(float(loss.detach()))
        return {"value_loss": float(np.mean(losses)) if losses else float("nan"), "explained_variance": ev}

    # ------------------------------------------------------------- inference
    def act(self, obs: Any, deterministic: bool = True) -> np.ndarray:
        """Actions ``(E, N, A)`` for batched observations (the policy's mean when deterministic)."""
        if self.policy is None:
            raise RuntimeError("TRPO.act before learn(): the policy is built from the env's spaces")
        return self.policy.act(obs, deterministic=deterministic, generator=self._torch_gen)

    def save(self, path: str | Path) -> Path:
        """Write a self-describing checkpoint (see :func:`algos.policies.checkpoint.save_checkpoint`)."""
        if self.policy is None:
            raise RuntimeError("TRPO.save before learn(): nothing trained yet")
        return save_checkpoint(
            path,
            self.policy,
            algo="trpo",
            hyper={**asdict(self.config), "num_envs": self.num_envs},
            iteration=self.iteration,
            env_steps=self.env_steps,
            **self._meta,
        )

    # ---------------------------------------------------------- resumable state
    def state_dict(self) -> dict[str, Any]:
        """The learner's full training state after its last iteration (deep copies): config and
        seed, policy and value-function weights, the value fit's Adam moments and step count, the
        torch and numpy generators, the sub-agent choice, iteration / step / reset counters, the stop
        reason and — for the episodes left running — the env's complete state
        (:meth:`~swarm_envs.batched.BatchedSwarmEnv.snapshot`), the last observation and the running
        returns. Where the env cannot be snapshot (``colias`` physics: Edge, Link) ``episodes`` is
        ``None`` and the next ``learn`` starts new episodes from a reset seeded by the learner's
        generator (reproducible from the seed and the iteration cut at, not bitwise the uncut run)."""
        if self.policy is None or self._vf_opt is None:
            raise RuntimeError("TRPO.state_dict before learn(): nothing to save yet")
        episodes = None
        if self._stream is not None:
            try:
                env_state = self._stream.env.snapshot()
            except (AttributeError, NotImplementedError):
                env_state = None
            if env_state is not None:
                st = self._stream
                episodes = {"env": env_state, "obs": _copy_obs(st.obs), "ep_ret": st.ep_ret.copy(),
                            "ep_len": st.ep_len.copy()}  # fmt: skip
        opt = self._vf_opt
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "config": asdict(self.config),
            "seed": self.seed,
            "policy_config": self.policy.config(),
            "policy": {k: v.detach().clone() for k, v in self.policy.state_dict().items()},
            "vf_opt": {"steps": opt.steps, "exp_avg": opt.exp_avg.clone(), "exp_avg_sq": opt.exp_avg_sq.clone()},
            "torch_generator": self._torch_gen.get_state(),
            "rng": self._rng.bit_generator.state,
            "reset_rng": self._reset_rng.bit_generator.state,
            "agents": self._agents.copy(),
            "copies": self._copies,
            "meta": dict(self._meta),
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "resets": self._resets,
            "stop_reason": self.stop_reason,
            "episodes": episodes,
        }

    def load_state_dict(self, state: Mapping[str, Any], env: Any = None) -> None:
        """Continue from :meth:`state_dict` of a learner with the same seed and hyper-parameters
        (anything else raises ``ValueError`` and changes nothing). With ``env`` (a batched env of
        the same task, settings and copies) its state is restored too, so the next ``learn(env, ...)``
        continues the saved episodes; without, the next ``learn`` starts from a seeded reset."""
        if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
            raise ValueError(f"not a TRPO training state (expected format {STATE_FORMAT!r})")
        if state.get("version") != STATE_VERSION:
            raise ValueError(f"TRPO training state version {state.get('version')!r}, expected {STATE_VERSION}")
        mine = asdict(self.config)
        diff = [f"{k}: saved {state['config'].get(k)!r}, this learner {v!r}" for k, v in mine.items()
                if state["config"].get(k) != v]  # fmt: skip
        if state["seed"] != self.seed:
            diff.insert(0, f"seed: saved {state['seed']!r}, this learner {self.seed!r}")
        if diff:
            raise ValueError(f"the training state is of another learner ({'; '.join(diff)})")
        episodes = state["episodes"]
        if env is not None:
            self.check_env(env)
            if state["copies"] is not None and env.num_envs != state["copies"]:
                raise ValueError(f"env has {env.num_envs} copies, the saved learner trained on {state['copies']}")
            if episodes is not None:
                env.restore(episodes["env"])  # validates before it changes anything
        cfg = state["policy_config"]
        policy = policy_class(cfg["kind"]).from_config(cfg)
        policy.load_state_dict(state["policy"])
        vf_flat = _share_flat(policy.critic_parameters())
        opt = FlatAdam(vf_flat, lr=self.config.vf_lr)
        opt.steps = int(state["vf_opt"]["steps"])
        opt.exp_avg.copy_(state["vf_opt"]["exp_avg"])
        opt.exp_avg_sq.copy_(state["vf_opt"]["exp_avg_sq"])
        self.policy, self._vf_flat, self._vf_opt = policy, vf_flat, opt
        self._bind_native()
        self._torch_gen.set_state(state["torch_generator"])
        self._rng.bit_generator.state = state["rng"]
        self._reset_rng.bit_generator.state = state["reset_rng"]
        self._agents = np.array(state["agents"], copy=True)
        self._copies = state["copies"]
        self._meta = dict(state["meta"])
        self.iteration, self.env_steps = int(state["iteration"]), int(state["env_steps"])
        self._resets, self.stop_reason = int(state["resets"]), state["stop_reason"]
        self._stream = None
        if env is not None and episodes is not None:
            self._stream = _EpisodeStream(env, _copy_obs(episodes["obs"]), episodes["ep_ret"], episodes["ep_len"])

    def save_state(self, path: str | Path, extra: Mapping[str, Any] | None = None) -> Path:
        """Write :meth:`state_dict` (and ``extra``, e.g. a runner's rows) atomically to ``path``
        (:func:`algos.common.state_file.write_state`: a pickle; load only state files you wrote —
        the shareable artefact is the weights-only policy checkpoint of :meth:`save`)."""
        return write_state(path, self.state_dict(), extra)

    def load_state(self, path: str | Path, env: Any = None) -> dict[str, Any]:
        """Continue from a :meth:`save_state` file (see :meth:`load_state_dict`); returns its ``extra``.
        A missing, truncated or foreign file raises ``ValueError`` naming it."""
        payload = self.read_state(path)
        try:
            self.load_state_dict(payload["state"], env)
        except ValueError as exc:
            raise ValueError(f"training state {path}: {exc}") from None
        return payload["extra"]

    @staticmethod
    def read_state(path: str | Path) -> dict[str, Any]:
        """The ``{"state", "extra"}`` of a :meth:`save_state` file (changes no learner)."""
        return read_state(path, "TRPO training state")


def _copy_obs(obs: Any) -> Any:
    if isinstance(obs, Mapping):
        return {k: np.array(v, copy=True) for k, v in obs.items()}
    return np.array(obs, copy=True)
