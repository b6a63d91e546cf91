"""Stable-Baselines3 adapters: the zoo's set embedding as an SB3 features extractor, and sb3-contrib's
TRPO set up as close to the thesis's swarm TRPO (:mod:`algos.trpo`) as it allows — the cross-check.

Both train on the SB3 ``VecEnv`` façade over (env copy, agent) pairs
(:func:`registry.make_sb3_vec`), whose sub-env ``k`` is agent ``k % N`` of copy ``k // N``::

    import registry
    from algos.sb3 import make_sb3_trpo
    venv = registry.make_sb3_vec("pszoo/RendezvousGlobal-v0", num_envs=10, seed=0, feature_set="extended")
    model = make_sb3_trpo(venv, horizon=512, seed=0)   # one rollout = 10 x 512 env steps
    model.learn(total_timesteps=100 * 10 * 512 * venv.task.n_agents)   # SB3 counts agent transitions

Requires ``stable-baselines3`` and ``sb3-contrib`` (extra ``[sb3]``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from sb3_contrib import TRPO
from stable_baselines3 import PPO
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn
from torch.distributions import Normal

from algos.policies.pooling import SetEmbedding, fused_pool, normc_


class SetEmbeddingExtractor(BaseFeaturesExtractor):
    """``[SetEmbedding(neighbors, mask), [SetEmbedding(evaders, evader_mask)], [local]]`` for SB3.

    Reads the ``set`` observation model's Dict (keys ``neighbors``, ``mask``, optional ``local``,
    optional ``evaders`` + ``evader_mask``); the embeddings are the very
    :class:`~algos.policies.pooling.SetEmbedding` modules of the zoo's policies (``embed``,
    ``embed_evaders``), so the output is the input of the thesis's ReLU layer (Fig. 4.1a).
    ``features_dim = features * (1 or 2) + local``.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        features: int = 64,
        pooling: str = "mean",
        alpha: float = 1.0,
        seed: int | None = None,
    ) -> None:
        if not isinstance(observation_space, spaces.Dict) or not {"neighbors", "mask"} <= set(observation_space.spaces):
            raise ValueError(
                f"SetEmbeddingExtractor reads the 'set' observation model (a Dict with 'neighbors' and 'mask'), "
                f"got {observation_space}"
            )
        sp = observation_space.spaces
        has_ev = "evaders" in sp
        if has_ev and "evader_mask" not in sp:
            raise ValueError("the observation has 'evaders' but no 'evader_mask'")
        local = int(sp["local"].shape[-1]) if "local" in sp else 0
        super().__init__(observation_space, features * (2 if has_ev else 1) + local)
        g = torch.Generator().manual_seed(int(seed)) if seed is not None else None
        self.embed = SetEmbedding(int(sp["neighbors"].shape[-1]), features, pooling, alpha, g)
        self.embed_evaders = SetEmbedding(int(sp["evaders"].shape[-1]), features, pooling, alpha, g) if has_ev else None
        self.has_local = local > 0

    def sets(self) -> list[tuple[str, str, SetEmbedding]]:
        """``(rows key, mask key, embedding)`` of every set this extractor pools."""
        out = [("neighbors", "mask", self.embed)]
        if self.embed_evaders is not None:
            out.append(("evaders", "evader_mask", self.embed_evaders))
        return out

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        parts = [emb(observations[rows], observations[mask]) for rows, mask, emb in self.sets()]
        if self.has_local:
            parts.append(observations["local"])
        return torch.cat(parts, dim=-1)


