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
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

from ..common.gaussian import lower_inverse

STD_CLOSE_TO_ONE = 1e-3  # Algorithm 1, line 8: "σ ≠ 1" is tested as |σ − 1| > this tolerance


@dataclass(frozen=True)
class Whitening:
    """Affine input whitening ``x_w = C⁻¹ (x − shift)`` with lower-triangular ``C``."""

    shift: np.ndarray
    C: np.ndarray
    C_inv: np.ndarray | None = field(default=None, repr=False, compare=False)  # cached ``C⁻¹`` (lower)

    def inv(self) -> np.ndarray:
        """``C⁻¹`` (computed once; the small triangular inverse makes the frame changes plain products)."""
        if self.C_inv is None:
            Ci = lower_inverse(self.C)
            if Ci is None:
                raise np.linalg.LinAlgError("whitening: singular Cholesky factor")
            object.__setattr__(self, "C_inv", Ci)
        return self.C_inv

    @classmethod
    def fit(cls, X: np.ndarray, structure: str = "full", blocks: Sequence[int] | None = None) -> Whitening:
        """Empirical mean and (block-)Cholesky factor of the empirical covariance of ``X`` (rows = samples)."""
        return cls._fit_centred(X, structure, blocks)[0]

    @classmethod
    def fit_transform(
        cls, X: np.ndarray, structure: str = "full", blocks: Sequence[int] | None = None
    ) -> tuple[Whitening, np.ndarray]:
        """:meth:`fit` and the whitened rows of ``X`` (sharing the centring)."""
        wh, Xc = cls._fit_centred(X, structure, blocks)
        if structure == "diag":  # x·(1/d): bitwise what transform's product with the diagonal C⁻¹ gives
            return wh, Xc * (1.0 / wh.C.diagonal())
        return wh, Xc @ wh.inv().T

    @classmethod
    def _fit_centred(cls, X: np.ndarray, structure: str, blocks: Sequence[int] | None) -> tuple[Whitening, np.ndarray]:
        X = np.asarray(X, dtype=np.float64)
        Q, n = X.shape
        shift = X.sum(axis=0) / Q
        Xc = X - shift
        if structure == "diag":
            std = np.sqrt(np.einsum("ij,ij->j", Xc, Xc) / Q)
            std = np.where(std > 0, std, _fallback_scale(std, shift))
            return cls(shift, np.diag(std)), Xc
        cov = (Xc.T @ Xc) / Q
        if structure == "block":
            cov = cov * block_mask(blocks if blocks is not None else [n], n)
        elif structure != "full":
            raise ValueError(f"whitening structure must be 'full', 'block' or 'diag', got {structure!r}")
        return cls(shift, _robust_cholesky(cov, shift)), Xc

    @classmethod
    def identity(cls, dim: int) -> Whitening:
        return cls(np.zeros(dim), np.eye(dim))

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Whitened rows ``C⁻¹ (x − shift)``."""
        return (np.asarray(X) - self.shift) @ self.inv().T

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
        Ci = self.inv()
        M = Ci @ T
        m = Ci @ (np.asarray(t) - self.shift)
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
    """Cholesky factor of ``cov``; rank-deficient matrices get the smallest jitter that makes them PD.

    Raises ``LinAlgError`` for a non-finite ``cov`` or when even a jitter of the matrix's own scale fails.
    """
    c, info = lapack.dpotrf(cov, lower=1)
    if info == 0:
        return c
    if not np.all(np.isfinite(cov)):
        raise np.linalg.LinAlgError("whitening: non-finite data covariance")
    scale = float(np.trace(cov)) / cov.shape[0]
    if not np.isfinite(scale) or scale <= 0:
        scale = _fallback_scale(np.zeros(1), shift) ** 2
    jitter = 1e-12 * scale
    eye = np.eye(cov.shape[0])
    while jitter <= 1e3 * scale:
        c, info = lapack.dpotrf(cov + jitter * eye, lower=1)
        if info == 0:
            return c
        jitter *= 10.0
    raise np.linalg.LinAlgError("whitening: data covariance is not positive definite even with jitter")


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

    Every level is an increasing affine map, so each level's inside set is a contiguous run of the
    sorted targets, and the composite map of level k is the standardisation with the mean and standard
    deviation of that run (in the original units). The recursion therefore runs on slices of one
    sorted copy, and the output is one standardise-and-clip of the input with the deepest level's map.
    """
    y = np.asarray(y, dtype=np.float64)
    if y.size == 0:
        return y.copy()
    s = np.sort(y)
    m = float(s.sum()) / s.size  # the level's mean (original units) ...
    c = s - m  # ... its run of sorted values, centred ...
    var = float(c @ c) / c.size  # ... and their variance
    if not var > 0:
        return np.zeros_like(y)
    parent_sd, top = 1.0, True  # the "σ ≠ 1" test uses the standard deviation in the parent's units
    for depth in range(max_depth, -1, -1):
        sd = math.sqrt(var)
        # inside (−v_clip, v_clip) after standardising: a contiguous run of the sorted values
        # (one search: #(c ≤ a) is #(c < the next float above a))
        ilo, ihi = c.searchsorted((math.nextafter(-v_clip * sd, math.inf), v_clip * sd)).tolist()
        k = ihi - ilo
        if k < 2:  # nothing meaningful inside: this level's plain standardisation (parents clip it)
            return (y - m) / sd if top else _standardize_clip(y, m, sd, c[0], c[-1])
        inner = c[ilo:ihi]
        m_in = float(inner.sum()) / k
        c_in = inner - m_in
        c2 = c_in * c_in
        var_in = float(c2.sum()) / k
        if var_in > 0:  # excess kurtosis m₄/m₂² − 3 (on c²/m₂: no underflow of m₂²)
            u = c2 / var_in
            kurt = float(u @ u) / k - 3.0
        else:
            kurt = -math.inf
        if depth > 0 and abs(sd / parent_sd - 1.0) > STD_CLOSE_TO_ONE and kurt > kurtosis_threshold:
            parent_sd, top = sd, False
            m, c, var = m + m_in, c_in, var_in
            continue
        return _standardize_clip(y, m, sd, inner[0], inner[-1])
    raise AssertionError("unreachable: the last level never recurses")


def _standardize_clip(y: np.ndarray, m: float, sd: float, c_lo: float, c_hi: float) -> np.ndarray:
    """``(y − m)/sd`` clipped to ``[c_lo/sd, c_hi/sd]`` (centred end points of the clipping run)."""
    out = y - m
    out /= sd
    np.maximum(out, c_lo / sd, out=out)
    return np.minimum(out, c_hi / sd, out=out)
