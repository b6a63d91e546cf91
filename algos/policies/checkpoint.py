"""Self-describing policy checkpoints: weights + policy kind + task + observation settings.

A checkpoint is a ``torch.save`` file (read back with ``weights_only=True``, so loading never runs
code) holding ``format``, ``version``, the policy's :meth:`~algos.policies.SwarmPolicy.config`, its
``state_dict``, the task id and keyword arguments it was trained on, and the observation settings
(:func:`observation_settings`). :func:`load_checkpoint` returns a :class:`LoadedPolicy` whose
``act(obs, deterministic=True)`` takes batched observations ``(E, N, ...)`` at any swarm size;
``check_task(task)`` raises when a task's observations are not the ones the policy was trained on.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from algos.policies import policy_class
from algos.policies.networks import SwarmPolicy

FORMAT = "pszoo-swarm-policy"
VERSION = 1


class CheckpointError(ValueError):
    """A file that is not a readable policy checkpoint, or one that does not fit the task."""


def observation_settings(task: Any) -> dict[str, Any]:
    """What a swarm task's observations mean: task class, observation model, feature set and the
    names of the pair / evader / local features (a policy reads exactly these)."""
    om = task.obs_model
    return {
        "task_class": f"{type(task).__module__}.{type(task).__qualname__}",
        "obs_model": om.model,
        "feature_set": task.feature_set,
        "pair": list(om.pair.names),
        "evaders": list(om.evaders.names) if om.evaders is not None else None,
        "local": list(om.local.names),
    }


def save_checkpoint(path: str | Path, policy: SwarmPolicy, **meta: Any) -> Path:
    """Write ``policy`` and ``meta`` (task id/kwargs, obs settings, algo, ...) atomically to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "policy": policy.config(),
        "state_dict": {k: v.detach().clone() for k, v in policy.state_dict().items()},
        "meta": _plain(meta),
    }
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
    """A trained swarm policy read from a checkpoint."""

    def __init__(self, policy: SwarmPolicy, meta: Mapping[str, Any], path: Path) -> None:
        self.policy, self.meta, self.path = policy, dict(meta), path

    @property
    def kind(self) -> str:
        return self.policy.kind

    @property
    def task_id(self) -> str | None:
        return self.meta.get("task_id")

    def check_task(self, task: Any) -> None:
        """Raise :class:`CheckpointError` unless ``task`` produces the observations this policy reads."""
        want = self.meta.get("obs_settings")
        got = observation_settings(task)
        if want is None:
            return
        diff = [k for k in want if want[k] != got.get(k)]
        if diff:
            details = "; ".join(f"{k}: trained {want[k]!r}, got {got.get(k)!r}" for k in diff)
            raise CheckpointError(
                f"checkpoint {self.path} (trained on {self.task_id!r}) does not fit this task's observations: {details}"
            )

    def act(self, obs: Any, deterministic: bool = True, generator: torch.Generator | None = None) -> np.ndarray:
        """Actions ``(E, N, A)`` for observations ``(E, N, ...)`` (any ``N``)."""
        try:
            return self.policy.act(obs, deterministic=deterministic, generator=generator)
        except ValueError as exc:
            raise CheckpointError(f"checkpoint {self.path} (trained on {self.task_id!r}): {exc}") from None


def load_checkpoint(path: str | Path, task: Any = None) -> LoadedPolicy:
    """Read a checkpoint; with ``task`` (a swarm task or batched env) also check it fits."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {exc}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a {FORMAT} checkpoint (format {payload.get('format')!r})"
                              if isinstance(payload, dict) else f"{path} is not a {FORMAT} checkpoint")
    if payload.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {payload.get('version')!r}, expected {VERSION}")
    try:
        policy = policy_class(payload["policy"]["kind"]).from_config(payload["policy"])
        policy.load_state_dict(payload["state_dict"])
    except Exception as exc:
        raise CheckpointError(f"checkpoint {path} is corrupt: cannot rebuild the policy ({exc})") from None
    policy.eval()
    loaded = LoadedPolicy(policy, payload.get("meta", {}), path)
    if task is not None:
        loaded.check_task(getattr(task, "task", task))
    return loaded
