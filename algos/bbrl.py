"""Black-box reinforcement learning (BBRL) with PPO clipping or trust-region projection layers.

Otto, Celik, Zhou, Zhou, Lioutikov, Neumann (2022), *Deep black-box reinforcement learning with
movement primitives*, CoRL; Otto, Becker, Vien, Ziesche, Neumann (2021), *Differentiable trust
region layers for deep reinforcement learning*, ICLR. Hyper-parameters: thesis Table B.2.

Non-contextual version: the policy is one Gaussian ``N(μ, L Lᵀ)`` over the parameter vector with a
full Cholesky factor ``L`` (diagonal through ``exp``). Each iteration samples ``popsize`` vectors,
uses the normalised return as the advantage (no critic) and takes ``epochs`` passes of Adam over
minibatches of the samples:

* **BBRL-PPO** maximises the clipped importance-ratio surrogate (clip 0.2, lr 1e-3).
* **BBRL-TRPL** projects the Gaussian onto the decoupled KL trust region around the sampling
  distribution before evaluating the (unclipped) surrogate, and adds the regression term
  ``α · KL(π_θ ‖ ⌊π̃⌋)`` that pulls the unprojected parameters towards their projection
  (ε_μ = 0.05, ε_Σ = 0.005, lr 3e-4). Mean projection: scale the step so that
  ``½ Δμᵀ Σ_old⁻¹ Δμ ≤ ε_μ``. Covariance projection: the KL-optimal interpolation of precisions
  ``Σ̃⁻¹ = (η Σ_old⁻¹ + Σ⁻¹)/(η + 1)`` with ``η ≥ 0`` the root of ``KL(Σ̃ ‖ Σ_old) = ε_Σ`` (a 1-D
  problem solved on the eigenvalues of the whitened covariance). Deviation from Otto et al. (2021):
  ``η`` is treated as a constant in the backward pass (the gradient flows through the
  interpolation, not through ``dη/dΣ``). After the epochs the parameters are set to their
  projection, so every accepted iteration satisfies both bounds exactly.

torch is imported by this module only (``import algos`` stays torch-free); all computations are
float64 on small tensors; sampling uses a ``torch.Generator`` seeded from the constructor seed.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
import torch

from algos.base import BlackBoxOptimizer, StopStatus
from algos.xnes import check_hyper, decoupled_kl

_DT = torch.float64


@contextlib.contextmanager
def _one_thread():
    """Run torch single-threaded: on these tiny tensors intra-op threads only add contention
    (a 10×10 ``tril`` takes ~1 ms instead of ~2 µs on a busy 2-core machine). Restores the setting."""
    prev = torch.get_num_threads()
    if prev != 1:
        torch.set_num_threads(1)
    try:
        yield
    finally:
        if prev != 1:
            torch.set_num_threads(prev)


@dataclass(frozen=True)
class BBRLParams:
    """Shared BBRL hyper-parameters (Table B.2; they do not depend on the dimension)."""

    popsize: int = 64
    epochs: int = 100
    minibatch: int = 64
    lr: float = 1e-3
    adam_eps: float = 1e-8
    tol_std: float = 1e-12
    tol_flat_iters: int = 10

    @classmethod
    def for_dim(cls, dim: int, **overrides: Any):
        """Defaults (Table B.2), overridden by ``overrides``; unknown names raise ``TypeError``."""
        check_hyper(cls, overrides)
        return cls(**overrides)

    def __post_init__(self) -> None:
        for name in ("popsize", "epochs", "minibatch"):
            v = getattr(self, name)
            if int(v) != v or v < (2 if name == "popsize" else 1):
                raise ValueError(f"{type(self).__name__}.{name} must be a positive int, got {v!r}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"{type(self).__name__}.lr must be a positive finite float, got {self.lr!r}")


@dataclass(frozen=True)
class BBRLPPOParams(BBRLParams):
    """BBRL-PPO: importance-ratio clip 0.2, lr 1e-3."""

    clip: float = 0.2


@dataclass(frozen=True)
class BBRLTRPLParams(BBRLParams):
    """BBRL-TRPL: ε_μ = 0.05, ε_Σ = 0.005, lr 3e-4, regression coefficient α = 1."""

    lr: float = 3e-4
    eps_mean: float = 0.05
    eps_cov: float = 0.005
    trust_region_coeff: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("eps_mean", "eps_cov"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"BBRLTRPLParams.{name} must be a positive finite float, got {v!r}")


def _chol(off: torch.Tensor, log_diag: torch.Tensor) -> torch.Tensor:
    """Lower-triangular Cholesky factor from its strict lower part and log-diagonal."""
    L = torch.tril(off, -1)
    L.diagonal().copy_(torch.exp(log_diag))  # (cheaper than adding torch.diag(...) on small tensors)
    return L


def _log_prob(theta: torch.Tensor, mean: torch.Tensor, L: torch.Tensor) -> torch.Tensor:
    """Gaussian log-density (up to the constant) of the rows of ``theta`` under ``N(mean, L Lᵀ)``."""
    Z = torch.linalg.solve_triangular(L, (theta - mean).T, upper=False)
    return -0.5 * (Z * Z).sum(0) - torch.log(torch.diagonal(L)).sum()


class _BBRL(BlackBoxOptimizer):
    """Shared parts: the Gaussian, sampling, advantage normalisation, the Adam loop."""

    params_cls: type[BBRLParams] = BBRLParams

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any) -> None:
        super().__init__(dim, x0, sigma0, seed)
        self.hp = self.params_cls.for_dim(self.dim, **hyper)
        self.gen = torch.Generator().manual_seed(int(self.rng.integers(2**62)))
        # one flat parameter vector [μ, L's strict lower part (n×n, upper entries unused), log diag L];
        # the gradients are computed in closed form (no autograd graph per step)
        n = self.dim
        self._params = torch.cat(
            [
                torch.tensor(self.x0, dtype=_DT),
                torch.zeros(n * n, dtype=_DT),
                torch.full((n,), math.log(self.sigma0), dtype=_DT),
            ]
        )
        self._adam_m = torch.zeros_like(self._params)
        self._adam_v = torch.zeros_like(self._params)
        self._adam_t = 0
        self._flat = 0  # consecutive tells with constant fitness

    @property
    def _mu(self) -> torch.Tensor:
        return self._params[: self.dim]

    @property
    def _off(self) -> torch.Tensor:
        n = self.dim
        return self._params[n : n + n * n].view(n, n)

    @property
    def _log_diag(self) -> torch.Tensor:
        return self._params[-self.dim :]

    def _adam_step(self, grad: torch.Tensor) -> None:
        """One Adam step (Kingma & Ba 2015; the update of ``torch.optim.Adam``) on the flat parameters."""
        b1, b2 = 0.9, 0.999
        self._adam_t += 1
        self._adam_m.lerp_(grad, 1.0 - b1)
        self._adam_v.mul_(b2).addcmul_(grad, grad, value=1.0 - b2)
        denom = (self._adam_v.sqrt() / math.sqrt(1.0 - b2**self._adam_t)).add_(self.hp.adam_eps)
        self._params.addcdiv_(self._adam_m, denom, value=-self.hp.lr / (1.0 - b1**self._adam_t))

    # -- distribution ------------------------------------------------------------------
    def _L(self) -> torch.Tensor:
        return _chol(self._off, self._log_diag)

    @property
    def mean(self) -> np.ndarray:
        return self._mu.numpy().copy()

    @property
    def cov(self) -> np.ndarray:
        L = self._L().numpy()
        return L @ L.T

    # -- ask / tell ----------------------------------------------------------------------
    def _ask(self) -> np.ndarray:
        with torch.no_grad(), _one_thread():
            Z = torch.randn((self.hp.popsize, self.dim), generator=self.gen, dtype=_DT)
            return (self._mu + Z @ self._L().T).numpy()

    def _tell(self, X: np.ndarray, f: np.ndarray) -> dict[str, Any]:
        with torch.no_grad(), _one_thread():
            return self._tell_impl(X, f)

    def _tell_impl(self, X: np.ndarray, f: np.ndarray) -> dict[str, Any]:
        old_mean, old_cov = self.mean, self.cov
        std = float(np.std(f))
        if not std > 1e-14 * float(np.max(np.abs(f))):  # constant fitness: no information, no update
            self._flat += 1
            return self._diagnostics(old_mean, old_cov, accepted=False, loss=float("nan"))
        self._flat = 0
        adv = torch.from_numpy((f - f.mean()) / std)
        theta = torch.from_numpy(X)
        mu_old, L_old = self._mu.clone(), self._L()
        logp_old = _log_prob(theta, mu_old, L_old)
        self._begin(mu_old, L_old)
        n, mb = X.shape[0], min(self.hp.minibatch, X.shape[0])
        loss = torch.tensor(float("nan"))
        for _ in range(self.hp.epochs):
            idx = torch.randperm(n, generator=self.gen) if mb < n else None
            for start in range(0, n, mb):
                sl = slice(start, start + mb)
                b = (
                    (theta[sl], adv[sl], logp_old[sl])
                    if idx is None
                    else (theta[idx[sl]], adv[idx[sl]], logp_old[idx[sl]])
                )
                L = self._L()
                loss, g_mu, g_L = self._loss_and_grad(L, *b)
                # chain rule to the parameters: strict lower part of L, and log diag (through exp)
                self._adam_step(
                    torch.cat([g_mu, torch.tril(g_L, -1).reshape(-1), torch.diagonal(g_L) * torch.diagonal(L)])
                )
        self._end()
        return self._diagnostics(old_mean, old_cov, accepted=True, loss=float(loss))

    def _diagnostics(self, old_mean: np.ndarray, old_cov: np.ndarray, accepted: bool, loss: float) -> dict[str, Any]:
        new_cov = self.cov
        kl_mean, kl_cov = decoupled_kl(self.mean, new_cov, old_mean, old_cov)
        sd_old, sd_new = np.sqrt(np.diag(old_cov)), np.sqrt(np.diag(new_cov))
        return {
            "model_type": self.name,
            "kl_mean": kl_mean,
            "kl_cov": kl_cov,
            "entropy": self.entropy,
            "step_size_factor": float(np.exp(np.mean(np.log(sd_new / sd_old)))),
            "accepted_mean": accepted,
            "accepted_cov": accepted,
            "loss": loss,
        }

    @property
    def entropy(self) -> float:
        """Entropy of the search distribution, from the Cholesky diagonal (no factorisation of ``cov``)."""
        return 0.5 * self.dim * math.log(2 * math.pi * math.e) + float(self._log_diag.sum())

    def stop(self) -> StopStatus:
        """Base criteria, ``tol_flat_iters`` consecutive constant-fitness batches, largest std below ``tol_std``."""
        base = super().stop()
        if base:
            return base
        if self.hp.tol_flat_iters and self._flat >= self.hp.tol_flat_iters:
            return StopStatus(True, f"tol_flat_iters: {self._flat} consecutive batches with constant fitness")
        max_sd = float(np.sqrt(np.max(np.diag(self.cov))))
        if max_sd < self.hp.tol_std:
            return StopStatus(True, f"tol_std: max standard deviation {max_sd:.3g} < {self.hp.tol_std:g}")
        return StopStatus(False)

    # -- to implement -------------------------------------------------------------------
    def _begin(self, mu_old: torch.Tensor, L_old: torch.Tensor) -> None:
        """Called once per ``tell`` before the epochs with the sampling distribution."""

    def _end(self) -> None:
        """Called once per ``tell`` after the epochs."""

    def _loss_and_grad(
        self, L: torch.Tensor, theta: torch.Tensor, adv: torch.Tensor, logp_old: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Minibatch loss and its gradients with respect to ``μ`` and ``L`` (lower triangle used)."""
        raise NotImplementedError


