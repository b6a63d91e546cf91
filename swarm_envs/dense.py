"""Dense float32 pair features for evaluation: every pair ``(i, j)`` of a batch at once (torch).

The core's observation path (:mod:`swarm_envs.neighbors`, :mod:`swarm_envs.observations`) builds
an edge list in float64 and scatters it into padded ``set`` rows ``(E, N, K, F)``; that is the
training and golden path and stays as it is. A pooling policy (mean or max) does not need the
padding: it only needs, for every agent ``i``, the rows of its neighbours and which ones count.
:func:`pair_features` computes them *densely* from the state — row ``j`` of agent ``i`` is the pair
``(i, j)`` for every ``j`` (``K = N``), with a mask that drops ``j = i``, inactive agents and, for a
Delta-disk graph, pairs beyond ``comm_radius`` — as one torch expression that ``torch.compile``
turns into a single loop over the pairs (no edge list, no scatter, no gathers).

Precision (the *float32 evaluation path*): displacements (no cancellation in float32), the graph
test (so the graph is the core's graph, bit for bit) and the distance metric are float64 with the
core's expressions; the displacement rounded to float32 and everything from it (distance, unit
direction, bearing / orientation products) and the relative velocities are float32.
The core rounds its finished float64 features to float32 instead, so the two agree to about
``1e-6`` per feature (``tests/test_swarm_dense.py``), not bitwise. The row order differs too
(agent index, own row masked, instead of the neighbours packed first), which pooling ignores.

Supported (:func:`unsupported` says why not): the ``set`` observation model; pair features
``d``, ``cos/sin_bearing``, ``cos/sin_rel_orient``, ``rel_vel_x/y``; local features that do not
read the neighbourhood (walls, own velocity); the global graph or a ``comm_radius`` without
``max_neighbors``; no evader set. Torch is needed (the ``torch`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from swarm_envs.observations import columns_of
from swarm_envs.world import V_MAX, world_velocity

#: pair features this module computes (the core's names)
PAIR_FEATURES = ("d", "cos_bearing", "sin_bearing", "cos_rel_orient", "sin_rel_orient", "rel_vel_x", "rel_vel_y")
#: local features computed without the neighbourhood (the core's own columns are used for them)
LOCAL_FEATURES = ("d_wall", "cos_wall", "sin_wall", "v", "omega")


@dataclass(frozen=True)
class DenseSpec:
    """The constants of a task's dense pair features (hashable: one compiled kernel per spec)."""

    names: tuple[str, ...]
    d_norm: float
    size: float
    torus: bool
    radius: float | None


def unsupported(task: Any) -> str | None:
    """Why the dense path cannot stand in for ``task``'s observations (None: it can)."""
    if task.obs_model.model != "set":
        return f"obs_model is {task.obs_model.model!r}, not 'set'"
    if task.obs_model.evaders is not None:
        return "the observation has an evader set"
    if task.max_neighbors is not None and task.max_neighbors < task.n_agents - 1:
        return f"max_neighbors={task.max_neighbors} caps the neighbour set"
    bad = [n for n in task.pair_block().names if n not in PAIR_FEATURES]
    if bad:
        return f"pair features {bad} have no dense form"
    bad = [n for n in task.local_block().names if n not in LOCAL_FEATURES]
    if bad:
        return f"local features {bad} read the neighbourhood"
    return None


def spec_of(task: Any) -> DenseSpec:
    """The :class:`DenseSpec` of a task; ``ValueError`` naming the reason when it is unsupported."""
    why = unsupported(task)
    if why is not None:
        raise ValueError(f"{type(task).__name__}: no dense observation path: {why}")
    return DenseSpec(tuple(task.pair_block().names), float(task.d_norm), float(task.geom.size),
                     bool(task.geom.torus), task.comm_radius)  # fmt: skip


