"""Self-describing policy checkpoints: weights + policy kind + task + observation settings.

A checkpoint is a ``torch.save`` file (read back with ``weights_only=True``, so loading never runs
code) holding ``format``, ``version``, the policy's :meth:`~algos.policies.SwarmPolicy.config`, its
``state_dict``, the task id and keyword arguments it was trained on, and the observation settings
(:func:`observation_settings`). :func:`load_checkpoint` returns a :class:`LoadedPolicy` whose
``act(obs, deterministic=True)`` takes batched observations ``(E, N, ...)`` at any swarm size;
``check_task(env_or_task)`` raises when the task is not the one the policy was trained on: another
task id (when both are known), other dynamics (the motion model its actions drive) or other
observations.

Loading refuses, with a :class:`CheckpointError` naming the file and what was expected: a missing,
empty, truncated or corrupt file, a file of another format or version, an unknown policy kind (no
fallback to another network class), weights that do not fit the stored network and non-finite
(NaN/inf) weights, naming the tensor.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from algos.common.state_file import atomic_torch_save, read_weights
from algos.common.threads import check_threads, torch_threads
from algos.policies import POLICY_KINDS, policy_class
from algos.policies.networks import SwarmPolicy

FORMAT = "pszoo-swarm-policy"
VERSION = 1


class CheckpointError(ValueError):
    """A file that is not a readable policy checkpoint, or one that does not fit the task."""


def observation_settings(task: Any) -> dict[str, Any]:
    """What a swarm task's observations and actions mean: task class, dynamics (the motion model the
    actions drive, e.g. ``single``/``double`` integrator unicycles), observation model, feature set
    and the names of the pair / evader / local features (a policy reads exactly these)."""
    om = task.obs_model
    return {
        "task_class": f"{type(task).__module__}.{type(task).__qualname__}",
        "dynamics": task.motion.name,
        "obs_model": om.model,
        "feature_set": task.feature_set,
        "pair": list(om.pair.names),
        "evaders": list(om.evaders.names) if om.evaders is not None else None,
        "local": list(om.local.names),
    }


def save_checkpoint(path: str | Path, policy: SwarmPolicy, **meta: Any) -> Path:
    """Write ``policy`` and ``meta`` (task id/kwargs, obs settings, algo, ...) atomically to ``path``."""
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "policy": policy.config(),
        "state_dict": {k: v.detach().clone() for k, v in policy.state_dict().items()},
        "meta": _plain(meta),
    }
    return atomic_torch_save(payload, path)


def _plain(x: Any) -> Any:
    """Plain Python containers/scalars only (what ``weights_only`` loading accepts)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    return repr(x)


