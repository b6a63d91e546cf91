"""Lagrangian duals of the MORE updates (thesis 5.2.2, 5.3.1.1, 5.3.1.2, 6.2.1, Appendix B.1).

All duals are solved in the standard frame of the current distribution ``π_t = N(μ_t, L Lᵀ)``:
``x = μ_t + L z``, so ``π_t`` is ``N(0, I)`` and the surrogate is ``−½ zᵀA_z z + a_zᵀz + c``.
With the eigendecomposition ``A_z = V diag(d) Vᵀ`` and ``b = Vᵀa_z`` every update is diagonal:

* mean (5.3.1.1 / B.1.1): ``μ(λ) = (λΣ_t⁻¹ + A)⁻¹(λΣ_t⁻¹μ_t + a)`` ⇔ ``δz = V b/(λ + d)``,
  ``KL_μ(λ) = ½ Σ b_i²/(λ + d_i)²``;
* covariance (5.3.1.2 / B.1.2, with the entropy bonus ρ of 6.2.1):
  ``Σ(ν) = (ν + ρ)(νΣ_t⁻¹ + A)⁻¹`` ⇔ ``Σ_z = V diag(r) Vᵀ``, ``r_i = (ν + ρ)/(ν + d_i)``,
  ``KL_Σ(ν) = ½ Σ (r_i − 1 − log r_i)``;
* joint (original MORE, 5.2.2): ``Λ = (ηΛ_t + A)/(η + ω)``, ``m = (ηm_t + a)/(η + ω)``: the mean is the
  mean update at λ = η, the covariance ``r_i = (η + ω)/(η + d_i)``; for a given η the entropy
  multiplier ω has the closed form that makes ``H(π) = β`` when the bound is active (else ω = 0).

Each dual's derivative is ``ε − KL(multiplier)`` (for the joint dual after profiling out ω, which
keeps it convex), so the dual minimum is the root of a monotone 1-D function on the domain where
``multiplier·I + A_z`` is positive definite. :func:`solve_multiplier` brackets that root in
``log(multiplier − lower bound)`` (starting from a warm start) and refines it with a safeguarded
Newton method (mean and covariance duals, analytic slopes) or Brent's method (joint dual, floors);
the PD barrier is the exact lower end of the bracket. A multiplier of 0 is returned when the
unconstrained optimum already satisfies the bound (KKT: λ·(ε − KL) = 0).
:func:`mean_dual` and :func:`cov_dual` evaluate the thesis's dual functions in the original
coordinates for testing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import brentq

_T_MIN, _T_MAX = -700.0, 700.0  # log-range of (multiplier − lower bound)
_BIG = 1e6  # finite stand-in for ±inf in the root-finding function
_NEWTON_TOL = 1e-10  # |log KL − log ε| at which Newton's method stops (KL within 1e-10 relative of ε)


@dataclass(frozen=True)
class Spectrum:
    """The surrogate in the distribution's standard frame: ``A_z = V diag(d) Vᵀ``, ``b = Vᵀ a_z``."""

    d: np.ndarray
    V: np.ndarray
    b: np.ndarray

    @classmethod
    def from_model(cls, A_z: np.ndarray, a_z: np.ndarray, blocks: Sequence[int] | None = None) -> Spectrum:
        """Eigendecomposition of ``A_z``; with ``blocks`` it is done per diagonal block (V stays block-diagonal)."""
        A_z = 0.5 * (A_z + A_z.T)
        n = A_z.shape[0]
        if blocks is None or len(blocks) <= 1:
            d, V = _eigh(A_z)
        else:
            d = np.empty(n)
            V = np.zeros((n, n))
            s = 0
            for size in blocks:
                e = s + int(size)
                d[s:e], V[s:e, s:e] = _eigh(A_z[s:e, s:e])
                s = e
        return cls(d, V, V.T @ a_z)

    def pd_bound(self, offset: float = 0.0) -> float:
        """Smallest admissible multiplier: ``max(offset, −min d)`` (``ν I + A_z`` must be PD)."""
        return max(offset, -float(self.d.min()))


