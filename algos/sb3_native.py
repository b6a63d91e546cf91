"""Native rollout pass of :class:`~algos.sb3.SwarmActorCriticPolicy` (``compile="native"``).

:class:`NativeActorCritic` runs the policy's no-gradient forward pass — both mean embeddings (layer,
ReLU, masked mean over the valid neighbour rows), both MLPs (ReLU or Tanh), the action and value
outputs and the diagonal-Gaussian draw ``mean + exp(log_std) noise`` with its log-probability — in
one hand-written C++ kernel (``algos/native/set_actor_critic.cpp``, built once per host by
:mod:`algos.native`), for any batch size. The noise is drawn by the caller exactly as SB3's
``Normal.rsample`` draws it (``torch.empty(B, A).normal_()`` from torch's default generator), so
actions equal the eager path's up to float32 summation order (~1e-6). The kernel reads the weights
from the policy's modules at every call (it packs them itself: ~40 kB per call), so it always uses
the current weights — after a PPO / TRPO update, ``load_state_dict``, or sb3-contrib TRPO's
``param.data = ...`` alike. Needs a C++ compiler (:class:`~algos.native.NativeBuildError` otherwise).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
import torch

from algos import native

_i64, _ptr = ctypes.c_int64, ctypes.c_void_p
_ARGTYPES = [_i64] * 5 + [_ptr] * 5 + [ctypes.c_int32] + [_ptr] * 5
_ERRORS = {1: "bad sizes or a missing input", 2: "bad activation code"}
ACTIVATION_CODES = {"relu": 0, "tanh": 1}


def kernel() -> Any:
    """The compiled ``set_actor_critic`` function (built on first use; :class:`~algos.native.NativeBuildError`)."""
    fn = native.load("set_actor_critic").set_actor_critic
    fn.argtypes, fn.restype = _ARGTYPES, ctypes.c_int
    return fn


def _addr(a: np.ndarray) -> int:
    """The address of a C-contiguous array's data (``from_buffer`` is several times cheaper than
    ``a.ctypes.data`` for writable arrays; read-only ones take the latter)."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError, BufferError):
        return a.ctypes.data


_F32 = torch.float32


def _f32(t: torch.Tensor) -> torch.Tensor:
    """``t`` as a C-contiguous float32 CPU tensor (no copy when it already is one)."""
    if t.dtype is _F32 and t.is_cpu and t.is_contiguous():
        return t
    return t.detach().to("cpu", _F32).contiguous()


