"""The history policy of thesis 3.2.2 / 3.3.3 (Fig. 3.2) for the chapter-3 tasks (edge, link).

The observation is ``history`` (eta) records ``(a_{k-1}, o_k)`` of ``record`` floats each, oldest
first, flattened (:class:`swarm_envs.tasks._colias_base.ColiasObservation`). Every record goes
through the same two layers (128 and 16 ReLU units, weights shared over the records and over
the agents), the eta outputs are concatenated and mapped to the two motor actions. The value
network is a separate copy of the same architecture (as for the other swarm policies).

The layout is the flat one with ``local = record`` (the size of one record; the task's
``obs_model.local.size``), so ``eta = flat_dim / record``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import nn

from algos.policies.networks import ObsLayout, SwarmPolicy
from algos.policies.pooling import linear

RECORD_HIDDEN = (128, 16)  # thesis 3.3.3


def history_length(layout: ObsLayout) -> int:
    """eta of a flat layout whose ``local`` is the record size; ``ValueError`` if it does not divide."""
    if layout.kind != "flat" or layout.local < 1 or layout.flat_dim % layout.local:
        raise ValueError(
            f"the history policy needs a flat observation of eta records of local_dim floats; "
            f"got {layout.flat_dim} features with local_dim {layout.local}"
        )
    return layout.flat_dim // layout.local


class HistoryTrunk(nn.Module):
    """Shared record layers (128, 16 ReLU) -> concatenation over the eta records -> output."""

    def __init__(self, layout: ObsLayout, out_dim: int, out_gain: float, generator: torch.Generator) -> None:
        super().__init__()
        self.record, self.eta = layout.local, history_length(layout)
        h1, h2 = RECORD_HIDDEN
        self.l1 = linear(self.record, h1, 1.0, generator)
        self.l2 = linear(h1, h2, 1.0, generator)
        self.out = linear(h2 * self.eta, out_dim, out_gain, generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        r = x.reshape(x.shape[0], self.eta, self.record)
        h = torch.relu(self.l2(torch.relu(self.l1(r))))
        return self.out(h.reshape(x.shape[0], -1))


class HistoryPolicy(SwarmPolicy):
    """:class:`~algos.policies.networks.SwarmPolicy` with :class:`HistoryTrunk` actor and critic."""

    def __init__(
        self,
        kind: str,
        layout: ObsLayout,
        action_dim: int,
        *,
        pooling: str | None = None,
        hidden: int = 64,
        alpha: float = 1.0,
        seed: int = 0,
    ) -> None:
        history_length(layout)  # fail before building anything
        super().__init__(kind, layout, action_dim, pooling=None, hidden=hidden, alpha=alpha, seed=seed)
        g = torch.Generator().manual_seed(int(seed) + 1)
        self.actor = HistoryTrunk(layout, action_dim, 0.01, g)
        self.critic = HistoryTrunk(layout, 1, 1.0, g)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> HistoryPolicy:
        return cls(cfg["kind"], ObsLayout(**cfg["layout"]), cfg["action_dim"], hidden=cfg["hidden"], alpha=cfg["alpha"])