def state_tensors(task: Any, rows: slice = slice(None)) -> tuple[torch.Tensor, ...]:
    """Inputs of :func:`pair_features` for the env copies ``rows``: ``x, y`` (float64), ``cos, sin``
    of the headings (float64), world velocity ``vx, vy`` (float32) and ``alive`` (float32), each ``(E, N)``."""
    pos, theta = task.pos[rows], task.theta[rows]
    wv = world_velocity(theta, task.vel[rows]).astype(np.float32)
    parts = (pos[..., 0], pos[..., 1], np.cos(theta), np.sin(theta))
    return (*(torch.from_numpy(np.ascontiguousarray(p)) for p in parts),
            torch.from_numpy(np.ascontiguousarray(wv[..., 0])), torch.from_numpy(np.ascontiguousarray(wv[..., 1])),
            torch.from_numpy(task.alive[rows].astype(np.float32)))  # fmt: skip


def local_features(task: Any, rows: slice = slice(None)) -> torch.Tensor:
    """The ``set`` observation's ``local`` entry ``(E, N, L)`` float32 for the copies ``rows`` (the
    core's own columns and clipping; zero rows for inactive agents as in the core)."""
    E, N = task.num_envs, task.n_agents
    cols = columns_of(task._local, None)
    local = np.stack(cols, axis=-1) if cols else np.zeros((E, N, 0))
    local = task.obs_model.local.clip(local[rows].astype(np.float32))
    local[~task.alive[rows]] = 0.0
    return torch.from_numpy(np.ascontiguousarray(local))


def pair_features(
    spec: DenseSpec,
    x: torch.Tensor,
    y: torch.Tensor,
    cos: torch.Tensor,
    sin: torch.Tensor,
    vx: torch.Tensor,
    vy: torch.Tensor,
    alive: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Dense pair rows ``(E, N, N, F)`` float32, their mask ``(E, N, N)`` float32 (1 = a neighbour)
    and the sum of the distances to every other active agent ``(E, N)`` float64 (for the
    mean-distance metric; the graph does not restrict it). Inputs from :func:`state_tensors`."""
    dx = x[:, None, :] - x[:, :, None]  # [e, i, j]: p_j - p_i, as the core's dense path
    dy = y[:, None, :] - y[:, :, None]
    if spec.torus:
        dx = dx - spec.size * torch.round(dx / spec.size)
        dy = dy - spec.size * torch.round(dy / spec.size)
    d2 = dx * dx + dy * dy
    dist = torch.sqrt(d2)
    dx32, dy32 = dx.float(), dy.float()
    dist32 = torch.sqrt(dx32 * dx32 + dy32 * dy32)
    inv = 1.0 / torch.clamp_min(dist32, torch.finfo(torch.float32).tiny)
    ux, uy = dx32 * inv, dy32 * inv
    n = x.shape[1]
    idx = torch.arange(n)
    pair = alive[:, :, None] * alive[:, None, :] * (idx[:, None] != idx[None, :]).float()
    mask = pair if spec.radius is None else pair * (d2 <= spec.radius * spec.radius).float()
    ci, si = cos[:, :, None].float(), sin[:, :, None].float()
    cj, sj = cos[:, None, :].float(), sin[:, None, :].float()
    cols = {
        "d": dist32 / spec.d_norm,
        "cos_bearing": ux * ci + uy * si,
        "sin_bearing": uy * ci - ux * si,
        "cos_rel_orient": -(ux * cj + uy * sj),
        "sin_rel_orient": ux * sj - uy * cj,
        "rel_vel_x": (vx[:, :, None] - vx[:, None, :]) / (2.0 * V_MAX),
        "rel_vel_y": (vy[:, :, None] - vy[:, None, :]) / (2.0 * V_MAX),
    }
    rows = torch.stack([cols[name] for name in spec.names], dim=-1)
    dist_sum = (dist * pair.double()).sum(dim=-1)
    return rows, mask, dist_sum
