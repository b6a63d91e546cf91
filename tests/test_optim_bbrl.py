"""BBRL: the closed-form gradients of the PPO and TRPL losses against torch autograd of the same losses,
the frame parametrisation (affine invariance) and the rank-based advantages."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import registry
from algos.bbrl import rank_advantages


def reference_ppo_loss(mu, L, theta, adv, logp_old, clip):
    Z = torch.linalg.solve_triangular(L, (theta - mu).T, upper=False)
    logp = -0.5 * (Z * Z).sum(0) - torch.log(torch.diagonal(L)).sum()
    r = torch.exp(logp - logp_old)
    return -torch.minimum(r * adv, torch.clamp(r, 1 - clip, 1 + clip) * adv).mean()


def reference_trpl_loss(opt, mu, L, theta, adv, logp_old):
    """Projection around the frame's N(0, I) written directly with autograd (η from the implementation,
    held constant), through Cholesky factors instead of the implementation's eigendecomposition."""
    hp, n = opt.hp, mu.shape[0]
    maha = 0.5 * (mu * mu).sum()
    mu_p = torch.sqrt(hp.eps_mean / maha) * mu if float(maha.detach()) > hp.eps_mean else mu
    eta = opt._project(mu.detach(), L.detach()).eta
    prec = torch.cholesky_inverse(L)
    prec_p = (eta * torch.eye(n, dtype=L.dtype) + prec) / (eta + 1) if eta > 0 else prec
    M = torch.linalg.cholesky(prec_p)
    W = (theta - mu_p) @ M
    logp = -0.5 * (W * W).sum(1) + torch.log(torch.diagonal(M)).sum()
    surrogate = (torch.exp(logp - logp_old) * adv).mean()
    Md, mud = M.detach(), mu_p.detach()
    ML, dm = Md.T @ L, Md.T @ (mu - mud)
    kl = 0.5 * ((ML * ML).sum() + (dm * dm).sum() - n - 2 * torch.log(torch.diagonal(Md)).sum()
                - 2 * torch.log(torch.diagonal(L)).sum())  # fmt: skip
    return -surrogate + hp.trust_region_coeff * kl


def perturbed_state(name, seed, dim=4, **hyper):
    """Frame samples and an optimizer whose frame parameters (δ, L_δ) differ from (0, I), as inside the epochs."""
    opt = registry.make_optimizer(name, dim, x0=np.zeros(dim), sigma0=0.7, seed=seed, popsize=32, **hyper)
    for _ in range(2):  # leave the initial isotropic distribution
        X = opt.ask()
        opt.tell(X, -np.sum((X - 0.3) ** 2, axis=1))
    X = opt.ask()
    rng = np.random.default_rng(seed)
    theta = torch.linalg.solve_triangular(opt._A, (torch.from_numpy(X) - opt._m).T, upper=False).T.contiguous()
    adv = torch.from_numpy(rank_advantages(-np.sum((X - 0.3) ** 2, axis=1)))
    logp_old = -0.5 * (theta * theta).sum(1)
    opt._mu.add_(torch.from_numpy(0.3 + rng.normal(0, 0.3, dim)))  # views into the flat parameter vector
    opt._off.add_(torch.from_numpy(np.tril(rng.normal(0, 0.2, (dim, dim)), -1)))
    opt._log_diag.add_(torch.from_numpy(rng.normal(0, 0.2, dim)))
    return opt, theta, adv, logp_old


def autograd_grads(loss_fn, opt):
    mu = opt._mu.clone().requires_grad_(True)
    off = opt._off.clone().requires_grad_(True)
    logd = opt._log_diag.clone().requires_grad_(True)
    L = torch.tril(off, -1) + torch.diag(torch.exp(logd))
    loss = loss_fn(mu, L)
    g = torch.autograd.grad(loss, (mu, off, logd))
    return float(loss.detach()), g[0], torch.tril(g[1], -1), g[2]


def closed_form(opt, theta, adv, logp_old):
    L = opt._L()
    loss, g_mu, g_L = opt._loss_and_grad(L, theta, adv, logp_old)
    return float(loss), g_mu, torch.tril(g_L, -1), torch.diagonal(g_L) * torch.diagonal(L)


