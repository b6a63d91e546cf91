"""Gaussian search distributions shared by the optimizers (thesis 2.4.2, 5.2.2, Appendix B.1).

A multivariate normal ``N(mean, L Lᵀ)`` stored by its mean and lower Cholesky factor ``L``,
with entropy, sampling from a caller-supplied seeded ``numpy.random.Generator``, and the closed-form
KL divergence split into its mean and covariance parts (Appendix B.1):

    KL(p ‖ q) = ½ (μ_q − μ_p)ᵀ Σ_q⁻¹ (μ_q − μ_p)                         (mean part)
              + ½ (tr(Σ_q⁻¹ Σ_p) − n + log|Σ_q| − log|Σ_p|)              (covariance part)

Everything here is numpy/scipy only (no torch): MORE, xNES, CMA-ES and BBRL share
:func:`kl_mean_part`, :func:`kl_cov_part`, :func:`decoupled_kl`, :func:`gaussian_kl` and the entropies.
All functions work with Cholesky factors and triangular solves, never with explicit inverses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack, solve_triangular

LOG_2PI_E = float(np.log(2.0 * np.pi * np.e))


def solve_lower(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``L⁻¹ B`` for lower-triangular ``L`` (vector or matrix ``B``), via LAPACK directly.

    On a busy machine, multi-threaded OpenBLAS ``dtrsm`` (behind ``scipy.linalg.solve_triangular``
    with a matrix right-hand side) was seen to stall for milliseconds even on 10×10 inputs, so small
    matrix right-hand sides use the unblocked triangular inverse ``dtrtri`` and a small product.
    """
    B = np.asarray(B, dtype=np.float64)
    if B.ndim == 2 and B.size <= _SMALL_RHS:
        Linv, info = lapack.dtrtri(L, lower=1)
        if info == 0:
            return Linv @ B
    X, info = lapack.dtrtrs(L, B, lower=1)
    if info != 0:  # singular factor: let scipy raise/handle it
        return solve_triangular(L, B, lower=True, check_finite=False)
    return X


_SMALL_RHS = 4096


def log_det_chol(chol: np.ndarray) -> float:
    """``log|L Lᵀ|`` from a lower Cholesky factor ``L``."""
    return 2.0 * float(np.log(np.abs(chol.diagonal())).sum())


def entropy_from_chol(chol: np.ndarray) -> float:
    """Differential entropy ``½ log|2πe Σ|`` of ``N(·, L Lᵀ)`` (nats)."""
    n = chol.shape[0]
    return 0.5 * n * LOG_2PI_E + 0.5 * log_det_chol(chol)


def kl_mean_part(
    mean_p: np.ndarray, mean_q: np.ndarray, chol_q: np.ndarray, chol_q_inv: np.ndarray | None = None
) -> float:
    """Mean part of ``KL(p ‖ q)``: ``½ (μ_q − μ_p)ᵀ Σ_q⁻¹ (μ_q − μ_p)`` (``chol_q_inv``: ``L_q⁻¹`` if known)."""
    d = np.asarray(mean_q) - np.asarray(mean_p)
    z = solve_lower(chol_q, d) if chol_q_inv is None else chol_q_inv @ d
    return 0.5 * float(z @ z)


def kl_cov_part(chol_p: np.ndarray, chol_q: np.ndarray, chol_q_inv: np.ndarray | None = None) -> float:
    """Covariance part of ``KL(p ‖ q)``: ``½ (tr(Σ_q⁻¹Σ_p) − n + log|Σ_q| − log|Σ_p|)`` (``chol_q_inv``:
    ``L_q⁻¹`` if known)."""
    n = chol_p.shape[0]
    M = solve_lower(chol_q, chol_p) if chol_q_inv is None else chol_q_inv @ chol_p  # L_q⁻¹ L_p
    return 0.5 * (float(np.einsum("ij,ij->", M, M)) - n + log_det_chol(chol_q) - log_det_chol(chol_p))


