"""The MORE family as combinations of the shared parts (thesis 5.2–5.4, 6.1, 6.2.1).

=================  ==========================  ==========================  ============================
variant            surrogate (5.4)             update (duals.py)           entropy control
=================  ==========================  ==========================  ============================
``MORE``           LS, no whitening, standard  joint (η, ω) dual, one ε    schedule β = γ(H_t−H₀)+H₀
``MORELS``         LS, whitening, robust       joint (η, ω) dual, one ε    schedule β = γ(H_t−H₀)+H₀
``CAMORE``         LS, whitening, robust       mean dual + covariance dual  schedule (entropy floor in
                                                                            the covariance dual)
``CASMORE``        LS, whitening, robust       mean dual + covariance dual  evolution path (5.3.2)
``FactorizedMORE`` block-diagonal LS model     per-block duals, one shared  evolution path
                                               multiplier (Σ_i KL_i ≤ ε)
=================  ==========================  ==========================  ============================

The maximum-entropy objective of 6.2.1 is the ``entropy_bonus`` (ρ) option of CA-MORE/CAS-MORE.
An update is accepted only if its achieved KL (recomputed from the new Gaussian) lies in
``[(1 − kl_tol)ε, (1 + kl_tol)ε]`` or its multiplier is 0 (unconstrained optimum inside the trust
region); otherwise the old mean/covariance is kept and the diagnostics say so.

References: Abdolmaleki et al. (2015) "Model-based relative entropy stochastic search", NeurIPS;
Hüttenrauch & Neumann (2024) "Robust black-box optimization for stochastic search and episodic
reinforcement learning", JMLR (CAS-MORE); thesis chapters 5 and 6.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from scipy.linalg import lapack

from ..base import BlackBoxOptimizer, StopStatus
from .buffer import SampleBuffer
from .duals import DualSolution, Spectrum, solve_cov, solve_joint, solve_mean
from .gaussian import Gaussian, chol_from_sqrt, kl_cov_part, kl_mean_part, lower_inverse
from .params import CAMOREParams, CASMOREParams, FactorizedMOREParams, MORELSParams, MOREParams, SurrogateParams
from .stepsize import EvolutionPath
from .surrogate import IncrementalSurrogate, SurrogateConfig, fit_surrogate, select_model_kind

ZERO_MULTIPLIER = 1e-12  # a multiplier at or below this counts as "≈ 0" (bound inactive)
MAX_CHOL_RATIO = 1e7  # stop() once the Cholesky diagonal spans more than this (cond(Σ) ≥ ratio²)


class _MOREFamily(BlackBoxOptimizer):
    """Shared ask/tell loop: buffer → surrogate → duals → entropy control. Subclasses pick the parts."""

    Params: ClassVar[type[SurrogateParams]] = SurrogateParams
    name = "more_family"

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any):
        super().__init__(dim, x0, sigma0, seed)
        self.hp = self.Params.create(self.dim, **hyper)
        self.dist = Gaussian.isotropic(self.x0, self.sigma0)
        self.buffer = SampleBuffer(self.dim, self.hp.buffer_size)
        self.surrogate_cfg = SurrogateConfig(
            whiten=self.hp.whiten,
            target_normalization=self.hp.target_normalization,
            v_clip=self.hp.v_clip,
            kurtosis_threshold=self.hp.kurtosis_threshold,
            ridge=self.hp.ridge,
            prior_weight=self.hp.prior_weight,
        )
        self.fitter = (
            IncrementalSurrogate(self.hp.buffer_size, self.dim, self.surrogate_cfg, self.hp.model_blocks())
            if self.hp.incremental_fit
            else None
        )
        min_std = getattr(self.hp, "min_entropy_std", 1e-12)
        self.min_entropy = Gaussian.isotropic(self.x0, min_std * self.sigma0).entropy
        self._warm: dict[str, float | None] = {"mean": None, "cov": None, "joint": None}
        self._flat_count = 0
        self.last_model_kind = "none"

    # -- protocol ---------------------------------------------------------------------
    @property
    def mean(self) -> np.ndarray:
        return self.dist.mean.copy()

    @property
    def cov(self) -> np.ndarray:
        return self.dist.cov

    def _ask(self) -> np.ndarray:
        return self.dist.sample(self.rng, self.hp.popsize)

    def _variances(self) -> np.ndarray:
        chol = self.dist.chol
        return (chol * chol).sum(axis=1)  # squared row norms of L: diag(L Lᵀ), NaN-propagating

    def stop(self) -> StopStatus:
        base = super().stop()
        if base:
            return base
        chol = self.dist.chol
        if self._flat_count >= self.hp.flat_iterations:
            return StopStatus(True, f"flat fitness in {self._flat_count} consecutive batches")
        dg = chol.diagonal()
        if float(dg.max()) > MAX_CHOL_RATIO * float(dg.min()):
            return StopStatus(True, f"ill-conditioned covariance (Cholesky diagonal ratio > {MAX_CHOL_RATIO:g})")
        return StopStatus(False)

    def _tell(self, X: np.ndarray, f: np.ndarray) -> dict[str, Any]:
        self._flat_count = self._flat_count + 1 if float(np.ptp(f)) == 0.0 else 0
        slots, evicted = self.buffer.add(X, f)
        blocks = self.hp.model_blocks()
        kind = select_model_kind(len(self.buffer), self.dim, self.hp.model_structure(), blocks)
        old = self.dist
        diag: dict[str, Any] = {
            "model_type": kind or "none",
            "kl_mean": 0.0,
            "kl_cov": 0.0,
            "accepted_mean": False,
            "accepted_cov": False,
            "step_size_factor": 1.0,
        }
        if kind is not None:
            try:
                diag.update(self._model_step(kind, slots, evicted, X, blocks))
            except (np.linalg.LinAlgError, ValueError, RuntimeError, FloatingPointError) as exc:
                self.dist = old  # numerical failure: keep the old distribution, report it
                if self.fitter is not None:
                    self.fitter.kind = None  # its state may be half-updated: rebuild next time
                diag.update(model_failure=repr(exc), accepted_mean=False, accepted_cov=False)
        if "model_failure" not in diag:
            diag.update(self._entropy_control(old, diag))
        if not self.dist.is_valid():  # last line of defence: never leave a broken distribution
            self.dist = old
            diag.update(accepted_mean=False, accepted_cov=False, reverted=True)
        self.last_model_kind = diag["model_type"]
        diag["entropy"] = self.dist.entropy
        return diag

    def _model_step(self, kind: str, slots: np.ndarray, evicted: np.ndarray, X: np.ndarray, blocks) -> dict:
        """Fit the surrogate on the buffer and apply the variant's update in the current frame."""
        old = self.dist
        Xs, ys = self.buffer.slots()  # slot order: the regression does not depend on the order
        if self.fitter is not None:
            self.fitter.update(Xs, slots, evicted, X[-slots.size :], kind, old.mean, old.chol)
            model = self.fitter.fit(ys)
        else:
            model = fit_surrogate(Xs, ys, kind, self.surrogate_cfg, blocks)
        A_z, a_z, _ = model.in_frame(old.chol, old.mean)
        if not (np.isfinite(A_z).all() and np.isfinite(a_z).all()):
            return {"model_failure": "non-finite surrogate"}
        return self._update(Spectrum.from_model(A_z, a_z, blocks))

    # -- parts a variant combines ---------------------------------------------------------
    def _update(self, spec: Spectrum) -> dict[str, Any]:
        raise NotImplementedError

    def _entropy_control(self, old: Gaussian, diag: dict[str, Any]) -> dict[str, Any]:
        return {}

    def _entropy_log_det_floor(self) -> float | None:
        """``Σ log r_i`` floor in the standard frame from the schedule β = γ(H_t − H₀) + H₀ (5.2.2.2)."""
        gamma = getattr(self.hp, "entropy_gamma", None)
        if gamma is None:
            return None
        H_t = self.dist.entropy
        beta = gamma * (H_t - self.min_entropy) + self.min_entropy
        return 2.0 * min(beta - H_t, 0.0)

    def _accept(self, sol: DualSolution, kl: float, eps: float) -> bool:
        if not (sol.success and math.isfinite(kl)):
            return False
        tol = self.hp.kl_tol
        return kl <= eps * (1 + tol) and (kl >= eps * (1 - tol) or sol.multiplier <= ZERO_MULTIPLIER)

    def _new_mean(self, step: np.ndarray, spec: Spectrum) -> np.ndarray:
        return self.dist.mean + self.dist.chol @ (spec.V @ step)

    def _new_chol(self, scale: np.ndarray, spec: Spectrum) -> np.ndarray:
        """Cholesky factor of ``L V diag(r) Vᵀ Lᵀ``: ``L K`` with ``K`` the Cholesky factor of ``V diag(r) Vᵀ``
        (a product of lower-triangular factors is lower triangular; ``V diag(r) Vᵀ`` is as well
        conditioned as the trust region allows, max r / min r). Falls back to a QR of ``(L V √r)ᵀ``."""
        M = (spec.V * scale[None, :]) @ spec.V.T
        K, info = lapack.dpotrf(M, lower=1)
        if info == 0 and np.isfinite(K).all():
            L = self.dist.chol @ K
        else:
            L = chol_from_sqrt(self.dist.chol @ (spec.V * np.sqrt(scale)[None, :]))
        blocks = self.hp.model_blocks()
        if blocks is not None and len(blocks) > 1:
            from .normalization import block_mask

            L = np.where(block_mask(blocks, self.dim), L, 0.0)
        return L


