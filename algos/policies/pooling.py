"""Masked set embeddings: one feature layer applied to every row of a padded set, then pooled.

Thesis 4.3.4 (mean embedding) and 4.3.5 (softmax and max pooling), App. A.6.1. A set of ``K`` padded
rows ``x (B, K, F)`` with a validity mask ``m (B, K)`` is mapped row by row to
``h = relu(W x + b) (B, K, H)`` and pooled over the valid rows only:

* ``mean``: ``sum_j m_j h_j / max(sum_j m_j, 1)`` (the original code's division guard: an agent that
  sees nobody gets zeros);
* ``softmax``: per feature ``sum_j w_j h_j / sum_j w_j`` with ``w_j = m_j exp(alpha h_j)``
  (``alpha = 1`` in the thesis; ``alpha = 0`` is the mean), zeros when no row is valid;
* ``max``: per feature maximum over the valid rows, zeros when none (``h >= 0``).

Masked rows have exactly zero effect for any finite content: they enter only multiplied by a zero
mask entry (or through ``where``), never through a normaliser. The output does not depend on the row order (up to
float summation order) nor on ``K``, so a policy trained with ``N`` agents runs with any ``N'``.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.autograd.function import once_differentiable

POOLINGS: tuple[str, ...] = ("mean", "softmax", "max")


def normc_(weight: torch.Tensor, gain: float, generator: torch.Generator | None = None) -> torch.Tensor:
    """Column-normalised Gaussian init (OpenAI baselines' ``normc``): every output unit's weight
    vector has Euclidean norm ``gain``."""
    with torch.no_grad():
        w = torch.randn(weight.shape, generator=generator, dtype=weight.dtype)
        w *= gain / w.norm(dim=1, keepdim=True).clamp_min(1e-12)
        weight.copy_(w)
    return weight


def linear(n_in: int, n_out: int, gain: float, generator: torch.Generator | None) -> nn.Linear:
    """``nn.Linear`` with normc weights and zero bias."""
    layer = nn.Linear(n_in, n_out)
    normc_(layer.weight, gain, generator)
    nn.init.zeros_(layer.bias)
    return layer


def fused_pool(
    pooling: str, weight: torch.Tensor, bias: torch.Tensor, rows: torch.Tensor, mask: torch.Tensor
) -> torch.Tensor:
    """:meth:`SetEmbedding.forward` for inference with mean or max pooling, as a pure function:
    ``rows (..., K, F)``, ``mask (..., K)`` of 0/1, ``weight (F, H)``, ``bias (H,)`` -> ``(..., H)``.

    The layer is written as ``F`` broadcast products instead of a matrix product, so that
    ``torch.compile`` fuses layer, ReLU and pooling into one loop over the rows without
    materialising the ``(..., K, H)`` activations (eager, it does materialise them); the weights
    are arguments, so one compiled kernel serves every policy of that shape. Same value as
    ``forward`` up to float summation order.
    """
    z = bias
    for k in range(weight.shape[0]):
        z = z + rows[..., k, None] * weight[k]
    h = torch.relu(z) * mask[..., None]
    if pooling == "max":  # h >= 0: masked rows are neutral
        return h.amax(dim=-2)
    return h.sum(dim=-2) / mask.sum(dim=-1, keepdim=True).clamp_min(1.0)


class _MeanEmbeddingFirstOrder(torch.autograd.Function):
    """``sum_k w_bk relu(x_bk W + b)`` with a hand-written backward (in-place ReLU, one batched product
    forward; relu's backward kernel and one GEMM backward) — less memory traffic than autograd's.
    First derivatives only (the critic's fit; the actor needs Hessian-vector products)."""

    @staticmethod
    def forward(ctx, rows2d, w, weight, bias):  # type: ignore[override]
        B, K = w.shape
        h = torch.addmm(bias, rows2d, weight).clamp_min_(0.0)
        ctx.save_for_backward(rows2d, w, h)
        return torch.bmm(w.unsqueeze(1), h.view(B, K, -1)).squeeze(1)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad):  # type: ignore[override]
        rows2d, w, h = ctx.saved_tensors
        g = (grad.unsqueeze(1) * w.unsqueeze(-1)).view(rows2d.shape[0], -1)
        g = torch.ops.aten.threshold_backward(g, h, 0.0)  # relu's own backward kernel (bool masks are slow)
        return None, None, rows2d.t() @ g, g.sum(dim=0)


class SetEmbedding(nn.Module):
    """``phi`` (one ReLU layer) over the rows of a padded set, pooled over the valid rows."""

    def __init__(
        self,
        in_features: int,
        features: int = 64,
        pooling: str = "mean",
        alpha: float = 1.0,
        generator: torch.Generator | None = None,
        first_order: bool = False,
    ) -> None:
        super().__init__()
        if pooling not in POOLINGS:
            raise ValueError(f"pooling must be one of {POOLINGS}, got {pooling!r}")
        if in_features < 1 or features < 1:
            raise ValueError(f"in_features and features must be positive, got {in_features}, {features}")
        self.in_features, self.features, self.pooling, self.alpha = in_features, features, pooling, float(alpha)
        #: only first derivatives are ever taken (the critic): the mean pooling's cheaper backward
        self.first_order = bool(first_order)
        # phi's weight is stored (in, out): x @ W runs as one 2-D GEMM whose backward is cheap
        self.weight = nn.Parameter(torch.empty(in_features, features))
        self.bias = nn.Parameter(torch.zeros(features))
        with torch.no_grad():
            self.weight.copy_(normc_(torch.empty(features, in_features), 1.0, generator).t())

    def features_of(self, rows: torch.Tensor) -> torch.Tensor:
        """``phi(o) = relu(W o + b)`` of every row: ``(B, K, F) -> (B, K, H)``."""
        B, K, F = rows.shape
        return torch.relu(torch.addmm(self.bias, rows.reshape(B * K, F), self.weight)).view(B, K, self.features)

    def fused_pool(self, rows: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Inference form of :meth:`forward` for mean and max pooling (see :func:`fused_pool`)."""
        if self.pooling not in ("mean", "max"):
            raise ValueError(f"fused_pool supports mean and max pooling, not {self.pooling!r}")
        if rows.shape[-1] != self.in_features:
            raise ValueError(f"set rows must have {self.in_features} features, got {tuple(rows.shape)}")
        return fused_pool(self.pooling, self.weight, self.bias, rows, mask)

    def forward(self, rows: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """``rows (B, K, F)``, ``mask (B, K)`` (1 = valid) -> ``(B, features)``."""
        if rows.ndim != 3 or rows.shape[-1] != self.in_features:
            raise ValueError(f"set rows must have shape (B, K, {self.in_features}), got {tuple(rows.shape)}")
        m = (mask > 0.5).to(rows.dtype)  # (B, K)
        B, K, F = rows.shape
        if self.pooling != "softmax" and not torch.is_grad_enabled():  # inference: in place, one product
            h = torch.addmm(self.bias, rows.reshape(B * K, F), self.weight).clamp_min_(0.0).view(B, K, -1)
            if self.pooling == "mean":
                w = m / m.sum(dim=-1, keepdim=True).clamp_min(1.0)
                return torch.bmm(w.unsqueeze(1), h).squeeze(1)
            return h.mul_(m.unsqueeze(-1)).amax(dim=-2)
        if self.pooling == "mean" and self.first_order:
            w = m / m.sum(dim=-1, keepdim=True).clamp_min(1.0)
            return _MeanEmbeddingFirstOrder.apply(rows.reshape(B * K, F), w, self.weight, self.bias)
        h = self.features_of(rows)
        if self.pooling == "mean":
            w = m / m.sum(dim=-1, keepdim=True).clamp_min(1.0)
            return (h * w.unsqueeze(-1)).sum(dim=-2)
        if self.pooling == "max":  # h >= 0, so zeroed padding is neutral
            return (h * m.unsqueeze(-1)).amax(dim=-2)
        valid = m.unsqueeze(-1) > 0
        z = self.alpha * h
        top = torch.where(valid, z, -torch.inf).amax(dim=-2, keepdim=True)
        top = torch.where(torch.isfinite(top), top, 0.0).detach()  # the softmax is shift invariant
        e = torch.where(valid, torch.exp(torch.where(valid, z, top) - top), 0.0)
        return (e * h).sum(dim=-2) / e.sum(dim=-2).clamp_min(torch.finfo(h.dtype).tiny)