class BBRLPPO(_BBRL):
    """BBRL-PPO (maximising): clipped importance-ratio surrogate, no critic."""

    name = "bbrl_ppo"
    params_cls = BBRLPPOParams

    def _loss_and_grad(self, L, theta, adv, logp_old):
        """``−mean(min(r A, clip(r, 1 ± ε) A))``.

        ``∇_μ log π = L⁻ᵀz`` and ``∇_L log π = tril(L⁻ᵀ z zᵀ) − diag(1/l)`` with ``z = L⁻¹(θ − μ)``.
        """
        Z = torch.linalg.solve_triangular(L, (theta - self._mu).T, upper=False)  # (n, B)
        logp = -0.5 * (Z * Z).sum(0) - self._log_diag.sum()
        ratio = torch.exp(logp - logp_old)
        clip = self.hp.clip
        loss = -torch.minimum(ratio * adv, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * adv).mean()
        # the unclipped branch is the minimum (and carries the gradient) iff r ≤ 1 + ε for A ≥ 0, r ≥ 1 − ε for A < 0
        active = torch.where(adv >= 0, ratio <= 1.0 + clip, ratio >= 1.0 - clip)
        w = -(active * ratio * adv) / theta.shape[0]  # d loss / d log π of each sample
        Lt = L.T
        g_mu = torch.linalg.solve_triangular(Lt, (Z @ w)[:, None], upper=True)[:, 0]
        g_L = torch.linalg.solve_triangular(Lt, (Z * w) @ Z.T, upper=True)
        g_L.diagonal().sub_(w.sum() / torch.diagonal(L))
        return loss, g_mu, g_L


