"""BBRL: the closed-form gradients of the PPO and TRPL losses against torch autograd of the same losses."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import registry


def reference_ppo_loss(mu, L, theta, adv, logp_old, clip):
    Z = torch.linalg.solve_triangular(L, (theta - mu).T, upper=False)
    logp = -0.5 * (Z * Z).sum(0) - torch.log(torch.diagonal(L)).sum()
    r = torch.exp(logp - logp_old)
    return -torch.minimum(r * adv, torch.clamp(r, 1 - clip, 1 + clip) * adv).mean()


def reference_trpl_loss(opt, mu, L, theta, adv, logp_old):
    """Projection written directly with autograd (η from the implementation, held constant)."""
    hp, mu_o, L_o = opt.hp, opt._mu_old, opt._L_old
    d = torch.linalg.solve_triangular(L_o, (mu - mu_o)[:, None], upper=False)[:, 0]
    maha = 0.5 * (d * d).sum()
    mu_p = mu_o + torch.sqrt(hp.eps_mean / maha) * (mu - mu_o) if float(maha.detach()) > hp.eps_mean else mu
    _, _, _, eta = opt._project(mu.detach(), L.detach())
    prec = torch.cholesky_inverse(L)
    prec_p = (eta * torch.cholesky_inverse(L_o) + prec) / (eta + 1) if eta > 0 else prec
    M = torch.linalg.cholesky(prec_p)
    W = (theta - mu_p) @ M
    logp = -0.5 * (W * W).sum(1) + torch.log(torch.diagonal(M)).sum()
    surrogate = (torch.exp(logp - logp_old) * adv).mean()
    Md, mud = M.detach(), mu_p.detach()
    ML, dm = Md.T @ L, Md.T @ (mu - mud)
    n = mu.shape[0]
    kl = 0.5 * ((ML * ML).sum() + (dm * dm).sum() - n - 2 * torch.log(torch.diagonal(Md)).sum()
                - 2 * torch.log(torch.diagonal(L)).sum())  # fmt: skip
    return -surrogate + hp.trust_region_coeff * kl


def perturbed_state(name, seed, dim=4, **hyper):
    """An optimizer whose current (μ, L) differ from the sampling distribution (as inside the epochs)."""
    opt = registry.make_optimizer(name, dim, x0=np.zeros(dim), sigma0=0.7, seed=seed, popsize=32, **hyper)
    X = opt.ask()
    rng = np.random.default_rng(seed)
    f = -np.sum((X - 0.3) ** 2, axis=1)
    theta = torch.from_numpy(X)
    adv = torch.from_numpy((f - f.mean()) / f.std())
    from algos.bbrl import _log_prob

    logp_old = _log_prob(theta, opt._mu, opt._L())
    opt._begin(opt._mu.clone(), opt._L())
    opt._mu.add_(torch.from_numpy(rng.normal(0, 0.4, dim)))  # views into the flat parameter vector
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
    _, c, _, eta = opt._project(opt._mu, opt._L())
    assert eta > 0  # the covariance projection is active in this state
    assert (c < 1) == (eps_mean < 1)
