"""Parameter-shared Gaussian swarm policies (thesis Fig. 4.1, App. A.6) with a separate value net.

Every agent's observation goes through the same network; a batch is any number of agents (``B``)
of any number of env copies. Two trunks, each used twice (the actor and, as a separate copy with
its own weights, the critic — as in the thesis author's original code):

* :class:`EmbeddingTrunk` (Fig. 4.1a): a :class:`~algos.policies.pooling.SetEmbedding` of the
  neighbour set (and a second one of the evader set for ``*_2x``), concatenated with the agent's
  local features, one ReLU layer, then the output layer.
* :class:`FlatTrunk` (Fig. 4.1b/c, App. A.6.4): the flat observation without its local features
  through one *linear* layer, concatenated with the local features, one ReLU layer, the output.

Initialisation as in the original (OpenAI baselines' ``normc``): gain 1 for hidden layers and the
value output, 0.01 for the action mean; zero biases; a state-independent log-std starting at 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from algos.policies.pooling import SetEmbedding, fused_pool, linear


@dataclass(frozen=True)
class ObsLayout:
    """What a policy reads: a ``set`` dict (``neighbors``, ``mask``, [``evaders``, ``evader_mask``],
    [``local``]) or a ``flat`` vector whose last ``local`` entries are the local features."""

    kind: str  # "set" | "flat"
    local: int
    pair_features: int = 0
    evader_features: int = 0  # 0: no evader set
    flat_dim: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _as_tensor(x: Any) -> torch.Tensor:
    t = torch.as_tensor(np.asarray(x), dtype=torch.float32)
    return t


def obs_to_torch(obs: Any, layout: ObsLayout) -> tuple[dict[str, torch.Tensor] | torch.Tensor, tuple[int, ...]]:
    """Observations with any leading shape (e.g. ``(E, N)``) -> flat batch tensors and that shape.

    Raises ``ValueError`` naming the key or size that does not match ``layout``.
    """
    if layout.kind == "set":
        if not isinstance(obs, Mapping):
            raise ValueError(f"this policy reads 'set' observations (a dict), got {type(obs).__name__}")
        for key in ("neighbors", "mask"):
            if key not in obs:
                raise ValueError(f"set observation lacks {key!r} (keys: {sorted(obs)})")
        nbr = _as_tensor(obs["neighbors"])
        if nbr.ndim < 3 or nbr.shape[-1] != layout.pair_features:
            raise ValueError(
                f"obs['neighbors'] must have shape (..., K, {layout.pair_features}), got {tuple(nbr.shape)}"
            )
        lead = tuple(nbr.shape[:-2])
        out = {
            "neighbors": nbr.reshape(-1, *nbr.shape[-2:]),
            "mask": _as_tensor(obs["mask"]).reshape(-1, nbr.shape[-2]),
        }
        if layout.evader_features:
            if "evaders" not in obs or "evader_mask" not in obs:
                raise ValueError(f"this policy needs an evader set; observation keys: {sorted(obs)}")
            ev = _as_tensor(obs["evaders"])
            if ev.shape[-1] != layout.evader_features:
                raise ValueError(f"obs['evaders'] must have {layout.evader_features} features, got {tuple(ev.shape)}")
            out["evaders"] = ev.reshape(-1, *ev.shape[-2:])
            out["evader_mask"] = _as_tensor(obs["evader_mask"]).reshape(-1, ev.shape[-2])
        if layout.local:
            if "local" not in obs:
                raise ValueError(f"this policy needs {layout.local} local features; observation keys: {sorted(obs)}")
            loc = _as_tensor(obs["local"])
            if loc.shape[-1] != layout.local:
                raise ValueError(f"obs['local'] must have {layout.local} features, got {tuple(loc.shape)}")
            out["local"] = loc.reshape(-1, layout.local)
        return out, lead
    if isinstance(obs, Mapping):
        raise ValueError("this policy reads flat observations (an array), got a dict (a 'set' observation)")
    x = _as_tensor(obs)
    if x.ndim < 1 or x.shape[-1] != layout.flat_dim:
        raise ValueError(
            f"flat observation must have {layout.flat_dim} features, got shape {tuple(x.shape)}"
            " (a 'concat' observation's size depends on the swarm size)"
        )
    return x.reshape(-1, layout.flat_dim), tuple(x.shape[:-1])


def select(obs: dict[str, torch.Tensor] | torch.Tensor, index: Any) -> dict[str, torch.Tensor] | torch.Tensor:
    """Rows ``index`` of a flat batch (dict or tensor)."""
    if isinstance(obs, dict):
        return {k: v[index] for k, v in obs.items()}
    return obs[index]


class EmbeddingTrunk(nn.Module):
    """Set embedding(s) + local features -> ReLU layer -> output (Fig. 4.1a)."""

    def __init__(
        self,
        layout: ObsLayout,
        out_dim: int,
        out_gain: float,
        hidden: int,
        pooling: str,
        alpha: float,
        generator: torch.Generator,
        first_order: bool = False,
    ) -> None:
        super().__init__()
        self.embed = SetEmbedding(layout.pair_features, hidden, pooling, alpha, generator, first_order)
        self.embed_evaders = (
            SetEmbedding(layout.evader_features, hidden, pooling, alpha, generator, first_order)
            if layout.evader_features
            else None
        )
        n_in = hidden * (2 if self.embed_evaders is not None else 1) + layout.local
        self.fc = linear(n_in, hidden, 1.0, generator)
        self.out = linear(hidden, out_dim, out_gain, generator)

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        parts = [self.embed(obs["neighbors"], obs["mask"])]
        if self.embed_evaders is not None:
            parts.append(self.embed_evaders(obs["evaders"], obs["evader_mask"]))
        if "local" in obs:
            parts.append(obs["local"])
        return self.out(torch.relu(self.fc(torch.cat(parts, dim=-1))))

def dense_actions(
    pooling: str,
    emb_w: torch.Tensor,
    emb_b: torch.Tensor,
    fc_w: torch.Tensor,
    fc_b: torch.Tensor,
    out_w: torch.Tensor,
    out_b: torch.Tensor,
    rows: torch.Tensor,
    mask: torch.Tensor,
    local: torch.Tensor | None,
) -> torch.Tensor:
    """The :class:`EmbeddingTrunk` actor (no evader set) as a pure function of its weights, on a
    dense neighbour set: :func:`~algos.policies.pooling.fused_pool`, the local features, the ReLU
    layer and the output layer. Compile it once (``torch.compile``): the weights are arguments, so
    the kernel is shared by every policy of the same sizes."""
    parts = [fused_pool(pooling, emb_w, emb_b, rows, mask)]
    if local is not None and local.shape[-1]:
        parts.append(local)
    h = torch.relu(torch.nn.functional.linear(torch.cat(parts, dim=-1), fc_w, fc_b))
    return torch.nn.functional.linear(h, out_w, out_b)


class FlatTrunk(nn.Module):
    """Linear layer over the non-local part, concat local features -> ReLU layer -> output (A.6.4)."""

    def __init__(self, layout: ObsLayout, out_dim: int, out_gain: float, hidden: int, generator: torch.Generator):
        super().__init__()
        self.n_set = layout.flat_dim - layout.local
        if self.n_set < 1:
            raise ValueError(f"flat observation of {layout.flat_dim} features has no part besides {layout.local} local")
        self.first = linear(self.n_set, hidden, 1.0, generator)
        self.fc = linear(hidden + layout.local, hidden, 1.0, generator)
        self.out = linear(hidden, out_dim, out_gain, generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.cat([self.first(x[:, : self.n_set]), x[:, self.n_set :]], dim=-1)
        return self.out(torch.relu(self.fc(h)))


class SwarmPolicy(nn.Module):
    """Gaussian policy ``N(mu(o), diag(exp(log_std))^2)`` with a separate value network ``V(o)``."""

    def __init__(
        self,
        kind: str,
        layout: ObsLayout,
        action_dim: int,
        *,
        pooling: str | None,
        hidden: int = 64,
        alpha: float = 1.0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        g = torch.Generator().manual_seed(int(seed))
        self.kind, self.layout, self.action_dim = kind, layout, int(action_dim)
        self.hidden, self.alpha, self.pooling = int(hidden), float(alpha), pooling
        if layout.kind == "set":
            self.actor = EmbeddingTrunk(layout, action_dim, 0.01, hidden, pooling or "mean", alpha, g)
            # the critic is only ever differentiated once (value fit): its embedding may use the cheaper backward
            self.critic = EmbeddingTrunk(layout, 1, 1.0, hidden, pooling or "mean", alpha, g, first_order=True)
        else:
            self.actor = FlatTrunk(layout, action_dim, 0.01, hidden, g)
            self.critic = FlatTrunk(layout, 1, 1.0, hidden, g)
        self.log_std = nn.Parameter(torch.zeros(action_dim))

    # -------------------------------------------------------------- parameters
    def actor_parameters(self) -> list[nn.Parameter]:
        """The policy's parameters (what TRPO's natural-gradient step changes)."""
        return [*self.actor.parameters(), self.log_std]

    def critic_parameters(self) -> list[nn.Parameter]:
        return list(self.critic.parameters())

    # ----------------------------------------------------------------- forward
    def mean(self, obs: dict[str, torch.Tensor] | torch.Tensor) -> torch.Tensor:
        """Action means ``(B, A)`` of a flat batch."""
        return self.actor(obs)

    def value(self, obs: dict[str, torch.Tensor] | torch.Tensor) -> torch.Tensor:
        """State values ``(B,)`` of a flat batch."""
        return self.critic(obs).squeeze(-1)  # a view (its backward is free, unlike indexing's)

    @torch.no_grad()
    def act(self, obs: Any, deterministic: bool = True, generator: torch.Generator | None = None) -> np.ndarray:
        """Actions for observations with any leading shape, e.g. ``(E, N, ...)`` -> ``(E, N, A)``."""
        x, lead = obs_to_torch(obs, self.layout)
        mu = self.mean(x)
        if not deterministic:
            noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
            mu = mu + self.log_std.exp() * noise
        return mu.numpy().astype(np.float64).reshape(*lead, self.action_dim)

    def dense_args(self) -> tuple[Any, ...]:
        """The leading arguments of :func:`dense_actions` for this policy (pooling and detached actor weights);
        ``ValueError`` unless it is a mean / max pooling set policy without an evader set."""
        if self.layout.kind != "set" or self.layout.evader_features:
            raise ValueError(f"dense actions need a set policy without an evader set, this is {self.kind!r}")
        if self.pooling not in ("mean", "max"):
            raise ValueError(f"fused_pool supports mean and max pooling, not {self.pooling!r}")
        a = self.actor
        tensors = (a.embed.weight, a.embed.bias, a.fc.weight, a.fc.bias, a.out.weight, a.out.bias)
        return (self.pooling, *(t.detach() for t in tensors))

    def dense_mean(self, rows: torch.Tensor, mask: torch.Tensor, local: torch.Tensor | None = None) -> torch.Tensor:
        """Deterministic actions ``(..., A)`` from a *dense* neighbour set (evaluation; e.g.
        :func:`swarm_envs.dense.pair_features`): ``rows (..., K, F)``, ``mask (..., K)`` of 0/1 and
        ``local (..., L)``, any leading shape (``(E, N)``); :func:`dense_actions` with this policy's
        weights. It computes :meth:`mean` of the same set in another float summation order and
        never changes training."""
        with torch.no_grad():
            return dense_actions(*self.dense_args(), rows, mask, local)

    # -------------------------------------------------------------- checkpoints
    def config(self) -> dict[str, Any]:
        """Everything needed to rebuild the (untrained) network."""
        return {
            "kind": self.kind,
            "layout": self.layout.to_dict(),
            "action_dim": self.action_dim,
            "hidden": self.hidden,
            "alpha": self.alpha,
            "pooling": self.pooling,
        }

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> SwarmPolicy:
        return cls(
            cfg["kind"],
            ObsLayout(**cfg["layout"]),
            cfg["action_dim"],
            pooling=cfg["pooling"],
            hidden=cfg["hidden"],
            alpha=cfg["alpha"],
        )