@pytest.mark.parametrize("seed", range(4))
def test_ppo_closed_form_gradient_matches_autograd(seed):
    opt, theta, adv, logp_old = perturbed_state("bbrl_ppo", seed)
    ref = autograd_grads(lambda mu, L: reference_ppo_loss(mu, L, theta, adv, logp_old, opt.hp.clip), opt)
    got = closed_form(opt, theta, adv, logp_old)
    assert got[0] == pytest.approx(ref[0], rel=1e-10)
    for a, b in zip(got[1:], ref[1:]):
        torch.testing.assert_close(a, b, rtol=1e-8, atol=1e-10)
    assert float(ref[1].abs().sum()) > 0


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("eps_mean", [0.05, 10.0])  # mean projection active / inactive
def test_trpl_closed_form_gradient_matches_autograd(seed, eps_mean):
    opt, theta, adv, logp_old = perturbed_state("bbrl_trpl", seed, eps_mean=eps_mean)
    ref = autograd_grads(lambda mu, L: reference_trpl_loss(opt, mu, L, theta, adv, logp_old), opt)
    got = closed_form(opt, theta, adv, logp_old)
    assert got[0] == pytest.approx(ref[0], rel=1e-9)
    for a, b in zip(got[1:], ref[1:]):
        torch.testing.assert_close(a, b, rtol=1e-7, atol=1e-9)
    pr = opt._project(opt._mu, opt._L())
    assert pr.eta > 0  # the covariance projection is active in this state
    assert (pr.c < 1) == (eps_mean < 1)


@pytest.mark.parametrize("name", ["bbrl_ppo", "bbrl_trpl"])
@pytest.mark.parametrize("advantage", ["rank", "normalised"])
def test_affine_invariance(name, advantage):
    """Optimising f(x) from (x0, σ0) and f((y − b)/c) from (c x0 + b, c σ0) gives the same run, mapped."""
    dim, c, b = 3, 1e-3, np.array([5.0, -2.0, 0.5])
    hyper = {"popsize": 16, "epochs": 20, "advantage": advantage}
    opt = registry.make_optimizer(name, dim, x0=np.ones(dim), sigma0=0.5, seed=5, **hyper)
    mapped = registry.make_optimizer(name, dim, x0=c * np.ones(dim) + b, sigma0=c * 0.5, seed=5, **hyper)
    for _ in range(6):
        X, Y = opt.ask(), mapped.ask()
        np.testing.assert_allclose((Y - b) / c, X, rtol=1e-6, atol=1e-6)
        opt.tell(X, -np.sum(X**2, axis=1))
        mapped.tell(Y, -np.sum(((Y - b) / c) ** 2, axis=1))
    np.testing.assert_allclose((mapped.mean - b) / c, opt.mean, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(mapped.cov / c**2, opt.cov, rtol=1e-6, atol=1e-9)
    assert np.linalg.norm(opt.mean - 1) > 0.01  # the runs moved


def test_rank_advantages():
    f = np.array([3.0, -1.0, 7.0, 0.5, 2.0, 2.0])
    a = rank_advantages(f)
    assert a.mean() == pytest.approx(0.0, abs=1e-12) and a.std() == pytest.approx(1.0)
    order = np.argsort(-f, kind="stable")
    assert np.all(np.diff(a[order]) <= 1e-12)  # better return, larger advantage
    assert a[4] == a[5]  # ties share the utility
    np.testing.assert_allclose(rank_advantages(10 * f + 3), a)  # invariant to monotone transforms
    assert np.sum(a > 0) < np.sum(a < 0)  # truncated: only the best ranks get a positive weight


def test_unknown_advantage_rejected():
    with pytest.raises(ValueError, match="advantage"):
        registry.make_optimizer("bbrl_ppo", 2, advantage="baseline")


@pytest.mark.parametrize("name", ["bbrl_ppo", "bbrl_trpl"])
def test_preset_selects_the_advantage(name):
    # "bbo" (default): rank utilities; "episodic": the paper's normalised return; explicit values win
    assert registry.make_optimizer(name, 3).hp.advantage == "rank"
    episodic = registry.make_optimizer(name, 3, preset="episodic")
    assert episodic.hp.advantage == "normalised" and episodic.hp.popsize == 64
    assert registry.make_optimizer(name, 3, preset="episodic", advantage="rank").hp.advantage == "rank"
    with pytest.raises(ValueError, match="preset"):
        registry.make_optimizer(name, 3, preset="fast")
    # the advantage really differs: same seed and samples, different first update
    a, b = registry.make_optimizer(name, 3, seed=0), registry.make_optimizer(name, 3, seed=0, preset="episodic")
    X = a.ask()
    assert np.array_equal(X, b.ask())
    f = -np.sum(X**2, axis=1)
    a.tell(X, f)
    b.tell(X, f)
    assert not np.allclose(a.mean, b.mean)


@pytest.mark.parametrize("name", ["bbrl_ppo", "bbrl_trpl"])
def test_stops_on_tol_std_after_converging(name):
    opt = registry.make_optimizer(
        name, 2, x0=np.ones(2), sigma0=0.5, seed=0, popsize=16, epochs=20, lr=1e-2, tol_std=1e-5
    )
    while not opt.stop() and opt.evaluations < 100_000:
        X = opt.ask()
        opt.tell(X, -np.sum(X**2, axis=1))
    assert opt.stop().reason.startswith("tol_std"), opt.stop()
    assert np.sum(opt.mean**2) < 1e-8