class LoadedPolicy:
    """A trained swarm policy read from a checkpoint.

    :meth:`act` runs with ``threads`` torch threads (default 1) and restores the process's count
    after each call (``torch.set_num_threads`` is process-wide): a small policy's forward pass is
    fastest on one thread, and torch's default of one thread per core costs tens of milliseconds
    per call on a loaded machine. ``threads=None`` leaves torch's setting alone."""

    def __init__(self, policy: SwarmPolicy, meta: Mapping[str, Any], path: Path, threads: int | None = 1) -> None:
        self.policy, self.meta, self.path = policy, dict(meta), path
        self.threads = check_threads("threads", threads)

    @property
    def kind(self) -> str:
        return self.policy.kind

    @property
    def task_id(self) -> str | None:
        return self.meta.get("task_id")

    def check_task(self, task: Any) -> None:
        """Raise :class:`CheckpointError` unless ``task`` (a swarm task, or a batched env made by
        ``registry.make_vec``, whose task id is then compared too) is the task this policy was trained
        on: the same task id (when both are known), dynamics and observations."""
        task_id = getattr(task, "task_id", None)
        task = getattr(task, "task", task)
        want = dict(self.meta.get("obs_settings") or {})
        got = observation_settings(task)
        if "dynamics" not in want and "dynamics" in (self.meta.get("task_kwargs") or {}):
            want["dynamics"] = self.meta["task_kwargs"]["dynamics"]  # checkpoints written before it was stored
        keys = [k for k in want if want[k] != got.get(k)]
        diff = [f"{k}: trained {want[k]!r}, got {got.get(k)!r}" for k in keys]
        if task_id is not None and self.task_id is not None and task_id != self.task_id:
            diff.insert(0, f"task id: trained {self.task_id!r}, got {task_id!r}")
        if diff:
            what = "this task's observations" if len(diff) == len(keys) and "dynamics" not in keys else "this task"
            raise CheckpointError(
                f"checkpoint {self.path} (trained on {self.task_id!r}) does not fit {what}: {'; '.join(diff)}"
            )

    def act(self, obs: Any, deterministic: bool = True, generator: torch.Generator | None = None) -> np.ndarray:
        """Actions ``(E, N, A)`` for observations ``(E, N, ...)`` (any ``N``), on :attr:`threads` threads."""
        try:
            with torch_threads(self.threads):
                return self.policy.act(obs, deterministic=deterministic, generator=generator)
        except ValueError as exc:
            raise CheckpointError(f"checkpoint {self.path} (trained on {self.task_id!r}): {exc}") from None


def load_checkpoint(path: str | Path, task: Any = None, threads: int | None = 1) -> LoadedPolicy:
    """Read a checkpoint; with ``task`` (a swarm task or batched env) also check it fits. ``threads``:
    torch threads of :meth:`LoadedPolicy.act` (None: torch's process-wide setting)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    payload = _read(path)
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a {FORMAT} checkpoint (format {payload.get('format')!r})"
                              if isinstance(payload, dict) else f"{path} is not a {FORMAT} checkpoint")
    if payload.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {payload.get('version')!r}, expected {VERSION}")
    cfg, state = payload.get("policy"), payload.get("state_dict")
    kind = cfg.get("kind") if isinstance(cfg, Mapping) else None
    if kind not in POLICY_KINDS:
        raise CheckpointError(
            f"checkpoint {path} has unknown policy kind {kind!r}; expected one of {sorted(POLICY_KINDS)}"
        )
    if cfg.get("pooling") != POLICY_KINDS[kind][0]:
        raise CheckpointError(
            f"checkpoint {path} is corrupt: policy kind {kind!r} pools with {POLICY_KINDS[kind][0]!r}, "
            f"the file says {cfg.get('pooling')!r}"
        )
    if not isinstance(state, Mapping) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"checkpoint {path} is corrupt: 'state_dict' must map names to tensors")
    check_finite_weights(state, path)
    try:
        policy = policy_class(kind).from_config(cfg)
        policy.load_state_dict(state)
    except Exception as exc:
        raise CheckpointError(f"checkpoint {path} is corrupt: cannot rebuild the policy ({exc})") from None
    policy.eval()
    loaded = LoadedPolicy(policy, payload.get("meta", {}), path, threads=threads)
    if task is not None:
        loaded.check_task(task)
    return loaded


def check_finite_weights(state: dict[str, Any], path: Any) -> None:
    """Raise :class:`CheckpointError` naming the first floating-point tensor of ``state`` with NaN/inf values."""
    for name, t in state.items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            n_bad = int((~torch.isfinite(t)).sum())
            raise CheckpointError(
                f"checkpoint {path}: tensor {name!r} has {n_bad} non-finite (NaN/inf) value(s) of {t.numel()}; "
                "expected finite weights (a diverged run?)"
            )


def _read(path: Path) -> Any:
    """``torch.load`` (weights only) of ``path``; a truncated or corrupt file raises :class:`CheckpointError`."""
    return read_weights(path, CheckpointError, f"written by save_checkpoint (format {FORMAT!r}, version {VERSION})")