class NativeActorCritic:
    """The native forward pass of one :class:`~algos.sb3.SwarmActorCriticPolicy` (the architecture
    :meth:`~algos.sb3.SwarmActorCriticPolicy.kernel_unsupported` accepts, float32 parameters)."""

    def __init__(self, policy: Any) -> None:
        why = policy.kernel_unsupported()
        if why is None and any(p.dtype != torch.float32 for p in policy.parameters()):
            why = "its parameters are not float32"
        if why is not None:
            raise ValueError(f"no native rollout pass for this policy: {why}")
        self.policy = policy
        activation, pi_embed, vf_embed, pi_layers, vf_layers, action, value = policy._kernel_weights()
        self.activation = ACTIVATION_CODES[activation]
        self.in_features = int(pi_embed[0].shape[0])
        self.action_dim = int(action[0].shape[0])
        widths = [int(w.shape[0]) for w, _ in (*pi_layers, *vf_layers)]
        dims = [len(pi_layers), len(vf_layers), int(pi_embed[0].shape[1]), int(vf_embed[0].shape[1]), *widths]
        self._dims = np.asarray(dims, np.int64)
        self._dims_ptr = self._dims.ctypes.data
        self._fn = kernel()
        self._slots = self._param_slots()
        missing = [f"{type(m).__name__}.{name}" for m, name in self._slots if m._parameters.get(name) is None]
        if missing:
            raise ValueError(f"no native rollout pass for this policy: no parameter {missing[0]} (layers need biases)")
        self._ptrs = _ptr * len(self._slots)

    def __getstate__(self) -> dict[str, Any]:  # pickled with the policy: without the ctypes objects
        return {k: v for k, v in self.__dict__.items() if k not in ("_fn", "_ptrs", "_dims_ptr")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._fn, self._ptrs, self._dims_ptr = kernel(), _ptr * len(self._slots), self._dims.ctypes.data

    def _param_slots(self) -> list[tuple[torch.nn.Module, str]]:
        """``(module, "weight" / "bias")`` of every weight the kernel reads, in its order."""
        p = self.policy
        mods = [p.pi_features_extractor.embed, p.vf_features_extractor.embed,
                *list(p.mlp_extractor.policy_net)[::2], *list(p.mlp_extractor.value_net)[::2], p.action_net,
                p.value_net]  # fmt: skip
        return [(m, name) for m in mods for name in ("weight", "bias")]

    def _params(self) -> list[torch.Tensor]:
        """The weights in the kernel's order, read from the modules now (the current tensors: an
        optimizer's in-place step, ``load_state_dict``, ``param.data = ...`` or a new Parameter alike)."""
        return [_f32(m._parameters[name]) for m, name in self._slots]

    def __call__(
        self, obs: dict[str, torch.Tensor], noise: torch.Tensor | None = None, *, actor: bool = True,
        critic: bool = True,
    ) -> tuple[torch.Tensor | None, torch.Tensor | None, torch.Tensor | None]:  # fmt: skip
        """``(actions (B, A), values (B, 1), log_prob (B))`` of preprocessed observations ``obs``
        (``neighbors (B, K, F)``, ``mask (B, K)``, ``local (B, L)`` when the policy reads it): actions
        ``mean + exp(log_std) noise`` (``noise (B, A)``; None: the mean) and their log-probabilities;
        ``None`` for the parts not asked for (``actor`` / ``critic``). No autograd."""
        rows, mask = _f32(obs["neighbors"]), _f32(obs["mask"])
        if rows.ndim != 3 or rows.shape[-1] != self.in_features or mask.shape != rows.shape[:2]:
            raise ValueError(f"neighbour rows (B, K, {self.in_features}) and mask (B, K) expected, got "
                             f"{tuple(rows.shape)} and {tuple(mask.shape)}")  # fmt: skip
        B, K, F = rows.shape
        A = self.action_dim
        local = _f32(obs["local"]) if self.policy.pi_features_extractor.has_local else None
        L = 0 if local is None else int(local.shape[-1])
        if local is not None and local.shape != (B, L):
            raise ValueError(f"local features (B, L) with B = {B} expected, got {tuple(local.shape)}")
        if noise is not None:
            noise = _f32(noise)
            if noise.shape != (B, A):
                raise ValueError(f"noise of shape {(B, A)} expected, got {tuple(noise.shape)}")
        params = self._params()
        log_std = _f32(self.policy.log_std)
        out = torch.empty(B * (A + 2))  # one allocation: actions (B, A), log_prob (B), values (B, 1)
        base = out.data_ptr()
        actions = out[: B * A].view(B, A) if actor else None
        log_prob = out[B * A : B * (A + 1)] if actor else None
        values = out[B * (A + 1) :].view(B, 1) if critic else None
        ptrs = self._ptrs(*[p.data_ptr() for p in params])
        rc = self._fn(B, K, F, L, A, rows.data_ptr(), mask.data_ptr(), None if local is None else local.data_ptr(),
                      self._dims_ptr, ptrs, self.activation, log_std.data_ptr(),
                      None if noise is None else noise.data_ptr(), base if actor else None,
                      base + 4 * B * (A + 1) if critic else None, base + 4 * B * A if actor else None)  # fmt: skip
        if rc != 0:
            raise RuntimeError(f"set_actor_critic kernel: {_ERRORS.get(rc, f'error {rc}')}")
        return actions, values, log_prob


_NORM_ARGTYPES = [_i64, _i64, _ptr, ctypes.c_int32, _ptr, _ptr, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                  _ptr, _ptr, _ptr, _ptr]  # fmt: skip
_UPDATE_ARGTYPES = [_i64, _i64, _ptr, _ptr, _ptr, ctypes.c_double, _ptr, _ptr]


class NativeRunningNorm:
    """VecNormalize's running observation statistics and normalisation in the C++ kernel
    ``algos/native/running_norm.cpp`` (one pass for the batch moments, one for the normalisation, per
    key). Statistics: the batch mean and variance from float64 sums (shifted by the running mean)
    combined by SB3's ``RunningMeanStd.update_from_moments`` formula; observations normalised in
    float32 as :class:`~algos.sb3_learners.SwarmVecNormalize` does (bit for bit)."""

    def __init__(self) -> None:
        lib = native.load("running_norm")
        self._norm, self._update = lib.running_normalize, lib.running_update_f64
        self._norm.argtypes, self._norm.restype = _NORM_ARGTYPES, ctypes.c_int
        self._update.argtypes, self._update.restype = _UPDATE_ARGTYPES, ctypes.c_int

    @staticmethod
    def _stats(rms: Any, x: np.ndarray) -> tuple[int, int, np.ndarray, np.ndarray]:
        mean, var = np.asarray(rms.mean, np.float64, order="C"), np.asarray(rms.var, np.float64, order="C")
        D = int(mean.size)
        tail = x.shape[x.ndim - mean.ndim:] if mean.ndim else ()
        if mean.ndim > x.ndim or tail != mean.shape:
            raise ValueError(f"observations of shape {x.shape} do not end with the statistics' shape {mean.shape}")
        return int(x.size // max(D, 1)), D, mean, var

    def normalize(self, x: np.ndarray, rms: Any, epsilon: float, clip: float, keep: np.ndarray | None = None,
                  update: bool = False) -> np.ndarray:  # fmt: skip
        """``clip((x - mean) / sqrt(var + epsilon))`` (float32 ``x``; ``keep``: a ``(D,)`` uint8 mask of
        the columns copied unchanged), after updating ``rms`` with the batch when ``update``."""
        x = np.ascontiguousarray(x, np.float32)
        n, D, mean, var = self._stats(rms, x)
        out = np.empty(x.shape, np.float32)
        update = bool(update and n)
        stats = np.empty((2, *mean.shape))  # the new mean and variance (written when update)
        kp = None if keep is None else _addr(keep)
        rc = self._norm(n, D, _addr(x), int(update), _addr(mean), _addr(var), float(rms.count), float(epsilon),
                        float(clip), kp, _addr(stats), _addr(stats) + 8 * D, _addr(out))  # fmt: skip
        if rc != 0:
            raise RuntimeError(f"running_normalize kernel: bad sizes (n={n}, D={D})")
        if update:
            rms.mean, rms.var, rms.count = stats[0], stats[1], n + rms.count
        return out

    def update(self, rms: Any, x: np.ndarray) -> None:
        """``rms.update(x)`` for a float64 batch ``x`` (rows: the leading axis)."""
        x = np.ascontiguousarray(x, np.float64)
        n, D, mean, var = self._stats(rms, x)
        if not n:
            return
        stats = np.empty((2, *mean.shape))
        rc = self._update(n, D, _addr(x), _addr(mean), _addr(var), float(rms.count), _addr(stats),
                          _addr(stats) + 8 * D)  # fmt: skip
        if rc != 0:
            raise RuntimeError(f"running_update_f64 kernel: bad sizes (n={n}, D={D})")
        rms.mean, rms.var, rms.count = stats[0], stats[1], n + rms.count


__all__ = ["ACTIVATION_CODES", "NativeActorCritic", "NativeRunningNorm", "kernel"]
