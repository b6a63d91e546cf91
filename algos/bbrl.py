"""Black-box reinforcement learning (BBRL) with PPO clipping or trust-region projection layers.

Otto, Celik, Zhou, Zhou, Lioutikov, Neumann (2022), *Deep black-box reinforcement learning with
movement primitives*, CoRL; Otto, Becker, Vien, Ziesche, Neumann (2021), *Differentiable trust
region layers for deep reinforcement learning*, ICLR. Hyper-parameters: thesis Table B.2.

Non-contextual version: the search distribution is one Gaussian ``N(m, A Aᵀ)`` over the parameter
vector with a full lower-triangular Cholesky factor ``A``. Each iteration samples ``popsize`` vectors,
turns the returns into advantages (no critic) and takes ``epochs`` passes of Adam over minibatches of
the samples:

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

Two decisions make both optimizers converge to 1e-8 on the sphere, and PPO on Rosenbrock (measured
budgets in ``tests/test_optim_convergence.py``); they deviate from the paper's absolute parameters
and normalised-return advantages:

* **The policy is optimised in the frame of the sampling distribution.** Inside ``tell`` the
  parameters are ``μ = m + A δ`` and ``L = A L_δ`` with ``L_δ`` lower triangular (strict lower part
  plus log-diagonal), starting from ``δ = 0``, ``L_δ = I``; afterwards ``m ← m + A δ``, ``A ← A L_δ``.
  In the frame the sampling distribution is ``N(0, I)``, so an Adam step of size ``lr`` is a step of
  ``lr`` standard deviations whatever the scale: the update is affine invariant, and ``σ`` can
  contract geometrically (with absolute parameters the mean jittered by ~``lr`` and σ did not
  contract: on the 10-D sphere from ``x0 = 1``, ``σ0 = 1``, PPO had f(mean) 0.13 and max σ 0.59
  after 30 000 evaluations, TRPL f(mean) 1.9e-4). The importance ratio and the KL trust regions are affine
  invariant, so the losses are unchanged; the TRPL projection only becomes simpler (the old
  distribution is ``N(0, I)``, the whitened eigenvalues are those of ``L_δ L_δᵀ``). One Adam state
  persists across iterations (as before); its moments are now frame-relative.
* **Rank-based advantages by default** (``advantage="rank"``; ``preset="episodic"`` keeps the paper's
  normalised return for the thesis's episodic experiments): the utilities of xNES
  (``max(0, ln(λ/2 + 1) − ln k)``, centred), standardised to unit variance. With the normalised
  return (``advantage="normalised"``, the paper's choice) the surrogate has no force that widens the
  distribution on a slope (for a linear return ``E[A (z² − 1)] = 0``), so σ only shrinks: PPO
  stalls on the sphere (f(mean) 0.09 after 30 000 evaluations from ``x0 = 1``, ``σ0 = 1``) and on
  Rosenbrock, TRPL is slower on Rosenbrock. The truncated rank weights widen σ along a slope (the
  best samples lie far out), as in xNES/CMA-ES.

TRPL with the Table B.2 steps (``preset="episodic"``) reaches 1e-8 on the 10-D sphere but not on the
10-D Rosenbrock in a practical budget (its mean moves ≲ 0.03 standard deviations per coordinate and
iteration while 100 epochs on the same samples shrink σ at the full covariance bound); the ``bbo``
preset therefore runs TRPL with 10 epochs at lr 1e-2, which reaches 1e-8 on both.

torch is imported by this module only (``import algos`` stays torch-free); all computations are
float64 on small tensors; sampling uses a ``torch.Generator`` seeded from the constructor seed.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import scipy.optimize
import torch

from algos.base import BlackBoxOptimizer, StopStatus
from algos.common.checks import check_hyper, positive_int
from algos.common.diagnostics import Diagnostics
from algos.common.gaussian import decoupled_kl
from algos.common.ranking import xnes_utilities

_DT = torch.float64
ADVANTAGES = ("rank", "normalised")
PRESETS = ("bbo", "episodic")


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
    """Shared BBRL hyper-parameters (Table B.2; they do not depend on the dimension).

    ``preset``: ``"bbo"`` (default, as for the MORE family) or ``"episodic"`` (the thesis's episodic-RL
    experiments). It selects the default ``advantage``: ``"rank"`` (xNES utilities standardised)
    under ``"bbo"``, ``"normalised"`` (the paper's standardised return) under ``"episodic"``, and for
    TRPL its steps (:meth:`BBRLTRPLParams.preset_defaults`); explicit values win. See the module
    docstring.
    """

    popsize: int = 64
    epochs: int = 100
    minibatch: int = 64
    lr: float = 1e-3
    adam_eps: float = 1e-8
    tol_std: float = 1e-12
    tol_flat_iters: int = 10
    advantage: str = "rank"
    preset: str = "bbo"

    @classmethod
    def create(cls, dim: int, **overrides: Any):
        """Defaults (Table B.2; ``advantage`` from the preset), overridden by ``overrides``; unknown names
        raise ``TypeError``."""
        check_hyper(cls, overrides)
        preset = overrides.get("preset", "bbo")
        if preset not in PRESETS:
            raise ValueError(f"{cls.__name__}.preset must be one of {PRESETS}, got {preset!r}")
        for name, value in cls.preset_defaults(preset).items():
            overrides.setdefault(name, value)
        return cls(**overrides)

    @classmethod
    def preset_defaults(cls, preset: str) -> dict[str, Any]:
        """Fields a preset sets (explicit overrides win): the advantage (``bbo``: ranks; ``episodic``:
        the paper's normalised return); the other fields keep their Table B.2 values."""
        return {"advantage": "rank" if preset == "bbo" else "normalised"}

    def __post_init__(self) -> None:
        for name in ("popsize", "epochs", "minibatch"):
            positive_int(f"{type(self).__name__}.{name}", getattr(self, name), 2 if name == "popsize" else 1)
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"{type(self).__name__}.lr must be a positive finite float, got {self.lr!r}")
        if self.advantage not in ADVANTAGES:
            raise ValueError(f"{type(self).__name__}.advantage must be one of {ADVANTAGES}, got {self.advantage!r}")


@dataclass(frozen=True)
class BBRLPPOParams(BBRLParams):
    """BBRL-PPO: importance-ratio clip 0.2, lr 1e-3."""

    clip: float = 0.2


@dataclass(frozen=True)
class BBRLTRPLParams(BBRLParams):
    """BBRL-TRPL: ε_μ = 0.05, ε_Σ = 0.005, lr 3e-4, regression coefficient α = 1 (``preset="bbo"``, the
    default of :meth:`create`: 10 epochs at lr 1e-2, see :meth:`preset_defaults`)."""

    lr: float = 3e-4
    eps_mean: float = 0.05
    eps_cov: float = 0.005
    trust_region_coeff: float = 1.0

    @classmethod
    def preset_defaults(cls, preset: str) -> dict[str, Any]:
        """As for PPO, and under ``bbo`` also 10 epochs at lr 1e-2 instead of Table B.2's 100 at 3e-4.

        With Table B.2's 100 epochs on the same 64 samples the surrogate is over-fitted: every
        iteration uses the whole covariance bound to shrink σ while the mean, limited by lr 3e-4,
        moves ≲ 0.03 standard deviations, and on the 10-D Rosenbrock σ collapses long before the
        valley is followed (f(mean) 4.1 after 32 000 evaluations). With 10 epochs at lr 1e-2 the mean
        keeps up and TRPL reaches 1e-8 (measured budgets in ``tests/test_optim_convergence.py``).
        """
        out = super().preset_defaults(preset)
        if preset == "bbo":
            out.update(epochs=10, lr=1e-2)
        return out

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


def rank_advantages(f: np.ndarray) -> np.ndarray:
    """xNES utilities of the ranks of ``f`` (higher is better), centred and scaled to unit variance.

    Tied values share the mean utility of their ranks.
    """
    lam = f.size
    u = xnes_utilities(lam)
    order = np.argsort(-f, kind="stable")
    _, group, counts = np.unique(-f[order], return_inverse=True, return_counts=True)
    u = (np.bincount(group, weights=u) / counts)[group]  # ties: the mean utility of the group
    a = np.empty(lam)
    a[order] = u
    return a / a.std()


class _BBRL(BlackBoxOptimizer):
    """Shared parts: the Gaussian, sampling, advantages, the frame and the Adam loop."""

    params_cls: type[BBRLParams] = BBRLParams

    def __init__(self, dim: int, x0: Any = None, sigma0: float = 1.0, seed: int | None = None, **hyper: Any) -> None:
        super().__init__(dim, x0, sigma0, seed)
        self.hp = self.params_cls.create(self.dim, **hyper)
        self.gen = torch.Generator().manual_seed(int(self.rng.integers(2**62)))
        n = self.dim
        # the search distribution N(m, A Aᵀ) (A lower triangular, positive diagonal)
        self._m = torch.tensor(self.x0, dtype=_DT)
        self._A = torch.eye(n, dtype=_DT) * self.sigma0
        # the policy optimised inside tell, in the frame of the sampling distribution: μ = m + A δ,
        # L = A L_δ; one flat vector [δ, L_δ's strict lower part (n×n, upper entries unused),
        # log diag L_δ], zero (δ = 0, L_δ = I) outside tell; closed-form gradients (no autograd)
        self._params = torch.zeros(n + n * n + n, dtype=_DT)
        self._adam_m = torch.zeros_like(self._params)
        self._adam_v = torch.zeros_like(self._params)
        self._adam_t = 0
        self._flat = 0  # consecutive tells with constant fitness

    @property
    def _mu(self) -> torch.Tensor:
        """``δ``, the frame mean."""
        return self._params[: self.dim]

    @property
    def _off(self) -> torch.Tensor:
        n = self.dim
        return self._params[n : n + n * n].view(n, n)

    @property
    def _log_diag(self) -> torch.Tensor:
        return self._params[-self.dim :]

    def _L(self) -> torch.Tensor:
        """``L_δ``, the frame Cholesky factor (``I`` outside ``tell``)."""
        return _chol(self._off, self._log_diag)

    def _adam_step(self, grad: torch.Tensor) -> None:
        """One Adam step (Kingma & Ba 2015; the update of ``torch.optim.Adam``) on the flat parameters."""
        b1, b2 = 0.9, 0.999
        self._adam_t += 1
        self._adam_m.lerp_(grad, 1.0 - b1)
        self._adam_v.mul_(b2).addcmul_(grad, grad, value=1.0 - b2)
        denom = (self._adam_v.sqrt() / math.sqrt(1.0 - b2**self._adam_t)).add_(self.hp.adam_eps)
        self._params.addcdiv_(self._adam_m, denom, value=-self.hp.lr / (1.0 - b1**self._adam_t))

    # -- distribution ------------------------------------------------------------------
    @property
    def mean(self) -> np.ndarray:
        return self._m.numpy().copy()

    @property
    def cov(self) -> np.ndarray:
        A = self._A.numpy()
        return A @ A.T

    # -- ask / tell ----------------------------------------------------------------------
    def _ask(self) -> np.ndarray:
        with torch.no_grad(), _one_thread():
            Z = torch.randn((self.hp.popsize, self.dim), generator=self.gen, dtype=_DT)
            return (self._m + Z @ self._A.T).numpy()

    def _tell(self, X: np.ndarray, f: np.ndarray) -> Diagnostics:
        with torch.no_grad(), _one_thread():
            return self._tell_impl(X, f)

    def _advantages(self, f: np.ndarray) -> torch.Tensor:
        if self.hp.advantage == "rank":
            return torch.from_numpy(rank_advantages(f))
        return torch.from_numpy((f - f.mean()) / np.std(f))

    def _tell_impl(self, X: np.ndarray, f: np.ndarray) -> Diagnostics:
        old_mean, old_cov = self.mean, self.cov
        if not float(np.std(f)) > 1e-14 * float(np.max(np.abs(f))):  # constant fitness: no information
            self._flat += 1
            return self._diagnostics(old_mean, old_cov, accepted=False, loss=float("nan"))
        self._flat = 0
        adv = self._advantages(f)
        # the samples in the frame, where the sampling distribution is N(0, I)
        Z = torch.linalg.solve_triangular(self._A, (torch.from_numpy(X) - self._m).T, upper=False).T.contiguous()
        logp_old = -0.5 * (Z * Z).sum(1)
        n, mb = X.shape[0], min(self.hp.minibatch, X.shape[0])
        loss = torch.tensor(float("nan"))
        for _ in range(self.hp.epochs):
            idx = torch.randperm(n, generator=self.gen) if mb < n else None
            for start in range(0, n, mb):
                sl = slice(start, start + mb)
                b = (Z[sl], adv[sl], logp_old[sl]) if idx is None else (Z[idx[sl]], adv[idx[sl]], logp_old[idx[sl]])
                L = self._L()
                loss, g_mu, g_L = self._loss_and_grad(L, *b)
                # chain rule to the parameters: strict lower part of L, and log diag (through exp)
                self._adam_step(
                    torch.cat([g_mu, torch.tril(g_L, -1).reshape(-1), torch.diagonal(g_L) * torch.diagonal(L)])
                )
        self._end()
        # back from the frame: m ← m + A δ, A ← A L_δ (lower triangular with positive diagonal)
        self._m = self._m + self._A @ self._mu
        self._A = self._A @ self._L()
        self._params.zero_()
        return self._diagnostics(old_mean, old_cov, accepted=True, loss=float(loss))

    def _diagnostics(self, old_mean: np.ndarray, old_cov: np.ndarray, accepted: bool, loss: float) -> Diagnostics:
        new_cov = self.cov
        kl_mean, kl_cov = decoupled_kl(self.mean, new_cov, old_mean, old_cov)
        sd_old, sd_new = np.sqrt(np.diag(old_cov)), np.sqrt(np.diag(new_cov))
        return Diagnostics(
            model_type=self.name,
            kl_mean=kl_mean,
            kl_cov=kl_cov,
            entropy=self.entropy,
            step_size_factor=float(np.exp(np.mean(np.log(sd_new / sd_old)))),
            accepted_mean=accepted,
            accepted_cov=accepted,
            extra={"loss": loss},
        )

    @property
    def entropy(self) -> float:
        """Entropy of the search distribution, from the Cholesky diagonal (no factorisation of ``cov``)."""
        return 0.5 * self.dim * math.log(2 * math.pi * math.e) + float(torch.log(torch.diagonal(self._A)).sum())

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
    def _end(self) -> None:
        """Called once per ``tell`` after the epochs, before leaving the frame."""

    def _loss_and_grad(
        self, L: torch.Tensor, theta: torch.Tensor, adv: torch.Tensor, logp_old: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Minibatch loss and its gradients with respect to ``δ`` and ``L_δ`` (lower triangle used).

        ``theta`` are frame samples (``N(0, I)`` under the sampling distribution), ``logp_old``
        their ``−½|z|²``.
        """
        raise NotImplementedError


class BBRLPPO(_BBRL):
    """BBRL-PPO (maximising): clipped importance-ratio surrogate, no critic."""

    name = "bbrl_ppo"
    params_cls = BBRLPPOParams

    def _loss_and_grad(self, L, theta, adv, logp_old):
        """``−mean(min(r A, clip(r, 1 ± ε) A))``.

        ``∇_δ log π = L⁻ᵀz`` and ``∇_L log π = tril(L⁻ᵀ z zᵀ) − diag(1/l)`` with ``z = L⁻¹(θ − δ)``. The
        unclipped branch is the minimum (and carries the gradient) iff ``sign(A)(r − 1) ≤ ε``.
        """
        clip, n_b = self.hp.clip, theta.shape[0]
        Z = torch.linalg.solve_triangular(L, (theta - self._mu).T, upper=False)  # (n, B)
        ratio = torch.exp(-0.5 * (Z * Z).sum(0) - self._log_diag.sum() - logp_old)
        rA = ratio * adv
        active = torch.sign(adv) * (ratio - 1.0) <= clip
        loss = -torch.where(active, rA, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * adv).sum() / n_b
        w = rA * active / (-n_b)  # d loss / d log π of each sample
        Lt = L.T
        g_mu = torch.linalg.solve_triangular(Lt, (Z @ w)[:, None], upper=True)[:, 0]
        g_L = torch.linalg.solve_triangular(Lt, (Z * w) @ Z.T, upper=True)
        g_L.diagonal().sub_(w.sum() / torch.diagonal(L))
        return loss, g_mu, g_L


def _cov_projection_t(s: np.ndarray, eps: float) -> float:
    """``t = 1/(η + 1) ∈ (0, 1]`` with ``KL(Σ̃ ‖ Σ_old) = eps`` given the whitened eigenvalues ``s``; 1 if inside.

    With ``a = 1/s − 1`` the projected whitened precisions are ``1 + t a``, so
    ``KL(t) = ½ Σ (1/(1 + t a) − 1 + log(1 + t a))``, increasing from 0 at ``t = 0``, and ``KL ≈ ¼ t² Σ a²``
    for small ``t``: Newton's method on ``√KL(t) = √eps`` (nearly linear in ``t``) converges in a few
    steps; Brent's method is the fallback.
    """
    a = 1.0 / s - 1.0

    def kl_and_q(t: float) -> tuple[float, np.ndarray]:
        q = 1.0 + t * a
        return 0.5 * float(np.sum(1.0 / q - 1.0 + np.log(q))), q

    def kl(t: float) -> float:
        return kl_and_q(t)[0]

    if kl(1.0) <= eps:
        return 1.0
    root = math.sqrt(eps)
    t = min(1.0, root / math.sqrt(0.25 * float(a @ a)))
    for _ in range(30):
        k, q = kl_and_q(t)
        dk = 0.5 * t * float(np.sum((a / q) ** 2))
        if not (k > 0.0 and dk > 0.0):
            break
        step = (math.sqrt(k) - root) * 2.0 * math.sqrt(k) / dk
        t_new = min(1.0, max(0.5 * t, t - step))
        if abs(t_new - t) <= 1e-13 * t:
            return t_new
        t = t_new
    return float(scipy.optimize.brentq(lambda x: kl(x) - eps, 0.0, 1.0, xtol=1e-15, rtol=1e-12))


def _cov_projection_eta(s: np.ndarray, eps: float) -> float:
    """``η ≥ 0`` with ``KL(Σ̃ ‖ Σ_old) = eps`` given the whitened eigenvalues ``s`` of ``Σ``; 0 if inside."""
    return 1.0 / _cov_projection_t(s, eps) - 1.0


class _Projection(NamedTuple):
    """The projected frame policy: mean ``μ̃ = c δ``, ``η``, and ``Λ̃ = U diag(p) Uᵀ`` (``Σ = U diag(s) Uᵀ``)."""

    mu: torch.Tensor
    c: float
    eta: float
    U: torch.Tensor
    s: torch.Tensor
    p: torch.Tensor


class BBRLTRPL(_BBRL):
    """BBRL-TRPL (maximising): KL projection with decoupled bounds + regression term."""

    name = "bbrl_trpl"
    params_cls = BBRLTRPLParams

    def _project(self, mu: torch.Tensor, L: torch.Tensor) -> _Projection:
        """The projection of ``N(δ, L Lᵀ)`` onto the trust region around the frame's ``N(0, I)``.

        Mean: ``μ̃ = c δ`` with ``c = min(1, √(ε_μ / ½|δ|²))``. Covariance: the whitened eigenvalues are
        those of ``Σ = L Lᵀ = U diag(s) Uᵀ``, and ``Λ̃ = (η I + Σ⁻¹)/(η + 1) = U diag(p) Uᵀ`` with
        ``p = (η + 1/s)/(η + 1)``, so one symmetric eigendecomposition gives everything.
        """
        hp = self.hp
        maha = 0.5 * float((mu * mu).sum())
        c = math.sqrt(hp.eps_mean / maha) if maha > hp.eps_mean else 1.0
        s, U = torch.linalg.eigh(L @ L.T)
        t = _cov_projection_t(s.numpy(), hp.eps_cov)
        p = 1.0 + t * (1.0 / s - 1.0)  # = (η + 1/s)/(η + 1)
        return _Projection(c * mu, c, 1.0 / t - 1.0, U, s, p)

    def _loss_and_grad(self, L, theta, adv, logp_old):
        """``−mean(r̃ A) + α KL(π_θ ‖ ⌊π̃⌋)`` with ``r̃`` the ratio of the projected policy; η held constant.

        Gradients: ``∂log π̃/∂μ̃ = Λ̃ d``, ``∂log π̃/∂Λ̃ = ½(Λ̃⁻¹ − d dᵀ)`` (``d = θ − μ̃``), pulled back through
        ``Λ̃ = (η I + Σ⁻¹)/(η + 1)``, ``Σ = L Lᵀ`` and the mean scaling (all in the eigenbasis ``U`` of ``Σ``);
        the regression term gives ``Λ̄(δ − δ̄)`` and ``tril(Λ̄ L) − diag(1/l)``.
        """
        mu, n_b = self._mu, theta.shape[0]
        pr = self._project(mu, L)
        U, s, p, eta = pr.U, pr.s, pr.p, pr.eta
        DU = (theta - pr.mu) @ U  # (B, n): the rows Uᵀ d
        log_p = torch.log(p).sum()
        logp = -0.5 * (DU * DU * p).sum(1) + 0.5 * log_p
        ratio = torch.exp(logp - logp_old)
        w = ratio * adv / n_b  # d surrogate / d log π̃
        surrogate = w.sum()
        # surrogate gradients
        g_mup = U @ (p * (DU.T @ w))
        if pr.c < 1.0:
            m = 0.5 * float(mu @ mu)
            g_mu_s = pr.c * g_mup - (pr.c / (2.0 * m)) * mu * float(mu @ g_mup)
        else:
            g_mu_s = g_mup
        G = -0.5 * (DU.T * w) @ DU  # Uᵀ (∂/∂Λ̃) U
        G.diagonal().add_(0.5 * w.sum() / p)
        # ∂/∂Σ = −Σ⁻¹ (∂/∂Λ̃) Σ⁻¹ / (η + 1), and ∂/∂L = 2 (∂/∂Σ) L
        inv_s = 1.0 / s
        g_L_s = (U @ ((-2.0 / (eta + 1.0)) * inv_s[:, None] * G * inv_s[None, :]) @ U.T) @ L
        # regression term KL(π_θ ‖ ⌊π̃⌋) towards the (constant) projection
        dm = U.T @ (mu - pr.mu)
        kl = 0.5 * ((p * s).sum() + (p * dm * dm).sum() - self.dim - log_p - 2.0 * self._log_diag.sum())
        prec_p = (U * p) @ U.T
        g_mu_r = prec_p @ (mu - pr.mu)
        g_L_r = prec_p @ L
        g_L_r.diagonal().sub_(1.0 / torch.diagonal(L))
        alpha = self.hp.trust_region_coeff
        return -surrogate + alpha * kl, -g_mu_s + alpha * g_mu_r, -g_L_s + alpha * g_L_r

    def _end(self) -> None:
        """Set the frame parameters to their projection (so the accepted update satisfies both bounds)."""
        pr = self._project(self._mu, self._L())
        Lp = torch.linalg.cholesky((pr.U / pr.p) @ pr.U.T)
        self._mu.copy_(pr.mu)
        self._off.copy_(torch.tril(Lp, -1))
        self._log_diag.copy_(torch.log(torch.diagonal(Lp)))