def _eigh(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors of a symmetric matrix: LAPACK ``dsyevd`` directly
    (a fraction of ``numpy.linalg.eigh``'s overhead on small matrices); numpy if it reports a failure."""
    d, V, info = lapack.dsyevd(S, compute_v=1, lower=1)
    if info != 0 or not np.isfinite(d).all():
        return np.linalg.eigh(S)
    return d, V


@dataclass(frozen=True)
class DualSolution:
    """Solution of a 1-D dual: multiplier, the update in the eigenbasis and its KL."""

    multiplier: float
    kl: float
    success: bool
    step: np.ndarray | None = None  # mean step δ in the eigenbasis (δz = V step)
    scale: np.ndarray | None = None  # covariance eigen-scales r (Σ_z = V diag(r) Vᵀ)
    omega: float = 0.0  # entropy multiplier (joint dual / entropy floor)


def solve_multiplier(
    kl: Callable[[float], float],
    lower: float,
    eps: float,
    warm: float | None = None,
    kl_slope: Callable[[float], tuple[float, float]] | None = None,
    zero_feasible: bool = True,
    guess: float | None = None,
) -> float:
    """Root of the non-increasing ``kl(x) = eps`` on ``x > lower``; ``lower`` itself if ``kl(lower⁺) ≤ eps``.

    Works in ``t = log(x − lower)``: a bracket is grown from the warm start, then refined by Newton's
    method on ``log kl`` (when ``kl_slope(x) = (kl, dkl/dx)`` is given; bisection safeguards every step)
    or by Brent's method. ``lower = 0`` means the unconstrained solution is admissible, so a multiplier
    of 0 is returned when it satisfies the bound. Raises ``ValueError`` if the bound cannot be met.
    ``zero_feasible=False`` says that ``kl(0)`` is known to exceed ``eps`` (skips that evaluation);
    ``guess`` is a starting point for Newton's method when there is no warm start.
    """
    if kl_slope is not None:
        with np.errstate(all="ignore"):
            start = warm if warm is not None and warm > lower else guess
            x = _newton_from_warm_start(kl_slope, lower, eps, start, zero_feasible and lower == 0.0)
        if x is not None:
            return x
    x_of = lambda t: lower + math.exp(t)
    with np.errstate(all="ignore"):
        f = lambda t: _log_ratio(kl(x_of(t)), eps)
        t0 = 0.0 if warm is None or not warm > lower else math.log(warm - lower)
        t0 = min(max(t0, _T_MIN + 1), _T_MAX - 1)
        f0 = f(t0)
        if f0 == 0.0:
            return x_of(t0)
        step = 1.0 if warm is not None else 4.0
        if f0 > 0:  # KL too large: increase the multiplier
            lo, hi = t0, t0 + step
            while f(hi) > 0:
                lo, hi, step = hi, hi + step, step * 2
                if hi > _T_MAX:
                    raise ValueError("trust-region bound cannot be met for any multiplier")
        else:  # KL small enough: decrease until it is too large or the lower end is reached
            lo, hi = t0 - step, t0
            while f(lo) <= 0:
                hi, lo, step = lo, lo - step, step * 2
                if lo < _T_MIN:
                    return lower if lower == 0.0 or kl(lower) <= eps else x_of(_T_MIN)
        if kl_slope is not None:
            x = _newton(kl_slope, lower, eps, 0.5 * (lo + hi), lo, hi, 1e-12)
            if x is not None:
                return x
        t = brentq(f, lo, hi, xtol=1e-13, rtol=4 * np.finfo(float).eps, maxiter=200)
    return x_of(t)


def _newton_from_warm_start(
    kl_slope: Callable[[float], tuple[float, float]],
    lower: float,
    eps: float,
    start: float | None,
    try_zero: bool = True,
) -> float | None:
    """Newton's method on ``φ(t) = log kl(lower + eᵗ) − log ε`` from ``start``, no bracket needed.

    The multiplier 0 is tried first when ``try_zero`` (and ``lower = 0``); then :func:`_newton` runs
    with both bracket sides open, so the usual case costs 2–4 evaluations of ``kl_slope``.
    """
    if try_zero and lower == 0.0:  # the unconstrained optimum is admissible: multiplier 0 if it meets the bound
        v0, _ = kl_slope(0.0)
        if v0 <= eps:
            return 0.0
    t = 0.0 if start is None or not start > lower else math.log(start - lower)
    return _newton(kl_slope, lower, eps, t, -math.inf, math.inf, _NEWTON_TOL)


def _newton(
    kl_slope: Callable[[float], tuple[float, float]],
    lower: float,
    eps: float,
    t: float,
    lo: float,
    hi: float,
    tol: float,
) -> float | None:
    """Safeguarded Newton's method on the decreasing ``φ(t) = log kl(lower + eᵗ) − log ε``; the multiplier.

    ``[lo, hi]`` is a bracket ``φ(lo) > 0 ≥ φ(hi)`` (either side may be open, ``∓inf``); it is narrowed
    by the iterates as they come. A step that leaves it is replaced by bisection, or by a doubling step
    while one side is still open. Stops when ``|φ| < tol`` or the bracket is narrower than 1e-13.
    ``None`` means "no answer here" (an end of the log-range was reached, a value was not finite, or
    no convergence): the caller falls back to Brent's method.
    """
    log_eps = math.log(eps)
    step = 2.0
    for _ in range(100):
        if not _T_MIN < t < _T_MAX:
            return None
        x = lower + math.exp(t)
        v, dv = kl_slope(x)
        if not (v > 0 and math.isfinite(v) and math.isfinite(dv)):
            return None
        phi = math.log(v) - log_eps
        if abs(phi) < tol:
            return x
        if phi > 0:
            lo = t
        else:
            hi = t
        slope = (x - lower) * dv / v  # dφ/dt (< 0)
        t_new = t - phi / slope if slope < 0 else math.nan
        if not lo < t_new < hi:  # NaN included
            if hi == math.inf:
                t_new, step = lo + step, 2.0 * step
            elif lo == -math.inf:
                t_new, step = hi - step, 2.0 * step
            else:
                t_new = 0.5 * (lo + hi)
        if hi - lo < 1e-13:
            return lower + math.exp(t_new)
        t = t_new
    return None


def _log_ratio(v: float, eps: float) -> float:
    """``log(v/eps)`` with ``0 ↦ −inf`` and NaN (outside the domain) treated as too large."""
    if not v == v or v == math.inf:  # NaN (outside the domain) or infinite: too large
        return _BIG
    if v <= 0:
        return -_BIG
    return math.log(v) - math.log(eps)


# ------------------------------------------------------------------------------ KL(multiplier)
def mean_kl(spec: Spectrum, lam: float) -> float:
    """``½ Σ b_i²/(λ + d_i)²``: KL of the mean update with multiplier λ."""
    q = spec.b / (lam + spec.d)
    return 0.5 * float(q @ q)


def mean_kl_slope(spec: Spectrum, lam: float) -> tuple[float, float]:
    """``KL_μ(λ)`` and its derivative ``−Σ b_i²/(λ + d_i)³``."""
    inv = 1.0 / (lam + spec.d)
    q = spec.b * inv
    return 0.5 * float(q @ q), -float((q * inv) @ q)


def cov_kl_slope(spec: Spectrum, nu: float, rho: float = 0.0) -> tuple[float, float]:
    """``KL_Σ(ν)`` without entropy floor and its derivative ``−½ Σ (d_i − ρ)²/((ν + ρ)(ν + d_i)²)``.

    (``dKL/dν = ½ Σ (1 − 1/r_i) dr_i/dν`` with ``1 − 1/r_i = (ρ − d_i)/(ν + ρ)``, ``dr_i/dν = (d_i − ρ)/(ν + d_i)²``.)
    """
    num = nu + rho
    inv = 1.0 / (nu + spec.d)
    r = num * inv
    q = (spec.d - rho) * inv if rho else spec.d * inv
    kl = 0.5 * (float(r.sum()) - r.size - float(np.log(r).sum()))
    return kl, (-0.5 / num * float(q @ q) if num else -math.inf)


def cov_scales(spec: Spectrum, nu: float, rho: float = 0.0, log_det_floor: float | None = None) -> tuple:
    """Eigen-scales ``r_i = (ν + ρ + ω)/(ν + d_i)`` and ω ≥ 0 that keeps ``Σ log r_i ≥ log_det_floor``."""
    den = nu + spec.d
    num = nu + rho
    omega = 0.0
    if log_det_floor is not None:
        need = math.exp((float(np.sum(np.log(den))) + log_det_floor) / spec.d.size)
        omega = max(0.0, need - num)
    return (num + omega) / den, omega


def cov_kl_from_scales(r: np.ndarray) -> float:
    """``½ Σ (r_i − 1 − log r_i)``: covariance KL of ``Σ_z = V diag(r) Vᵀ`` from ``I``."""
    return 0.5 * (float(r.sum()) - r.size - float(np.log(r).sum()))


# ------------------------------------------------------------------------------ solvers
def solve_mean(spec: Spectrum, eps: float, warm: float | None = None) -> DualSolution:
    """Mean dual (5.3.1.1): smallest-KL-violating-free λ ≥ 0 with ``KL_μ(λ) = ε`` (or λ = 0 inside)."""
    lower = spec.pd_bound(0.0)
    if not spec.b.any():
        return DualSolution(lower, 0.0, True, np.zeros_like(spec.b))
    try:
        # for λ ≫ |d|, KL_μ ≈ ½‖b‖²/λ²: a starting point without a warm start
        guess = lower + math.sqrt(float(spec.b @ spec.b) / (2.0 * eps))
        lam = solve_multiplier(
            lambda x: mean_kl(spec, x), lower, eps, warm, lambda x: mean_kl_slope(spec, x), guess=guess
        )
    except (ValueError, ArithmeticError, RuntimeError):
        return DualSolution(math.nan, math.nan, False)
    if lam == lower and lower > 0:  # "hard case": the bound is not reachable from the PD side
        return DualSolution(lam, math.nan, False)
    step = spec.b / (lam + spec.d)
    return DualSolution(lam, 0.5 * float(step @ step), True, step)


def solve_cov(
    spec: Spectrum,
    eps: float,
    rho: float = 0.0,
    log_det_floor: float | None = None,
    warm: float | None = None,
) -> DualSolution:
    """Covariance dual (5.3.1.2, 6.2.1): ν with ``KL_Σ(ν) = ε``; optional entropy floor (via ω)."""
    lower = spec.pd_bound(0.0)
    kl = lambda x: cov_kl_from_scales(cov_scales(spec, x, rho, log_det_floor)[0])
    slope = (lambda x: cov_kl_slope(spec, x, rho)) if log_det_floor is None else None
    try:
        # for ν ≫ |d|, KL_Σ ≈ ¼Σ(d_i − ρ)²/ν²: a starting point without a warm start; with ρ = 0 the
        # multiplier 0 would collapse the covariance (infinite KL), so it is not tried
        guess = lower + math.sqrt(float((spec.d - rho) @ (spec.d - rho)) / (4.0 * eps))
        nu = solve_multiplier(kl, lower, eps, warm, slope, zero_feasible=rho > 0, guess=guess)
    except (ValueError, ArithmeticError, RuntimeError):
        return DualSolution(math.nan, math.nan, False)
    with np.errstate(all="ignore"):
        r, omega = cov_scales(spec, nu, rho, log_det_floor)
    if not (np.isfinite(r).all() and r.min() > 0):
        return DualSolution(nu, math.nan, False)
    return DualSolution(nu, cov_kl_from_scales(r), True, scale=r, omega=omega)


def solve_joint(spec: Spectrum, eps: float, log_det_floor: float, warm: float | None = None) -> DualSolution:
    """Joint (η, ω) dual of original MORE (5.2.2): ``KL(π_η ‖ π_t) = ε`` s.t. ``Σ log r_i ≥ log_det_floor``."""
    lower = spec.pd_bound(0.0)

    def kl(x: float) -> float:
        r, _ = cov_scales(spec, x, 0.0, log_det_floor)
        return mean_kl(spec, x) + cov_kl_from_scales(r)

    try:
        eta = solve_multiplier(kl, lower, eps, warm)
    except (ValueError, ArithmeticError, RuntimeError):
        return DualSolution(math.nan, math.nan, False)
    with np.errstate(all="ignore"):
        r, omega = cov_scales(spec, eta, 0.0, log_det_floor)
        step = spec.b / (eta + spec.d)
    if not (np.isfinite(r).all() and r.min() > 0 and np.isfinite(step).all()):
        return DualSolution(eta, math.nan, False)
    return DualSolution(eta, kl(eta), True, step, r, omega)


# ------------------------------------------------------------------------------ thesis duals
def mean_dual(lam: float, A: np.ndarray, a: np.ndarray, mu_t: np.ndarray, Sigma_t: np.ndarray, eps: float) -> float:
    """``g_μ(λ) = λε + ½(m(λ)ᵀM(λ)⁻¹m(λ) − λ μ_tᵀΣ_t⁻¹μ_t)`` (5.3.1.1, original coordinates)."""
    P = np.linalg.inv(Sigma_t)
    M = lam * P + A
    m = lam * P @ mu_t + a
    return float(lam * eps + 0.5 * (m @ np.linalg.solve(M, m) - lam * mu_t @ P @ mu_t))


def cov_dual(nu: float, A: np.ndarray, Sigma_t: np.ndarray, eps: float) -> float:
    """``g_Σ(ν) = νε + ½ν(log|Λ(ν)⁻¹| − log|Λ_t⁻¹|)``, ``Λ(ν) = (νΣ_t⁻¹ + A)/ν`` (5.3.1.2)."""
    Lam = (nu * np.linalg.inv(Sigma_t) + A) / nu
    return float(nu * eps + 0.5 * nu * (-np.linalg.slogdet(Lam)[1] - np.linalg.slogdet(Sigma_t)[1]))
