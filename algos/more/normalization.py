"""Data pre-processing for the quadratic surrogate (thesis 5.4.3).

* :class:`Whitening` (5.4.3.1): ``x_w = C⁻¹(x − x̄)`` with ``C`` the Cholesky factor of the empirical
  covariance of the data set. ``structure`` keeps the transform compatible with the model:
  ``"full"`` uses the full Cholesky factor, ``"block"`` one factor per block (block-diagonal ``C``),
  ``"diag"`` only the per-coordinate standard deviations. The back-transformation of a quadratic
  model is exact (:meth:`Whitening.pullback`).
* :func:`standardize_targets` (5.4.3.2, standard target normalisation): ``(y − ȳ)/s``.
* :func:`robust_normalize` (5.4.3.2, Appendix B.2, Algorithm 1): recursive standardisation and
  clipping driven by the excess kurtosis of the values inside ``(−v_clip, v_clip)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .gaussian import solve_lower

STD_CLOSE_TO_ONE = 1e-3  # Algorithm 1, line 8: "σ ≠ 1" is tested as |σ − 1| > this tolerance


@dataclass(frozen=True)
class Whitening:
    """Affine input whitening ``x_w = C⁻¹ (x − shift)`` with lower-triangular ``C``."""

    shift: np.ndarray
    C: np.ndarray

    @classmethod
    def fit(cls, X: np.ndarray, structure: str = "full", blocks: Sequence[int] | None = None) -> Whitening:
        """Empirical mean and (block-)Cholesky factor of the empirical covariance of ``X`` (rows = samples)."""
        X = np.asarray(X, dtype=np.float64)
        n = X.shape[1]
        shift = X.mean(axis=0)
        Xc = X - shift
        if structure == "diag":
            std = np.sqrt(np.mean(Xc * Xc, axis=0))
            std = np.where(std > 0, std, _fallback_scale(std, shift))
            return cls(shift, np.diag(std))
        cov = (Xc.T @ Xc) / X.shape[0]
        if structure == "block":
            cov = cov * block_mask(blocks if blocks is not None else [n], n)
        elif structure != "full":
            raise ValueError(f"whitening structure must be 'full', 'block' or 'diag', got {structure!r}")
        return cls(shift, _robust_cholesky(cov, shift))

    @classmethod
    def identity(cls, dim: int) -> Whitening:
        return cls(np.zeros(dim), np.eye(dim))

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Whitened rows ``C⁻¹ (x − shift)``."""
        return solve_lower(self.C, (np.asarray(X) - self.shift).T).T

    def inverse(self, Xw: np.ndarray) -> np.ndarray:
        """Original rows ``C x_w + shift``."""
        return np.asarray(Xw) @ self.C.T + self.shift

    def pullback(
        self, A_w: np.ndarray, a_w: np.ndarray, c_w: float, T: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Express ``q_w(x_w) = −½ x_wᵀA_w x_w + a_wᵀx_w + c_w`` in coordinates ``z`` with ``x = T z + t``.

        Returns ``(A_z, a_z, c_z)`` with ``q_w(C⁻¹(T z + t − shift)) = −½ zᵀA_z z + a_zᵀz + c_z``. With
        ``T = I, t = 0`` this is the exact back-transformation of 5.4.3.1 (``A = C⁻ᵀA_w C⁻¹`` …).
        """
        M = solve_lower(self.C, T)  # C⁻¹ T
        m = solve_lower(self.C, np.asarray(t) - self.shift)  # C⁻¹(t − shift)
        A_z = M.T @ A_w @ M
        A_z = 0.5 * (A_z + A_z.T)
        a_z = M.T @ (a_w - A_w @ m)
        c_z = float(c_w - 0.5 * m @ A_w @ m + a_w @ m)
        return A_z, a_z, c_z


def block_mask(blocks: Sequence[int], n: int) -> np.ndarray:
    """Boolean ``(n, n)`` mask, true inside the diagonal blocks of sizes ``blocks``."""
    ids = np.repeat(np.arange(len(blocks)), blocks)
    if ids.size != n:
        raise ValueError(f"blocks {list(blocks)} sum to {ids.size}, expected {n}")
    return ids[:, None] == ids[None, :]


def _fallback_scale(std: np.ndarray, shift: np.ndarray) -> float:
    """A positive scale for degenerate coordinates (all samples equal)."""
    pos = std[std > 0]
    if pos.size:
        return float(pos.min())
    return float(max(np.max(np.abs(shift)) * 1e-12, 1e-300))


def _robust_cholesky(cov: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Cholesky factor of ``cov``; rank-deficient matrices get the smallest jitter that makes them PD."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        pass
    scale = float(np.trace(cov)) / cov.shape[0]
    if not np.isfinite(scale) or scale <= 0:
        scale = _fallback_scale(np.zeros(1), shift) ** 2
    jitter = 1e-12 * scale
    eye = np.eye(cov.shape[0])
    while True:
        try:
            return np.linalg.cholesky(cov + jitter * eye)
        except np.linalg.LinAlgError:
            jitter *= 10.0


def standardize_targets(y: np.ndarray) -> np.ndarray:
    """Standard target normalisation ``(y − ȳ)/s``; constant targets become zeros."""
    y = np.asarray(y, dtype=np.float64)
    s = float(np.std(y))
    if not s > 0:
        return np.zeros_like(y)
    return (y - y.mean()) / s


def excess_kurtosis(v: np.ndarray) -> float:
    """Population excess kurtosis ``m₄/m₂² − 3`` (``-inf`` for fewer than two distinct values)."""
    c = v - v.mean()
    c2 = c * c
    m2 = float(c2.sum()) / v.size
    if not m2 > 0:
        return -np.inf
    return float(c2 @ c2) / v.size / (m2 * m2) - 3.0


def robust_normalize(
    y: np.ndarray, v_clip: float = 3.0, kurtosis_threshold: float = 0.55, max_depth: int = 64
) -> np.ndarray:
    """Robust target normalisation, Algorithm 1 of Appendix B.2.

    Standardise; the values inside ``(−v_clip, v_clip)`` are normalised again recursively while their
    excess kurtosis exceeds ``kurtosis_threshold`` and their standard deviation is not (close to) 1;
    finally every value is clipped to the range of the values inside the interval. The output is a
    non-decreasing function of the input (ranks are preserved, ties may be created).
    """
    y = np.asarray(y, dtype=np.float64)
    return _normalize_level(y.copy(), float(v_clip), float(kurtosis_threshold), max_depth)


def _normalize_level(y: np.ndarray, v_clip: float, threshold: float, depth: int) -> np.ndarray:
    c = y - float(y.sum()) / y.size
    var = float(c @ c) / y.size
    if not var > 0:
        return np.zeros_like(y)
    sigma = math.sqrt(var)
    y = c / sigma
    inside = np.abs(y) < v_clip
    S = y[inside]
    if S.size < 2:  # nothing meaningful inside the interval: plain standardisation
        return y
    if depth > 0 and abs(sigma - 1.0) > STD_CLOSE_TO_ONE and excess_kurtosis(S) > threshold:
        S = _normalize_level(S, v_clip, threshold, depth - 1)
        y[inside] = S
    return np.clip(y, S.min(), S.max(), out=y)