def _mean_weights(mask: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """``(B, K)`` mask -> ``(B, 1, K)`` weights ``m / max(sum m, 1)`` of the masked mean."""
    m = (mask > 0.5).to(dtype)
    return (m / m.sum(dim=-1, keepdim=True).clamp_min(1.0)).unsqueeze(1)


def _relu_features(flat: torch.Tensor, emb: SetEmbedding) -> torch.Tensor:
    """``relu(flat W + b)`` ``(M, H)``: oneDNN's fused linear + ReLU where torch has it (one pass over
    the ``(M, H)`` activations instead of two), else ``addmm`` and an in-place clamp; equal results."""
    if _ONEDNN_LINEAR_RELU and flat.dtype == torch.float32 and flat.device.type == "cpu":
        try:
            return torch.ops.mkldnn._linear_pointwise(flat, emb.weight.t(), emb.bias, "relu", [], "")
        except (RuntimeError, AttributeError):
            pass
    return torch.addmm(emb.bias, flat, emb.weight).clamp_min_(0.0)


_ONEDNN_LINEAR_RELU = bool(torch.backends.mkldnn.is_available()) and hasattr(torch.ops.mkldnn, "_linear_pointwise")


def fused_set_features(extractors: Sequence[SetEmbeddingExtractor], obs: dict[str, torch.Tensor]) -> list[torch.Tensor]:
    """The features of several :class:`SetEmbeddingExtractor` of the same observation (e.g. the actor's
    and the critic's) without autograd: the masked-mean weights of each set once for all of them, then
    per embedding ``relu(rows W + b)`` (:func:`_relu_features`) and one ``bmm`` with the weights. Equal to
    ``[ex(obs) for ex in extractors]`` (the embeddings' own inference path). Mean pooling only; other
    poolings, or with gradients, call the extractors one by one. (One product with the embeddings'
    weights side by side was measured slower on CPU: its (B K, 2 H) activations leave the cache.)"""
    if torch.is_grad_enabled() or any(e.pooling != "mean" for ex in extractors for _, _, e in ex.sets()):
        return [ex(obs) for ex in extractors]
    parts: list[list[torch.Tensor]] = [[] for _ in extractors]
    for i, (rows_key, mask_key, first) in enumerate(extractors[0].sets()):
        rows = obs[rows_key]
        if rows.ndim != 3 or rows.shape[-1] != first.in_features:
            expected = f"(B, K, {first.in_features})"
            raise ValueError(f"set rows {rows_key!r} must have shape {expected}, got {tuple(rows.shape)}")
        B, K, F = rows.shape
        flat = rows.reshape(B * K, F)
        w = _mean_weights(obs[mask_key], rows.dtype)
        for out, ex in zip(parts, extractors, strict=True):
            emb = ex.sets()[i][2]
            out.append(torch.bmm(w, _relu_features(flat, emb).view(B, K, -1)).squeeze(1))
    if extractors[0].has_local:
        for out in parts:
            out.append(obs["local"])
    return [torch.cat(p, dim=-1) for p in parts]


_ACTIVATIONS = {nn.ReLU: "relu", nn.Tanh: "tanh"}


def set_actor_critic(
    activation: str,
    pi_embed: tuple[torch.Tensor, torch.Tensor],
    vf_embed: tuple[torch.Tensor, torch.Tensor],
    pi_layers: tuple[tuple[torch.Tensor, torch.Tensor], ...],
    vf_layers: tuple[tuple[torch.Tensor, torch.Tensor], ...],
    action: tuple[torch.Tensor, torch.Tensor],
    value: tuple[torch.Tensor, torch.Tensor],
    rows: torch.Tensor,
    mask: torch.Tensor,
    local: torch.Tensor | None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Action means ``(B, A)`` and values ``(B, 1)`` of a :class:`SwarmActorCriticPolicy` with a
    mean-embedding set extractor for the actor and one for the critic, as a pure function of the
    weights (``(weight, bias)`` pairs; embeddings stored ``(in, out)``, linear layers ``(out, in)``):
    :func:`~algos.policies.pooling.fused_pool` of each embedding (+ ``local``), the MLP layers with
    ``activation`` (``"relu"`` / ``"tanh"``), the action and value outputs. ``rows (B, K, F)``,
    ``mask (B, K)`` of 0/1. Eager, it computes what the policy's modules compute (up to float
    summation order); ``torch.compile`` fuses each embedding's layer, ReLU and pooling into one loop
    over the rows (:func:`compiled_set_actor_critic`)."""
    act = torch.relu if activation == "relu" else torch.tanh
    heads = []
    for embed, layers in ((pi_embed, pi_layers), (vf_embed, vf_layers)):
        h = fused_pool("mean", embed[0], embed[1], rows, mask)
        if local is not None:
            h = torch.cat([h, local], dim=-1)
        for w, b in layers:
            h = act(nn.functional.linear(h, w, b))
        heads.append(h)
    return nn.functional.linear(heads[0], *action), nn.functional.linear(heads[1], *value)


def set_actor_critic_sample(
    log_std: torch.Tensor, noise: torch.Tensor, *args: Any
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Actions ``mean + exp(log_std) noise``, values and the actions' log-probabilities under the
    diagonal Gaussian (summed over the action dimensions, SB3's ``DiagGaussianDistribution``) from
    :func:`set_actor_critic` ``(*args)`` and standard-normal ``noise (B, A)`` (zeros: the mean)."""
    mean, values = set_actor_critic(*args)
    actions = mean + torch.exp(log_std) * noise
    log_prob = (-0.5 * noise * noise - log_std - 0.5 * math.log(2.0 * math.pi)).sum(dim=-1)
    return actions, values, log_prob


_COMPILED: list[Any] = []


def compiled_set_actor_critic() -> Any:
    """:func:`set_actor_critic_sample` compiled with ``torch.compile`` (static shapes), made once per
    process: the weights are arguments, so every policy of the same sizes shares one kernel. Needs a
    C++ compiler at run time (inductor's CPU backend); the first call of a shape compiles (seconds).
    Floating-point contraction is on for this kernel only (the embedding's products and sums become
    fused multiply-adds: ~15 % faster on AVX2, one rounding fewer per term)."""
    if not _COMPILED:
        fma = {"cpp.enable_floating_point_contract_flag": "fast"}
        _COMPILED.append(torch.compile(set_actor_critic_sample, dynamic=False, options=fma))
    return _COMPILED[0]


class SwarmActorCriticPolicy(MultiInputActorCriticPolicy):
    """SB3's ``MultiInputActorCriticPolicy`` with a lean rollout pass for the ``set`` observation: with
    separate actor and critic :class:`SetEmbeddingExtractor` (the thesis's separate value net), the
    observation is preprocessed once and both embeddings share their masked-mean weights
    (:func:`fused_set_features`) when no gradient is taken (rollouts, ``predict``). Training passes
    (``evaluate_actions`` under autograd) are SB3's, unchanged. Same parameters, same outputs up to
    float summation order (bitwise in practice); loads and saves like the parent."""

    def _fusable(self) -> bool:
        return (
            not self.share_features_extractor
            and isinstance(self.pi_features_extractor, SetEmbeddingExtractor)
            and isinstance(self.vf_features_extractor, SetEmbeddingExtractor)
            and not torch.is_grad_enabled()
        )

    def extract_features(self, obs: Any, features_extractor: BaseFeaturesExtractor | None = None) -> Any:
        if features_extractor is None and self._fusable():
            pre = preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images)
            pi, vf = fused_set_features((self.pi_features_extractor, self.vf_features_extractor), pre)
            return pi, vf
        return super().extract_features(obs, features_extractor)

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor) -> Any:
        """SB3's diagonal Gaussian; without autograd built with ``validate_args=False`` (the mean comes
        from the network, the std from ``log_std``: the argument checks cost more than the sampling)."""
        if torch.is_grad_enabled() or type(self.action_dist) is not DiagGaussianDistribution:
            return super()._get_action_dist_from_latent(latent_pi)
        return self._gaussian(self.action_net(latent_pi))

    def _gaussian(self, mean: torch.Tensor) -> Any:
        self.action_dist.distribution = Normal(mean, torch.ones_like(mean) * self.log_std.exp(), validate_args=False)
        return self.action_dist

    # ------------------------------------------------------------- compiled rollout pass
    #: batch size that :meth:`forward` runs through the compiled kernel (None: off; :meth:`compile_rollouts`)
    compiled_batch: int | None = None
    #: the native rollout pass (:class:`algos.sb3_native.NativeActorCritic`; None: off; :meth:`native_rollouts`)
    native: Any = None
    _box_obs = False  # every observation key a Box (SB3's preprocessing: .float()); set by native_rollouts

    def kernel_unsupported(self) -> str | None:
        """Why :func:`set_actor_critic` cannot compute this policy's forward pass (None: it can)."""
        if self.share_features_extractor:
            return "the actor and the critic share their features extractor"
        exs = (self.pi_features_extractor, self.vf_features_extractor)
        if not all(isinstance(ex, SetEmbeddingExtractor) for ex in exs):
            return "the features extractors are not SetEmbeddingExtractor"
        if any(ex.embed_evaders is not None or ex.embed.pooling != "mean" for ex in exs):
            return "the extractors pool an evader set or do not use mean pooling"
        if type(self.action_dist) is not DiagGaussianDistribution:
            return f"the action distribution is {type(self.action_dist).__name__}, not a diagonal Gaussian"
        for net in (self.mlp_extractor.policy_net, self.mlp_extractor.value_net):
            mods = list(net)
            pairs = list(zip(mods[::2], mods[1::2], strict=False))
            if len(mods) % 2 or not all(isinstance(a, nn.Linear) and type(b) in _ACTIVATIONS for a, b in pairs):
                return f"the MLP {net} is not Linear + ReLU/Tanh layers"
            if {type(b) for _, b in pairs} - {self.activation_fn}:
                return "the MLP layers mix activations"
        if self.activation_fn not in _ACTIVATIONS:
            return f"activation {self.activation_fn.__name__} is not ReLU or Tanh"
        return None

    def compile_rollouts(self, batch: int) -> None:
        """Run :meth:`forward` without autograd for batches of ``batch`` observations (the rollout's
        ``E * N`` sub-envs) through :func:`compiled_set_actor_critic`: one compiled kernel for both
        embeddings, the MLPs and the outputs; the Gaussian sampling and log-probabilities stay SB3's.
        Same function as the modules up to float32 summation order (~1e-6 relative); other batch
        sizes, autograd passes and ``evaluate_actions`` are unchanged. If compiling fails (no C++
        compiler) it warns once and falls back to the eager pass. ``ValueError`` when the
        architecture has no kernel (:meth:`kernel_unsupported`)."""
        why = self.kernel_unsupported()
        if why is not None:
            raise ValueError(f"no compiled rollout pass for this policy: {why}")
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch must be a positive int, got {batch!r}")
        self.compiled_batch = batch

    def native_rollouts(self) -> None:
        """Run every no-gradient :meth:`forward`, :meth:`predict_values` and :meth:`_predict` (rollouts,
        time-limit bootstraps, ``predict``; any batch size) through the hand-written C++ kernel of
        :mod:`algos.sb3_native`: both embeddings, the MLPs, the outputs and the Gaussian draw (the noise
        drawn as SB3's ``Normal.rsample`` draws it), the weights read from the modules at every call.
        Equal to the eager pass up to float32 summation order (~1e-6); autograd passes and
        ``evaluate_actions`` stay SB3's. ``ValueError`` when the architecture has no kernel
        (:meth:`kernel_unsupported`); :class:`~algos.native.NativeBuildError` without a C++ compiler."""
        from algos.sb3_native import NativeActorCritic

        self.native = NativeActorCritic(self)
        self._box_obs = all(isinstance(sp, spaces.Box) for sp in self.observation_space.spaces.values())

    def _native_on(self, obs: Any) -> bool:
        return self.native is not None and not torch.is_grad_enabled() and isinstance(obs, dict) and "mask" in obs

    def _native_pass(self, obs: Any, deterministic: bool, actor: bool = True, critic: bool = True) -> Any:
        # SB3's preprocessing of Box keys is ``.float()``: nothing to do for float32 tensors
        float32 = self._box_obs and all(v.dtype is torch.float32 for v in obs.values())
        pre = obs if float32 else preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images)
        shape = (pre["mask"].shape[0], self.action_net.out_features)
        # the draw SB3's Normal.rsample makes (same generator call, same stream); deterministic: the mean
        noise = None if deterministic or not actor else torch.empty(shape, dtype=self.log_std.dtype).normal_()
        return self.native(pre, noise, actor=actor, critic=critic)

    def predict_values(self, obs: Any) -> torch.Tensor:
        if self._native_on(obs):
            return self._native_pass(obs, True, actor=False)[1]
        return super().predict_values(obs)

    def _predict(self, observation: Any, deterministic: bool = False) -> torch.Tensor:
        if self._native_on(observation):
            return self._native_pass(observation, deterministic, critic=False)[0]
        return super()._predict(observation, deterministic)

    def _kernel_weights(self) -> tuple[Any, ...]:
        def lin(m: nn.Module) -> tuple[torch.Tensor, torch.Tensor]:
            return m.weight, m.bias

        def layers(net: nn.Sequential) -> tuple[tuple[torch.Tensor, torch.Tensor], ...]:
            return tuple(lin(m) for m in list(net)[::2])

        pi, vf = self.pi_features_extractor.embed, self.vf_features_extractor.embed
        return (_ACTIVATIONS[self.activation_fn], (pi.weight, pi.bias), (vf.weight, vf.bias),
                layers(self.mlp_extractor.policy_net), layers(self.mlp_extractor.value_net),
                lin(self.action_net), lin(self.value_net))  # fmt: skip

    def forward(self, obs: Any, deterministic: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        if self._native_on(obs):
            actions, values, log_prob = self._native_pass(obs, deterministic)
            return actions.reshape((-1, *self.action_space.shape)), values, log_prob
        batch = obs["mask"].shape[0] if isinstance(obs, dict) and "mask" in obs else None
        if self.compiled_batch is None or batch != self.compiled_batch or not self._fusable():
            return super().forward(obs, deterministic)
        pre = preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images)
        local = pre["local"] if self.pi_features_extractor.has_local else None
        shape = (batch, self.action_net.out_features)
        # the draw SB3's Normal.rsample makes (same generator calls, same stream)
        noise = torch.zeros(shape) if deterministic else torch.empty(shape, dtype=self.log_std.dtype).normal_()
        try:
            kernel = compiled_set_actor_critic()
            actions, values, log_prob = kernel(self.log_std, noise, *self._kernel_weights(), pre["neighbors"],
                                               pre["mask"], local)  # fmt: skip
        except Exception as exc:  # inductor's CPU backend needs a C++ compiler; the eager pass does not
            warnings.warn(f"torch.compile failed ({type(exc).__name__}: {exc}); the rollout pass runs eagerly",
                          RuntimeWarning, stacklevel=2)  # fmt: skip
            self.compiled_batch = None
            actions, values, log_prob = set_actor_critic_sample(self.log_std, noise, *self._kernel_weights(),
                                                                pre["neighbors"], pre["mask"], local)  # fmt: skip
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob


