"""Exponential natural evolution strategies (xNES).

Wierstra, Schaul, Glasmachers, Sun, Peters, Schmidhuber (2014), *Natural evolution strategies*,
JMLR 15, Algorithm 5. The search distribution is ``N(m, σ² B Bᵀ)`` with ``det B = 1``; the
natural-gradient step on the local coordinates is applied through the matrix exponential,
``B ← B expm(η_B/2 · G_B)`` and ``σ ← σ exp(η_σ/2 · G_σ)``, so ``A = σB`` stays non-singular.
``G_B`` is symmetric, so ``expm`` is evaluated exactly through its eigendecomposition
(:func:`sym_expm`, equal to ``scipy.linalg.expm`` to rounding and much faster for small n).

Fitness shaping uses the rank-based utilities of the paper,
``u_k ∝ max(0, ln(λ/2 + 1) − ln k)`` normalised to sum one, minus ``1/λ``.

This module also holds the two small Gaussian helpers that the other adapters report in their
diagnostics (:func:`decoupled_kl`, :func:`gaussian_entropy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from algos.base import BlackBoxOptimizer, StopStatus
from algos.common.checks import check_hyper, positive_int
from algos.common.diagnostics import Diagnostics
from algos.common.gaussian import decoupled_kl, gaussian_entropy
from algos.common.ranking import xnes_utilities


def sym_expm(S: np.ndarray) -> np.ndarray:
    """Matrix exponential of a symmetric matrix, ``V diag(exp(w)) Vᵀ``."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    return (V * np.exp(w)) @ V.T


@dataclass(frozen=True)
class XNESParams:
    """xNES hyper-parameters; the defaults of Wierstra et al. (2014), Table 1, from the dimension."""

    popsize: int
    eta_mean: float = 1.0
    eta_sigma: float = 0.0
    eta_B: float = 0.0
    tol_sigma: float = 1e-20
    tol_fun: float = 1e-12
    tol_fun_iters: int = 0
    max_condition: float = 1e14

    @classmethod
    def create(cls, dim: int, **overrides: Any) -> XNESParams:
        """Defaults for dimension ``dim`` (λ = 4 + ⌊3 ln n⌋, η_σ = η_B = 3(3 + ln n)/(5 n √n)), overridden."""
        check_hyper(cls, overrides)
        eta = 3.0 * (3.0 + math.log(dim)) / (5.0 * dim * math.sqrt(dim))
        base = dict(popsize=4 + int(3 * math.log(dim)), eta_sigma=eta, eta_B=eta, tol_fun_iters=10 + int(30 * dim))
        return cls(**{**base, **overrides})

    def __post_init__(self) -> None:
        positive_int("XNESParams.popsize", self.popsize, 2)
        for name in ("eta_mean", "eta_sigma", "eta_B"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"XNESParams.{name} must be a positive finite float, got {v!r}")


class XNES(BlackBoxOptimizer):
    """xNES (maximising): ``ask`` samples ``m + σ B z``, ``tell`` applies the exponential update."""

    name = "xnes"

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any) -> None:
        super().__init__(dim, x0, sigma0, seed)
        self.hp = XNESParams.create(self.dim, **hyper)
        self._utilities = xnes_utilities(self.hp.popsize)
        self._m = self.x0.copy()
        self._sigma = self.sigma0
        self._B = np.eye(self.dim)
        self._Z: np.ndarray | None = None
        self._best_history: list[float] = []

    # -- distribution ------------------------------------------------------------------
    @property
    def mean(self) -> np.ndarray:
        return self._m.copy()

    @property
    def cov(self) -> np.ndarray:
        A = self._sigma * self._B
        return A @ A.T

    @property
    def sigma(self) -> float:
        """Global step size σ."""
        return self._sigma

    # -- ask / tell ----------------------------------------------------------------------
    def _ask(self) -> np.ndarray:
        self._Z = self.rng.standard_normal((self.hp.popsize, self.dim))
        return self._m + self._sigma * self._Z @ self._B.T

    def _tell(self, X: np.ndarray, f: np.ndarray) -> Diagnostics:
        hp, n = self.hp, self.dim
        A = self._sigma * self._B
        # local coordinates of the told samples (equal to the asked z when X comes from ask)
        Z = np.linalg.solve(A, (X - self._m).T).T
        lam = X.shape[0]
        # a different number of samples than popsize: the utilities of this batch size
        u = self._utilities if lam == hp.popsize else xnes_utilities(lam)
        order = np.argsort(-f, kind="stable")  # best first (maximising)
        uz = np.empty(lam)
        uz[order] = u
        if np.ptp(f) == 0.0:  # constant fitness: no information, keep the ranks neutral
            uz[:] = 0.0
        grad_delta = uz @ Z
        G_M = (Z.T * uz) @ Z - uz.sum() * np.eye(n)
        G_sigma = np.trace(G_M) / n
        G_B = G_M - G_sigma * np.eye(n)
        old_mean, old_cov = self._m.copy(), self.cov
        self._m = self._m + hp.eta_mean * self._sigma * self._B @ grad_delta
        sigma_factor = math.exp(0.5 * hp.eta_sigma * G_sigma)
        self._sigma *= sigma_factor
        self._B = self._B @ sym_expm(0.5 * hp.eta_B * G_B)
        self._best_history.append(float(f.max()))
        if hp.tol_fun_iters and len(self._best_history) > hp.tol_fun_iters:
            del self._best_history[0]
        new_cov = self.cov
        kl_mean, kl_cov = decoupled_kl(self._m, new_cov, old_mean, old_cov)
        return Diagnostics(
            model_type="xnes",
            kl_mean=kl_mean,
            kl_cov=kl_cov,
            entropy=gaussian_entropy(new_cov),
            step_size_factor=sigma_factor,
            accepted_mean=True,
            accepted_cov=True,
            extra={"sigma": self._sigma},
        )

    def stop(self) -> StopStatus:
        """Base criteria, then σ below ``tol_sigma``, a flat best-fitness history, or a too large condition."""
        base = super().stop()
        if base:
            return base
        hp = self.hp
        if self._sigma < hp.tol_sigma:
            return StopStatus(True, f"tol_sigma: sigma {self._sigma:.3g} < {hp.tol_sigma:g}")
        h = self._best_history
        if hp.tol_fun_iters and len(h) >= hp.tol_fun_iters and max(h) - min(h) < hp.tol_fun:
            return StopStatus(True, f"tol_fun: best fitness changed < {hp.tol_fun:g} over {len(h)} iterations")
        s = np.linalg.svd(self._B, compute_uv=False)
        if (s[0] / s[-1]) ** 2 > hp.max_condition:
            return StopStatus(True, f"max_condition: condition of the covariance > {hp.max_condition:g}")
        return StopStatus(False)