def _cov_projection_eta(s: np.ndarray, eps: float) -> float:
    """``η ≥ 0`` with ``KL(Σ̃ ‖ Σ_old) = eps`` given the whitened eigenvalues ``s`` of ``Σ``; 0 if inside."""

    def kl(eta: float) -> float:
        st = (eta + 1.0) * s / (eta * s + 1.0)
        return 0.5 * float(np.sum(st - 1.0 - np.log(st)))

    if kl(0.0) <= eps:
        return 0.0
    hi = 1.0
    while kl(hi) > eps:
        hi *= 4.0
        if hi > 1e12:
            return hi
    return float(scipy.optimize.brentq(lambda e: kl(e) - eps, 0.0, hi, xtol=1e-10, rtol=1e-10))


class BBRLTRPL(_BBRL):
    """BBRL-TRPL (maximising): KL projection with decoupled bounds + regression term."""

    name = "bbrl_trpl"
    params_cls = BBRLTRPLParams

    def _begin(self, mu_old: torch.Tensor, L_old: torch.Tensor) -> None:
        self._mu_old, self._L_old = mu_old, L_old
        self._prec_old = torch.cholesky_inverse(L_old)

    def _project(self, mu: torch.Tensor, L: torch.Tensor) -> tuple[torch.Tensor, float, torch.Tensor, float]:
        """Projected mean ``μ̃``, its scale ``c`` (``μ̃ = μ_old + c Δμ``), projected precision ``Λ̃``, and ``η``."""
        hp = self.hp
        d = torch.linalg.solve_triangular(self._L_old, (mu - self._mu_old)[:, None], upper=False)[:, 0]
        maha = 0.5 * float((d * d).sum())
        c = math.sqrt(hp.eps_mean / maha) if maha > hp.eps_mean else 1.0
        mu_p = self._mu_old + c * (mu - self._mu_old)
        B = torch.linalg.solve_triangular(self._L_old, L, upper=False)
        s = torch.linalg.svdvals(B).numpy() ** 2
        eta = _cov_projection_eta(s, hp.eps_cov)
        prec = torch.cholesky_inverse(L)
        if eta > 0.0:
            prec = (eta * self._prec_old + prec) / (eta + 1.0)
        return mu_p, c, prec, eta

    def _loss_and_grad(self, L, theta, adv, logp_old):
        """``−mean(r̃ A) + α KL(π_θ ‖ ⌊π̃⌋)`` with ``r̃`` the ratio of the projected policy; η held constant.

        Gradients: ``∂log π̃/∂μ̃ = Λ̃ d``, ``∂log π̃/∂Λ̃ = ½(Λ̃⁻¹ − d dᵀ)`` (``d = θ − μ̃``), pulled back through
        ``Λ̃ = (η Λ_old + Σ⁻¹)/(η + 1)``, ``Σ = L Lᵀ`` and the mean scaling; the regression term gives
        ``Λ̄(μ − μ̄)`` and ``tril(Λ̄ L) − diag(1/l)``.
        """
        mu, n_b = self._mu, theta.shape[0]
        mu_p, c, prec_p, eta = self._project(mu, L)
        M = torch.linalg.cholesky(prec_p)
        D = theta - mu_p  # (B, n)
        W = D @ M  # rows: Mᵀ d
        logp = -0.5 * (W * W).sum(1) + torch.log(torch.diagonal(M)).sum()
        ratio = torch.exp(logp - logp_old)
        w = ratio * adv / n_b  # d surrogate / d log π̃
        surrogate = (ratio * adv).sum() / n_b
        # surrogate gradients
        g_mup = prec_p @ (D.T @ w)
        G_prec = -0.5 * (D.T * w) @ D + 0.5 * w.sum() * torch.cholesky_inverse(M)
        if c < 1.0:
            delta = mu - self._mu_old
            pd = self._prec_old @ delta
            m = 0.5 * float(delta @ pd)
            g_mu_s = c * g_mup - (c / (2.0 * m)) * pd * float(delta @ g_mup)
        else:
            g_mu_s = g_mup
        P = torch.cholesky_inverse(L)
        G_sigma = -P @ (G_prec / (eta + 1.0)) @ P
        g_L_s = 2.0 * G_sigma @ L
        # regression term KL(π_θ ‖ ⌊π̃⌋) towards the (constant) projection
        ML = M.T @ L
        dm = M.T @ (mu - mu_p)
        kl = 0.5 * (
            (ML * ML).sum() + (dm * dm).sum() - self.dim
            - 2.0 * torch.log(torch.diagonal(M)).sum() - 2.0 * self._log_diag.sum()
        )  # fmt: skip
        g_mu_r = prec_p @ (mu - mu_p)
        g_L_r = prec_p @ L
        g_L_r.diagonal().sub_(1.0 / torch.diagonal(L))
        alpha = self.hp.trust_region_coeff
        return -surrogate + alpha * kl, -g_mu_s + alpha * g_mu_r, -g_L_s + alpha * g_L_r

    def _end(self) -> None:
        with torch.no_grad():
            mu_p, _, prec_p, _ = self._project(self._mu, self._L())
            Lp = torch.linalg.cholesky(torch.cholesky_inverse(torch.linalg.cholesky(prec_p)))
            self._mu.copy_(mu_p)
            self._off.copy_(torch.tril(Lp, -1))
            self._log_diag.copy_(torch.log(torch.diagonal(Lp)))
        del self._mu_old, self._L_old, self._prec_old