class LeanRolloutsMixin:
    """For SB3 algorithms on :class:`swarm_envs.sb3.SB3AgentVecEnv` (``E * N`` sub-envs): rollouts
    under ``torch.inference_mode`` (SB3 uses ``no_grad``; nothing collected is differentiated), and the
    per-step episode-info scan visits only the done sub-envs — the façade's infos are empty on the
    other steps, so SB3's scan of all ``E * N`` infos finds the same episodes. On any other env the
    scan is SB3's. Callbacks that SB3 calls from inside the rollout (``on_rollout_start``,
    ``on_step``, ``on_rollout_end``) run under ``inference_mode`` too: they may evaluate the policy,
    not train a network."""

    def collect_rollouts(self, env: Any, callback: Any, rollout_buffer: Any, n_rollout_steps: int) -> bool:
        with torch.inference_mode():
            if self._lean_loop(env, rollout_buffer):
                return self._collect_lean(env, callback, rollout_buffer, n_rollout_steps)
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)  # type: ignore[misc]

    def _lean_loop(self, env: Any, rollout_buffer: Any) -> bool:
        """SB3's rollout loop is replaced (:meth:`_collect_lean`) on the façade with a Box action space,
        unsquashed actions, no gSDE and SB3's own rollout buffer classes."""
        from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer

        from swarm_envs.sb3 import SB3AgentVecEnv

        return (
            isinstance(getattr(env, "unwrapped", env), SB3AgentVecEnv)
            and isinstance(self.action_space, spaces.Box)  # type: ignore[attr-defined]
            and not self.use_sde  # type: ignore[attr-defined]
            and not self.policy.squash_output  # type: ignore[attr-defined]
            and type(rollout_buffer) in (RolloutBuffer, DictRolloutBuffer)
        )

    def _collect_lean(self, env: Any, callback: Any, rollout_buffer: Any, n_rollout_steps: int) -> bool:
        """SB3's ``OnPolicyAlgorithm.collect_rollouts`` for the façade, step for step (the same policy
        calls, clipping, callback locals, episode infos, buffer contents and GAE), except that
        time-limit bootstraps take one batched value pass over the truncated sub-envs' terminal
        observations (SB3: one pass per sub-env; equal up to float summation order) and the buffer
        rows are written without SB3's intermediate copies. Callbacks see SB3's local names
        (``rollout_buffer``, ``new_obs``, ``rewards``, ``dones``, ``infos``, ``actions``, ...)."""
        from stable_baselines3.common.utils import obs_as_tensor

        self.policy.set_training_mode(False)  # type: ignore[attr-defined]
        n_steps = 0
        rollout_buffer.reset()
        callback.on_rollout_start()
        low, high = self.action_space.low, self.action_space.high  # type: ignore[attr-defined]
        new_obs = dones = None
        while n_steps < n_rollout_steps:
            obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[attr-defined]
            actions, values, log_probs = self.policy(obs_tensor)  # type: ignore[attr-defined]
            actions = actions.cpu().numpy()
            clipped_actions = np.clip(actions, low, high)
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs  # type: ignore[attr-defined]
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            n_steps += 1
            ended = np.flatnonzero(dones)
            if ended.size:
                self._bootstrap_timeouts(rewards, ended, infos)
            self._buffer_add(rollout_buffer, actions, rewards, values, log_probs)
            self._last_obs = new_obs
            self._last_episode_starts = dones
        values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))  # type: ignore[attr-defined]
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _bootstrap_timeouts(self, rewards: np.ndarray, ended: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """``rewards[k] += gamma V(terminal_observation_k)`` for the time-limit ends ``k`` (one value pass)."""
        idx = [int(k) for k in ended if infos[k].get("terminal_observation") is not None
               and infos[k].get("TimeLimit.truncated", False)]  # fmt: skip
        if not idx:
            return
        last = [infos[k]["terminal_observation"] for k in idx]
        stacked = (
            {key: np.stack([o[key] for o in last]) for key in last[0]} if isinstance(last[0], dict) else np.stack(last)
        )
        obs, _ = self.policy.obs_to_tensor(stacked)  # type: ignore[attr-defined]
        terminal = self.policy.predict_values(obs).reshape(-1).cpu().numpy()  # type: ignore[attr-defined]
        rewards[idx] += self.gamma * terminal  # type: ignore[attr-defined]

    def _buffer_add(self, buffer: Any, actions: np.ndarray, rewards: np.ndarray, values: Any, log_probs: Any) -> None:
        """What SB3's ``RolloutBuffer.add`` / ``DictRolloutBuffer.add`` store (``_last_obs``, actions,
        rewards, ``_last_episode_starts``, values, log-probabilities) in one copy per entry."""
        pos = buffer.pos
        if isinstance(self._last_obs, dict):
            for key, rows in buffer.observations.items():
                rows[pos] = self._last_obs[key]
        else:
            buffer.observations[pos] = self._last_obs
        buffer.actions[pos] = actions.reshape((buffer.n_envs, buffer.action_dim))
        buffer.rewards[pos] = rewards
        buffer.episode_starts[pos] = self._last_episode_starts
        buffer.values[pos] = values.reshape(-1).cpu().numpy()
        buffer.log_probs[pos] = log_probs.reshape(buffer.n_envs).cpu().numpy()
        buffer.pos += 1
        if buffer.pos == buffer.buffer_size:
            buffer.full = True

    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        from swarm_envs.sb3 import SB3AgentVecEnv

        env = getattr(self, "env", None)
        if dones is None or not isinstance(getattr(env, "unwrapped", env), SB3AgentVecEnv):
            return super()._update_info_buffer(infos, dones)  # type: ignore[misc]
        for idx in np.flatnonzero(dones):
            info = infos[idx]
            if info.get("episode") is not None:
                self.ep_info_buffer.extend([info["episode"]])  # type: ignore[attr-defined]
            if info.get("is_success") is not None:
                self.ep_success_buffer.append(info["is_success"])  # type: ignore[attr-defined]


class SwarmPPO(LeanRolloutsMixin, PPO):
    """SB3 ``PPO`` with :class:`LeanRolloutsMixin` (same algorithm; ``SwarmPPO.load`` / ``PPO.load`` read its zips)."""


class SwarmTRPO(LeanRolloutsMixin, TRPO):
    """sb3-contrib ``TRPO`` with :class:`LeanRolloutsMixin`."""


def normc_init_(policy: nn.Module, seed: int = 0) -> None:
    """Re-initialise an SB3 ``ActorCriticPolicy`` as the zoo's policies are (OpenAI baselines'
    ``normc``): gain 1 for the embeddings, the hidden layers and the value output, 0.01 for the action
    mean, zero biases. In place, so the optimizer built by SB3 keeps its parameters."""
    g = torch.Generator().manual_seed(int(seed))
    with torch.no_grad():
        for name, module in policy.named_modules():
            if isinstance(module, nn.Linear):
                normc_(module.weight, 0.01 if name == "action_net" else 1.0, g)
                nn.init.zeros_(module.bias)
            elif isinstance(module, SetEmbedding):  # weight stored (in, out)
                module.weight.copy_(normc_(torch.empty(module.features, module.in_features), 1.0, g).t())
                nn.init.zeros_(module.bias)


#: SB3 ``ActorCriticPolicy`` module -> :class:`~algos.policies.SwarmPolicy` module (set trunks)
_SWARM_MODULES = {
    "pi_features_extractor.embed": "actor.embed",
    "pi_features_extractor.embed_evaders": "actor.embed_evaders",
    "mlp_extractor.policy_net.0": "actor.fc",
    "action_net": "actor.out",
    "vf_features_extractor.embed": "critic.embed",
    "vf_features_extractor.embed_evaders": "critic.embed_evaders",
    "mlp_extractor.value_net.0": "critic.fc",
    "value_net": "critic.out",
}


def load_swarm_policy_(sb3_policy: nn.Module, swarm_policy: nn.Module) -> None:
    """Copy the weights of a set-observation :class:`~algos.policies.SwarmPolicy` into the SB3 policy
    of :func:`make_sb3_trpo` (same architecture: both then compute the same action means, log-std
    and values). In place; raises ``ValueError`` when the shapes differ."""
    if getattr(sb3_policy, "share_features_extractor", True):
        raise ValueError("the SB3 policy shares its features extractor; build it with share_features_extractor=False")

    def get(root: nn.Module, path: str) -> nn.Module | None:
        for part in path.split("."):
            root = getattr(root, part, None)
            if root is None:
                return None
        return root

    with torch.no_grad():
        for d_name, s_name in _SWARM_MODULES.items():
            a, b = get(sb3_policy, d_name), get(swarm_policy, s_name)
            if (a is None) != (b is None):
                raise ValueError(f"{d_name} (SB3) and {s_name} (SwarmPolicy) do not both exist")
            if a is None:
                continue
            for (pn, p), (qn, q) in zip(a.named_parameters(), b.named_parameters(), strict=True):
                if pn != qn or p.shape != q.shape:
                    raise ValueError(f"{d_name}.{pn} {tuple(p.shape)} != {s_name}.{qn} {tuple(q.shape)}")
                p.copy_(q)
        sb3_policy.log_std.copy_(swarm_policy.log_std)


def make_sb3_trpo(
    venv: Any,
    horizon: int = 2048,
    seed: int = 0,
    *,
    pooling: str = "mean",
    hidden: int = 64,
    alpha: float = 1.0,
    thesis_init: bool = True,
    **overrides: Any,
):
    """sb3-contrib ``TRPO`` with the thesis's network and settings on an SB3 swarm façade ``venv``.

    A :class:`SwarmTRPO` (TRPO with lean rollouts) with a :class:`SwarmActorCriticPolicy`
    (``MultiInputPolicy`` with the fused rollout pass). Network: :class:`SetEmbeddingExtractor`
    (+ local features), one ``hidden`` ReLU layer, the output — for the actor and, with its *own* extractor
    (``share_features_extractor=False``), for the critic, like the thesis's separate value net; a
    state-independent log-std starting at 0; normc initialisation (``thesis_init``; else SB3's
    orthogonal one). Settings: ``n_steps = horizon`` (one rollout = ``E * horizon`` env steps =
    ``E * horizon * N`` agent transitions, one iteration of ``algos.trpo.TRPO(num_envs=E,
    horizon=horizon)``), ``gamma 0.99``, ``gae_lambda 0.98``, ``target_kl 0.01``, ``cg_max_steps 10``,
    ``cg_damping 0.1``, line search halving (``line_search_shrinking_factor 0.5``) up to 10 times,
    critic: Adam lr 1e-3 (eps 1e-8, baselines' MpiAdam; SB3 would use 1e-5), ``n_critic_updates 5``
    epochs of minibatches of ``batch_size = 64 * E`` (the thesis's 64 per worker, 10 workers averaged).
    ``overrides`` go to ``TRPO(...)`` (e.g. ``verbose``, ``device``, ``sub_sampling_factor``).

    Where sb3-contrib's TRPO differs from the thesis's (the author's ``trpo_mpi``; :mod:`algos.trpo`):

    * **defaults** — sb3-contrib uses ``cg_max_steps 15``, ``line_search_shrinking_factor 0.8``,
      ``gae_lambda 0.95``, ``n_critic_updates 10``, ``batch_size 128``, Adam eps 1e-5 and orthogonal
      init (gain sqrt 2, also on the features extractor); all set to the thesis's values here.
    * **sampling** — SB3's rollout uses *every* agent as a sub-env: all ``N`` agents' transitions go
      into the gradient, the Fisher-vector products, the line search and the critic fit (2.5x the
      thesis's samples at N = 20, so the critic makes 2.5x as many Adam steps per iteration). The
      thesis keeps 8 agents per copy (drawn once per run) and takes the Fisher-vector products on
      every 5th of those samples. sb3-contrib's ``sub_sampling_factor`` (1 here) is something else: it
      thins the whole policy step (gradient, FVP, line search) by a stride, not the agents.
    * **line search** — accepts the first step with ``KL(new || old) < target_kl`` (strict, reverse
      KL) and a strictly better surrogate; the thesis accepts ``KL(old || new) <= 1.5 max_kl`` and a
      non-worse surrogate. Both scale the full step to ``0.5 s^T F s = max_kl``, so sb3's strict bound
      rejects more full steps (each rejection halves the step).
    * **values** — SB3 evaluates the critic at every rollout step and bootstraps a time-limit
      truncation by adding ``gamma V(terminal_observation)`` to the reward, one forward pass per
      truncated sub-env (all ``E * N`` at once here, since a copy's agents end together); the thesis
      computes the values after the rollout in large batches, the same bootstrap in GAE.
    * **critic minibatches** — SB3 keeps the partial last minibatch, the thesis drops it.
    * **action clipping** — SB3 clips sampled actions to the action box before stepping (the
      env clips them too, so the dynamics are the same); it stores the unclipped ones.
    """
    n_copies = int(venv.task.num_envs) if hasattr(venv, "task") else 1
    policy_kwargs = dict(
        features_extractor_class=SetEmbeddingExtractor,
        features_extractor_kwargs=dict(features=hidden, pooling=pooling, alpha=alpha),
        share_features_extractor=False,
        net_arch=dict(pi=[hidden], vf=[hidden]),
        activation_fn=nn.ReLU,
        log_std_init=0.0,
        ortho_init=not thesis_init,
        optimizer_kwargs=dict(eps=1e-8),
    )
    settings: dict[str, Any] = dict(
        learning_rate=1e-3,
        n_steps=int(horizon),
        batch_size=64 * n_copies,
        gamma=0.99,
        gae_lambda=0.98,
        target_kl=0.01,
        cg_max_steps=10,
        cg_damping=0.1,
        line_search_shrinking_factor=0.5,
        line_search_max_iter=10,
        n_critic_updates=5,
        normalize_advantage=True,
        sub_sampling_factor=1,
        seed=int(seed),
        device="cpu",
        verbose=0,
    )
    policy_kwargs.update(overrides.pop("policy_kwargs", {}) or {})
    settings.update(overrides)
    model = SwarmTRPO(SwarmActorCriticPolicy, venv, policy_kwargs=policy_kwargs, **settings)
    if thesis_init:
        normc_init_(model.policy, seed)
    return model


__all__ = [
    "LeanRolloutsMixin",
    "SetEmbeddingExtractor",
    "SwarmActorCriticPolicy",
    "SwarmPPO",
    "SwarmTRPO",
    "compiled_set_actor_critic",
    "fused_set_features",
    "load_swarm_policy_",
    "make_sb3_trpo",
    "normc_init_",
    "set_actor_critic",
    "set_actor_critic_sample",
]