class _JointUpdate(_MOREFamily):
    """Original MORE's joint KL bound with the entropy lower bound (5.2.2)."""

    def _update(self, spec: Spectrum) -> dict[str, Any]:
        old = self.dist
        floor = self._entropy_log_det_floor()
        sol = solve_joint(spec, self.hp.eps, 0.0 if floor is None else floor, self._warm["joint"])
        out: dict[str, Any] = {"eta": sol.multiplier, "omega": sol.omega}
        if not sol.success:
            return out
        with np.errstate(all="ignore"):
            cand = Gaussian(self._new_mean(sol.step, spec), self._new_chol(sol.scale, spec))
        if not cand.is_valid():
            return out
        kl_m = kl_mean_part(cand.mean, old.mean, old.chol)
        kl_c = kl_cov_part(cand.chol, old.chol)
        ok = self._accept(sol, kl_m + kl_c, self.hp.eps)
        out.update(kl_mean=kl_m, kl_cov=kl_c, accepted_mean=ok, accepted_cov=ok)
        if ok:
            self._warm["joint"] = sol.multiplier
            self.dist = cand
        return out


class _DecoupledUpdate(_MOREFamily):
    """Coordinate ascent: the mean dual (5.3.1.1) and the covariance dual (5.3.1.2), each with its bound."""

    def _update(self, spec: Spectrum) -> dict[str, Any]:
        old = self.dist
        hp = self.hp
        out: dict[str, Any] = {}
        ms = solve_mean(spec, hp.eps_mu, self._warm["mean"])
        cs = solve_cov(spec, hp.eps_sigma, hp.entropy_bonus, self._entropy_log_det_floor(), self._warm["cov"])
        out.update(lambda_mean=ms.multiplier, nu_cov=cs.multiplier)
        new_mean, new_chol = old.mean, old.chol
        step_z = np.zeros(self.dim)
        old_inv = lower_inverse(old.chol)  # shared by the two KL checks
        if ms.success:
            cand = self._new_mean(ms.step, spec)
            if np.isfinite(cand).all():
                kl_m = kl_mean_part(cand, old.mean, old.chol, old_inv)
                out["kl_mean"] = kl_m
                if self._accept(ms, kl_m, hp.eps_mu):
                    new_mean, step_z = cand, spec.V @ ms.step
                    out["accepted_mean"] = True
                    self._warm["mean"] = ms.multiplier
        if cs.success:
            with np.errstate(all="ignore"):
                cand_L = self._new_chol(cs.scale, spec)
            if np.isfinite(cand_L).all() and cand_L.diagonal().min() > 0:
                kl_c = kl_cov_part(cand_L, old.chol, old_inv)
                out["kl_cov"] = kl_c
                if self._accept(cs, kl_c, hp.eps_sigma):
                    new_chol = cand_L
                    out["accepted_cov"] = True
                    self._warm["cov"] = cs.multiplier
        self.dist = Gaussian(new_mean, new_chol)
        self._last_step_z = step_z
        return out