def lower_inverse(L: np.ndarray) -> np.ndarray | None:
    """``L⁻¹`` of a lower-triangular factor (LAPACK ``dtrtri``), ``None`` if it is singular."""
    Li, info = lapack.dtrtri(L, lower=1)
    return Li if info == 0 else None


def gaussian_kl(mean_p: np.ndarray, chol_p: np.ndarray, mean_q: np.ndarray, chol_q: np.ndarray) -> float:
    """``KL(N(μ_p, L_p L_pᵀ) ‖ N(μ_q, L_q L_qᵀ))`` in nats."""
    return kl_mean_part(mean_p, mean_q, chol_q) + kl_cov_part(chol_p, chol_q)


def chol_from_sqrt(B: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of ``B Bᵀ`` via a QR decomposition of ``Bᵀ`` (no squaring of ``B``).

    ``Bᵀ = QR`` gives ``BBᵀ = RᵀR``; the rows of ``R`` are flipped to a positive diagonal (LAPACK
    ``dgeqrf`` directly: ``numpy.linalg.qr`` costs several times more on the small matrices here).
    """
    B = np.asarray(B, dtype=np.float64)
    n = B.shape[0]
    qr, _, _, info = lapack.dgeqrf(B.T)
    if info != 0 or B.shape[1] < n:
        R = np.linalg.qr(B.T, mode="r")
    else:
        R = qr[:n]
    L = np.tril(R.T)
    signs = np.sign(L.diagonal())
    signs[signs == 0] = 1.0
    return L * signs[None, :]


@dataclass
class Gaussian:
    """Search distribution ``N(mean, chol cholᵀ)``; ``chol`` is lower triangular with a positive diagonal."""

    mean: np.ndarray
    chol: np.ndarray

    @classmethod
    def isotropic(cls, mean: np.ndarray, sigma: float) -> Gaussian:
        """``N(mean, σ² I)``."""
        mean = np.asarray(mean, dtype=np.float64).copy()
        return cls(mean, float(sigma) * np.eye(mean.size))

    @property
    def dim(self) -> int:
        return int(self.mean.size)

    @property
    def cov(self) -> np.ndarray:
        return self.chol @ self.chol.T

    @property
    def entropy(self) -> float:
        return entropy_from_chol(self.chol)

    def sample(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` samples, shape ``(k, n)``, drawn with ``rng``."""
        z = rng.standard_normal((k, self.dim))
        return self.mean[None, :] + z @ self.chol.T

    def to_frame(self, X: np.ndarray) -> np.ndarray:
        """Coordinates ``z = L⁻¹(x − μ)`` of rows of ``X`` in this distribution's standard frame."""
        return solve_lower(self.chol, (np.asarray(X) - self.mean).T).T

    def is_valid(self) -> bool:
        """Finite mean and Cholesky factor with a strictly positive diagonal."""
        return bool(np.isfinite(self.mean).all() and np.isfinite(self.chol).all() and self.chol.diagonal().min() > 0)

    def copy(self) -> Gaussian:
        return Gaussian(self.mean.copy(), self.chol.copy())


def gaussian_entropy(cov: np.ndarray) -> float:
    """Differential entropy of ``N(·, cov)`` in nats."""
    return entropy_from_chol(np.linalg.cholesky(cov))


def decoupled_kl(mean_new: np.ndarray, cov_new: np.ndarray, mean_old: np.ndarray, cov_old: np.ndarray) -> tuple:
    """The mean and covariance parts of ``KL(new ‖ old)`` (thesis 5.3.1, decoupled trust regions).

    Mean part ``½ Δmᵀ Σ_old⁻¹ Δm``; covariance part ``½ (tr(Σ_old⁻¹ Σ_new) − n + ln|Σ_old| − ln|Σ_new|)``.
    Returns ``(kl_mean, kl_cov)``; ``nan`` for both when a covariance is not positive definite.
    """
    try:
        L_old = np.linalg.cholesky(cov_old)
        L_new = np.linalg.cholesky(cov_new)
    except np.linalg.LinAlgError:
        return float("nan"), float("nan")
    return kl_mean_part(mean_new, mean_old, L_old), max(kl_cov_part(L_new, L_old), 0.0)