class _PathStepSize(_DecoupledUpdate):
    """Evolution-path step-size control after the decoupled updates (5.3.2)."""

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any):
        super().__init__(dim, x0, sigma0, seed, **hyper)
        self.path = EvolutionPath(self.dim, self.hp.c_sigma, self.hp.eps_mu, self.hp.alpha, self.hp.theta)
        self._last_step_z = np.zeros(self.dim)

    def _entropy_control(self, old: Gaussian, diag: dict[str, Any]) -> dict[str, Any]:
        if not self.hp.step_size_control or diag["model_type"] == "none":
            return {}
        step_z = self._last_step_z if diag.get("accepted_mean") else np.zeros(self.dim)
        delta = self.path.update(step_z)
        sigma = self.path.factor(delta)
        self.dist = Gaussian(self.dist.mean, self.dist.chol * sigma)
        return {"step_size_factor": sigma, "path_length": math.sqrt(float(self.path.path @ self.path.path))}


class _ScheduledEntropy(_DecoupledUpdate):
    """Fixed entropy schedule after the decoupled updates: H_{t+1} = β = γ(H_t − H₀) + H₀ (5.2.2.2, 5.3.3).

    The covariance returned by the covariance dual is rescaled so that its entropy equals the schedule
    (the dual shapes the covariance, the schedule sets its size).
    """

    def _entropy_log_det_floor(self) -> float | None:
        return None  # the schedule is applied by rescaling, not as a bound inside the dual

    def _entropy_control(self, old: Gaussian, diag: dict[str, Any]) -> dict[str, Any]:
        if self.hp.entropy_gamma is None or diag["model_type"] == "none":
            return {}
        beta = self.hp.entropy_gamma * (old.entropy - self.min_entropy) + self.min_entropy
        sigma = math.exp((beta - self.dist.entropy) / self.dim)
        self.dist = Gaussian(self.dist.mean, self.dist.chol * sigma)
        return {"step_size_factor": sigma}


class MORE(_JointUpdate):
    """Original MORE (Abdolmaleki et al. 2015; thesis 5.2.2) with a least-squares surrogate."""

    Params = MOREParams
    name = "more"


class MORELS(_JointUpdate):
    """MORE with the least-squares surrogate and data pre-processing of 5.4 (MORE-LS)."""

    Params = MORELSParams
    name = "more_ls"


class CAMORE(_ScheduledEntropy):
    """Coordinate-ascent MORE: decoupled trust regions, fixed entropy schedule (5.3.1)."""

    Params = CAMOREParams
    name = "ca_more"


class CASMORE(_PathStepSize):
    """CAS-MORE: CA-MORE with evolution-path step-size control (5.3, Table B.1 defaults)."""

    Params = CASMOREParams
    name = "cas_more"


class FactorizedMORE(_PathStepSize):
    """Factorized (block-diagonal) CAS-MORE, one block per agent (6.1); ``blocks=[n_1, n_2, …]``."""

    Params = FactorizedMOREParams
    name = "factorized_more"


__all__ = ["CAMORE", "CASMORE", "MORE", "MORELS", "FactorizedMORE"]
