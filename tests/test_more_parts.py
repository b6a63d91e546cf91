"""Each part of the MORE family against its formula (thesis 5.2–5.4, Appendix B)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from algos.common.gaussian import Gaussian, chol_from_sqrt, entropy_from_chol, gaussian_kl, kl_cov_part, kl_mean_part
from algos.more.buffer import SampleBuffer
from algos.more.duals import Spectrum, cov_dual, mean_dual, solve_cov, solve_joint, solve_mean
from algos.more.normalization import Whitening, excess_kurtosis, robust_normalize, standardize_targets
from algos.more.stepsize import DESIRED_ANGLE, EvolutionPath, desired_length
from algos.more.surrogate import (
    SurrogateConfig,
    fit_surrogate,
    n_parameters,
    quadratic_features,
    select_model_kind,
    weights_to_model,
)


def random_spd(rng: np.random.Generator, n: int, cond: float = 10.0) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.logspace(0, math.log10(cond), n)) @ Q.T


def quad(X: np.ndarray, A: np.ndarray, a: np.ndarray, a0: float) -> np.ndarray:
    return -0.5 * np.einsum("ij,jk,ik->i", X, A, X) + X @ a + a0


# ------------------------------------------------------------------------------ gaussian
def test_kl_and_entropy_match_dense_formulas():
    rng = np.random.default_rng(0)
    n = 5
    S1, S2 = random_spd(rng, n), random_spd(rng, n, 100.0)
    m1, m2 = rng.standard_normal(n), rng.standard_normal(n)
    L1, L2 = np.linalg.cholesky(S1), np.linalg.cholesky(S2)
    P2 = np.linalg.inv(S2)
    dm = m2 - m1
    kl = 0.5 * (np.trace(P2 @ S1) + dm @ P2 @ dm - n + np.linalg.slogdet(S2)[1] - np.linalg.slogdet(S1)[1])
    assert gaussian_kl(m1, L1, m2, L2) == pytest.approx(kl, rel=1e-10)
    assert kl_mean_part(m1, m2, L2) == pytest.approx(0.5 * dm @ P2 @ dm, rel=1e-10)
    assert kl_cov_part(L1, L1) == pytest.approx(0.0, abs=1e-12)
    assert entropy_from_chol(L1) == pytest.approx(0.5 * np.linalg.slogdet(2 * np.pi * np.e * S1)[1], rel=1e-12)


def test_sampling_is_seeded_and_has_the_right_moments():
    rng = np.random.default_rng(1)
    S = random_spd(rng, 3)
    g = Gaussian(np.array([1.0, -2.0, 0.5]), np.linalg.cholesky(S))
    X1 = g.sample(np.random.default_rng(7), 20000)
    X2 = g.sample(np.random.default_rng(7), 20000)
    np.testing.assert_array_equal(X1, X2)
    np.testing.assert_allclose(X1.mean(0), g.mean, atol=0.05)
    np.testing.assert_allclose(np.cov(X1.T), S, atol=0.1 * np.abs(S).max())
    np.testing.assert_allclose(g.to_frame(g.mean[None] + g.chol @ np.ones(3))[0], np.ones(3), atol=1e-12)


def test_chol_from_sqrt_is_the_cholesky_factor():
    rng = np.random.default_rng(2)
    B = rng.standard_normal((6, 6))
    L = chol_from_sqrt(B)
    np.testing.assert_allclose(L, np.linalg.cholesky(B @ B.T), rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------------------ buffer
def test_buffer_is_fifo_and_keeps_order():
    buf = SampleBuffer(2, 5)
    for k in range(4):
        buf.add(np.full((2, 2), k), np.array([k, k + 0.5]))
    X, y = buf.data()
    assert len(buf) == 5
    np.testing.assert_array_equal(y, [1.5, 2, 2.5, 3, 3.5])  # oldest three were evicted
    np.testing.assert_array_equal(X[:, 0], [1, 2, 2, 3, 3])
    buf.add(np.arange(14.0).reshape(7, 2), np.arange(7.0))  # bigger than the capacity
    np.testing.assert_array_equal(buf.data()[1], [2, 3, 4, 5, 6])
    with pytest.raises(ValueError, match="expected X"):
        buf.add(np.zeros((2, 3)), np.zeros(2))


# ------------------------------------------------------------------------------ whitening
@pytest.mark.parametrize("structure", ["full", "block", "diag"])
def test_whitening_round_trip_and_moments(structure):
    rng = np.random.default_rng(3)
    n = 4
    X = rng.standard_normal((200, n)) @ np.linalg.cholesky(random_spd(rng, n, 1e4)).T * 1e-6 + 3.0
    wh = Whitening.fit(X, structure, blocks=[2, 2])
    Xw = wh.transform(X)
    np.testing.assert_allclose(wh.inverse(Xw), X, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(Xw.mean(0), 0.0, atol=1e-9)
    cov = Xw.T @ Xw / X.shape[0]
    if structure == "full":
        np.testing.assert_allclose(cov, np.eye(n), atol=1e-8)
    else:
        np.testing.assert_allclose(np.diag(cov), 1.0, atol=1e-8)
    if structure == "block":
        assert np.all(wh.C[:2, 2:] == 0) and np.all(wh.C[2:, :2] == 0)
        np.testing.assert_allclose(cov[:2, :2], np.eye(2), atol=1e-8)


def test_whitening_back_transformation_is_exact():
    rng = np.random.default_rng(4)
    n = 3
    X = rng.standard_normal((50, n)) * [1.0, 10.0, 0.1] + [1, 2, 3]
    wh = Whitening.fit(X)
    A_w, a_w, c_w = random_spd(rng, n), rng.standard_normal(n), 0.7
    A, a, a0 = wh.pullback(A_w, a_w, c_w, np.eye(n), np.zeros(n))
    Z = rng.standard_normal((10, n)) * 5
    np.testing.assert_allclose(quad(Z, A, a, a0), quad(wh.transform(Z), A_w, a_w, c_w), rtol=1e-10)
    # the thesis formulas of 5.4.3.1 for A and a
    Ci = np.linalg.inv(wh.C)
    np.testing.assert_allclose(A, Ci.T @ A_w @ Ci, rtol=1e-10)
    np.testing.assert_allclose(a, A @ wh.shift + Ci.T @ a_w, rtol=1e-10)


# ------------------------------------------------------------------------------ targets
def test_standardize_targets():
    y = np.array([1.0, 2.0, 3.0, 10.0])
    z = standardize_targets(y)
    assert z.mean() == pytest.approx(0, abs=1e-12) and z.std() == pytest.approx(1)
    np.testing.assert_array_equal(standardize_targets(np.full(4, 3.0)), np.zeros(4))


def test_robust_normalize_single_outlier_by_hand():
    # One huge outlier among 20 points: it lies beyond v_clip; the rest is uniform-like (excess kurtosis
    # about -1.2 < 0.55), so there is no recursion and the outlier is clipped to the largest inlier.
    y = np.r_[np.arange(1.0, 20.0), 1e6]
    z = (y - y.mean()) / y.std()
    expected = np.r_[z[:19], z[18]]
    np.testing.assert_allclose(robust_normalize(y), expected, rtol=1e-12)


def fig_5_4_data(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fig. 5.4: 100 points, y = −½xᵀx, x ~ N(0, I₂); 20 random targets get N(0, 10²) noise."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((100, 2))
    clean = -0.5 * np.sum(X * X, axis=1)
    y = clean.copy()
    noisy = rng.choice(100, 20, replace=False)
    y[noisy] += 10.0 * rng.standard_normal(20)
    return X, clean, y


@pytest.mark.parametrize("seed", range(5))
def test_robust_normalize_on_fig_5_4(seed):
    X, clean, y = fig_5_4_data(seed)
    out = robust_normalize(y, v_clip=3.0, kurtosis_threshold=0.55)
    # ranks are preserved (a non-decreasing map) and the outliers are clipped onto the inlier range
    order = np.argsort(y, kind="stable")
    assert np.all(np.diff(out[order]) >= -1e-12)
    z = (y - y.mean()) / y.std()
    outside = np.abs(z) >= 3.0
    assert np.all((out[outside] == out.max()) | (out[outside] == out.min()))
    # the kept values are spread out: their excess kurtosis is below the threshold or at least
    # much lower than after plain standardisation (which the outliers dominate)
    kept = out[(out > out.min()) & (out < out.max())]
    assert excess_kurtosis(kept) < max(0.55, excess_kurtosis(z[~outside]))
    # and the normalised targets track the clean objective better than plain standardisation
    r_robust = np.corrcoef(out, clean)[0, 1]
    r_standard = np.corrcoef(standardize_targets(y), clean)[0, 1]
    assert r_robust > r_standard


def test_robust_normalize_recurses_when_inliers_are_peaked():
    # a peaked inlier distribution (Laplace, excess kurtosis 3) plus outliers forces recursion, so
    # the result differs from a single standardise-and-clip pass
    rng = np.random.default_rng(5)
    y = np.r_[rng.laplace(size=200), [60.0, -80.0, 120.0]]
    z = (y - y.mean()) / y.std()
    inside = np.abs(z) < 3
    one_pass = np.clip(z, z[inside].min(), z[inside].max())
    assert excess_kurtosis(z[inside]) > 0.55
    assert not np.allclose(robust_normalize(y), one_pass)


def _algorithm_1_literal(y: np.ndarray, v_clip: float, threshold: float, depth: int = 64) -> np.ndarray:
    """Algorithm 1 (Appendix B.2) written as the thesis states it: recursive, on boolean masks."""
    c = y - y.mean()
    sigma = float(np.sqrt(np.mean(c * c)))
    if not sigma > 0:
        return np.zeros_like(y)
    y = c / sigma
    inside = np.abs(y) < v_clip
    S = y[inside]
    if S.size < 2:
        return y
    if depth > 0 and abs(sigma - 1.0) > 1e-3 and excess_kurtosis(S) > threshold:
        S = _algorithm_1_literal(S, v_clip, threshold, depth - 1)
        y[inside] = S
    return np.clip(y, S.min(), S.max())


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 300),
    family=st.sampled_from(["normal", "laplace", "cauchy", "outliers", "rounded"]),
    v_clip=st.floats(1.5, 5.0),
    threshold=st.floats(-1.0, 3.0),
)
def test_robust_normalize_equals_the_literal_algorithm(seed, n, family, v_clip, threshold):
    # the implementation works on runs of one sorted copy; it must agree with the recursion on masks
    rng = np.random.default_rng(seed)
    y = {
        "normal": lambda: rng.standard_normal(n),
        "laplace": lambda: rng.laplace(size=n) * 10 ** rng.uniform(-6, 6),
        "cauchy": lambda: rng.standard_cauchy(n),
        "outliers": lambda: np.r_[rng.standard_normal(n), 1e3 * rng.standard_normal(3)],
        "rounded": lambda: np.round(rng.standard_normal(n), 1),
    }[family]()
    expected = _algorithm_1_literal(y.copy(), v_clip, threshold)
    np.testing.assert_allclose(robust_normalize(y, v_clip, threshold), expected, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------------------ surrogate
def test_model_complexity_thresholds():
    n = 10
    assert select_model_kind(12, n) is None  # 1.1·11 = 12.1
    assert select_model_kind(13, n) == "linear"
    assert select_model_kind(23, n) == "linear"  # 1.1·21 = 23.1
    assert select_model_kind(24, n) == "diag"
    assert select_model_kind(72, n) == "diag"  # 1.1·66 = 72.6
    assert select_model_kind(73, n) == "full"
    assert select_model_kind(10**6, n, "diag") == "diag"
    assert n_parameters(n, "full") == 1 + n * (n + 3) // 2
    # Table 6.1: 4 agents × 15 parameters: lin 61, diag 121, block 541, full 1891
    assert [n_parameters(60, k, [15] * 4) for k in ("linear", "diag", "block", "full")] == [61, 121, 541, 1891]


def test_feature_layout_matches_weights_to_model():
    rng = np.random.default_rng(6)
    n = 4
    A, a = random_spd(rng, n) - 0.5 * np.eye(n), rng.standard_normal(n)
    iu = np.triu_indices(n)
    w_quad = np.where(iu[0] == iu[1], -0.5 * A[iu], -A[iu])
    A2, a2 = weights_to_model(np.r_[a, w_quad], n, "full")
    np.testing.assert_allclose(A2, A)
    X = rng.standard_normal((7, n))
    np.testing.assert_allclose(quadratic_features(X, "full") @ np.r_[a, w_quad], quad(X, A, a, 0.0), rtol=1e-12)


@pytest.mark.parametrize("kind,blocks", [("full", None), ("diag", None), ("block", [2, 3]), ("linear", None)])
@pytest.mark.parametrize("whiten", [True, False])
def test_surrogate_recovers_an_exact_quadratic(kind, blocks, whiten):
    rng = np.random.default_rng(7)
    n = 5
    A = rng.standard_normal((n, n))
    A = A + A.T  # indefinite on purpose
    if kind == "diag":
        A = np.diag(np.diag(A))
    elif kind == "block":
        A[:2, 2:] = A[2:, :2] = 0.0
    elif kind == "linear":
        A = np.zeros((n, n))
    a, a0 = rng.standard_normal(n), 1.3
    X = rng.standard_normal((60, n)) * 0.3 + 2.0
    y = quad(X, A, a, a0)
    cfg = SurrogateConfig(whiten=whiten, target_normalization="none", ridge=0.0, prior_weight=0.0)
    model = fit_surrogate(X, y, kind, cfg, blocks)
    A_hat, a_hat, a0_hat = model.original()
    np.testing.assert_allclose(A_hat, A, atol=1e-6)
    np.testing.assert_allclose(a_hat, a, atol=1e-6)
    assert a0_hat == pytest.approx(a0, abs=1e-5)
    np.testing.assert_allclose(model(X), y, atol=1e-6)
    if kind == "block":
        assert np.all(A_hat[:2, 2:] == 0.0)


def test_surrogate_with_normalised_targets_is_an_affine_image():
    rng = np.random.default_rng(8)
    n = 3
    A, a = random_spd(rng, n), rng.standard_normal(n)
    X = rng.standard_normal((40, n))
    y = quad(X, A, a, 0.0) * 1e6 + 5e7  # huge scale and offset
    model = fit_surrogate(X, y, "full", SurrogateConfig(target_normalization="standard", ridge=0.0))
    A_hat, _, _ = model.original()
    np.testing.assert_allclose(A_hat * y.std(), A * 1e6, rtol=1e-6)


# ------------------------------------------------------------------------------ duals
def _frame(rng, n, definite):
    S = random_spd(rng, n, 50.0)
    L = np.linalg.cholesky(S)
    A = random_spd(rng, n, 20.0) if definite else rng.standard_normal((n, n))
    A = 0.5 * (A + A.T)
    a, mu = rng.standard_normal(n) * 3, rng.standard_normal(n)
    A_z = L.T @ A @ L
    a_z = L.T @ (a - A @ mu)
    return S, L, A, a, mu, Spectrum.from_model(A_z, a_z)


@pytest.mark.parametrize("definite", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_mean_dual_meets_bound_and_kkt(definite, seed):
    rng = np.random.default_rng(seed)
    n, eps = 4, 0.05
    S, L, A, a, mu, spec = _frame(rng, n, definite)
    sol = solve_mean(spec, eps)
    assert sol.success
    lam = sol.multiplier
    mu_new = mu + L @ (spec.V @ sol.step)
    kl = kl_mean_part(mu_new, mu, L)
    P = np.linalg.inv(S)
    assert np.all(np.linalg.eigvalsh(lam * P + A) > 0)
    # KKT: stationarity of the Lagrangian, primal feasibility and complementary slackness
    np.testing.assert_allclose(-A @ mu_new + a + lam * P @ (mu - mu_new), 0, atol=1e-8 * (1 + lam))
    assert kl <= eps * (1 + 1e-8)
    assert lam * (eps - kl) == pytest.approx(0.0, abs=1e-9)
    # the thesis's dual function is minimal at λ* and its derivative there is ε − KL = 0
    if lam > 0:
        h = 1e-6 * lam
        g = lambda x: mean_dual(x, A, a, mu, S, eps)
        assert g(lam) <= min(g(lam * 0.99), g(lam * 1.01)) + 1e-12
        assert (g(lam + h) - g(lam - h)) / (2 * h) == pytest.approx(0.0, abs=1e-5)
        np.testing.assert_allclose(mu_new, np.linalg.solve(lam * P + A, lam * P @ mu + a), rtol=1e-8, atol=1e-10)


def test_mean_dual_returns_zero_multiplier_inside_the_trust_region():
    rng = np.random.default_rng(11)
    S, L, A, a, mu, spec = _frame(rng, 3, True)
    sol = solve_mean(spec, 1e6)
    assert sol.multiplier == 0.0
    np.testing.assert_allclose(mu + L @ (spec.V @ sol.step), np.linalg.solve(A, a), rtol=1e-8)


@pytest.mark.parametrize("definite", [True, False])
@pytest.mark.parametrize("rho", [0.0, 0.3])
@pytest.mark.parametrize("seed", range(3))
def test_cov_dual_meets_bound_and_kkt(definite, rho, seed):
    rng = np.random.default_rng(100 + seed)
    n, eps = 4, 0.02
    S, L, A, a, mu, spec = _frame(rng, n, definite)
    sol = solve_cov(spec, eps, rho=rho)
    assert sol.success
    nu = sol.multiplier
    S_new = L @ spec.V @ np.diag(sol.scale) @ spec.V.T @ L.T
    P = np.linalg.inv(S)
    # closed form of 5.3.1.2 / 6.2.1: Σ = (ν + ρ)(νΣ_t⁻¹ + A)⁻¹
    np.testing.assert_allclose(S_new, (nu + rho) * np.linalg.inv(nu * P + A), rtol=1e-7, atol=1e-10)
    kl = kl_cov_part(np.linalg.cholesky(S_new), L)
    assert kl <= eps * (1 + 1e-8)
    assert nu * (eps - kl) == pytest.approx(0.0, abs=1e-9)
    if rho == 0.0:
        g = lambda x: cov_dual(x, A, S, eps)
        h = 1e-6 * nu
        assert g(nu) <= min(g(nu * 0.99), g(nu * 1.01)) + 1e-12
        assert (g(nu + h) - g(nu - h)) / (2 * h) == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize("seed", range(4))
def test_joint_dual_meets_kl_and_entropy_bounds(seed):
    rng = np.random.default_rng(200 + seed)
    n, eps = 4, 0.1
    S, L, A, a, mu, spec = _frame(rng, n, seed % 2 == 0)
    H_t = entropy_from_chol(L)
    beta = H_t - 0.05  # allow only a small entropy decrease
    sol = solve_joint(spec, eps, 2 * (beta - H_t))
    assert sol.success
    eta, omega = sol.multiplier, sol.omega
    mu_new = mu + L @ (spec.V @ sol.step)
    S_new = L @ spec.V @ np.diag(sol.scale) @ spec.V.T @ L.T
    L_new = np.linalg.cholesky(S_new)
    kl = gaussian_kl(mu_new, L_new, mu, L)
    H = entropy_from_chol(L_new)
    assert kl == pytest.approx(eps, rel=1e-8)
    assert H >= beta - 1e-9
    assert omega * (H - beta) == pytest.approx(0.0, abs=1e-8)
    # natural-parameter interpolation of 5.2.2: Λ = (ηΛ_t + A)/(η + ω), m = (η m_t + a)/(η + ω)
    P = np.linalg.inv(S)
    Lam = (eta * P + A) / (eta + omega)
    np.testing.assert_allclose(np.linalg.inv(S_new), Lam, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(Lam @ mu_new, (eta * P @ mu + a) / (eta + omega), rtol=1e-7, atol=1e-9)


def test_block_spectrum_stays_block_diagonal():
    rng = np.random.default_rng(9)
    A = np.zeros((5, 5))
    A[:2, :2] = random_spd(rng, 2)
    A[2:, 2:] = np.eye(3)  # degenerate eigenvalues shared with nothing else
    spec = Spectrum.from_model(A, rng.standard_normal(5), blocks=[2, 3])
    assert np.all(spec.V[:2, 2:] == 0) and np.all(spec.V[2:, :2] == 0)
    np.testing.assert_allclose(spec.V @ np.diag(spec.d) @ spec.V.T, A, atol=1e-12)


# ------------------------------------------------------------------------------ step size
def test_desired_length_recursion():
    c = 0.2
    g = c * (2 - c)
    assert desired_length(0.0, c) == pytest.approx(math.sqrt(g))
    ell = 0.0
    for _ in range(300):
        ell = desired_length(ell, c, math.pi / 2)
    assert ell == pytest.approx(1.0, rel=1e-12)  # uncorrelated unit steps: fixed point 1
    # θ = 3π/8: fixed point of ℓ² = (1−c)²ℓ² + g + 2(1−c)ℓ√g cos θ (positive root of a quadratic)
    k = 1 - (1 - c) ** 2
    bq = -2 * (1 - c) * math.sqrt(g) * math.cos(DESIRED_ANGLE)
    fixed = (-bq + math.sqrt(bq * bq + 4 * k * g)) / (2 * k)
    ell = 0.0
    for _ in range(300):
        ell = desired_length(ell, c)
    assert ell == pytest.approx(fixed, rel=1e-12)
    assert fixed > 1.0


def test_path_length_matches_desired_length_for_orthogonal_steps():
    n, eps_mu, c = 50, 0.5, 0.3
    path = EvolutionPath(n, c, eps_mu, alpha=1.0, theta=math.pi / 2)
    for k in range(40):  # unit normalised steps, mutually orthogonal: the uncorrelated case
        delta = path.update(math.sqrt(2 * eps_mu) * np.eye(n)[k])
        assert np.linalg.norm(path.path) == pytest.approx(path.desired, rel=1e-12)
        assert delta == pytest.approx(0.0, abs=1e-12)
    # parallel steps make the path longer than desired: entropy grows (δ < 0, σ > 1)
    par = EvolutionPath(n, c, eps_mu)
    for _ in range(10):
        delta = par.update(math.sqrt(2 * eps_mu) * np.eye(n)[0])
    assert delta < 0 and par.factor(delta) > 1
    # no movement: δ = α, σ = exp(−α/n)
    still = EvolutionPath(n, c, eps_mu, alpha=0.7)
    assert still.factor(still.update(np.zeros(n))) == pytest.approx(math.exp(-0.7 / n))
    with pytest.raises(ValueError, match="c_sigma"):
        EvolutionPath(n, 1.5, eps_mu)


@pytest.mark.parametrize("kind,blocks", [("full", None), ("block", [3, 2]), ("diag", None)])
@pytest.mark.parametrize("normalization", ["standard", "robust"])
def test_incremental_surrogate_matches_the_direct_fit(kind, blocks, normalization):
    from algos.more.surrogate import IncrementalSurrogate

    rng = np.random.default_rng(12)
    n, cap, k = 5, 40, 7
    A = random_spd(rng, n) - 0.3 * np.eye(n)
    a = rng.standard_normal(n)
    cfg = SurrogateConfig(target_normalization=normalization, ridge=1e-9)
    buf = SampleBuffer(n, cap)
    inc = IncrementalSurrogate(cap, n, cfg, blocks)
    mean, chol = np.zeros(n), np.eye(n)
    for it in range(12):  # several evictions and at least one automatic rebuild
        X = mean + rng.standard_normal((k, n)) @ chol.T
        y = quad(X, A, a, 0.0) + 0.01 * rng.standard_normal(k)
        slots, evicted = buf.add(X, y)
        assert evicted.sum() == max(0, min(k, (it + 1) * k - cap))
        Xs, ys = buf.slots()
        if len(buf) < 25:
            continue
        inc.update(Xs, slots, evicted, X, kind, mean, chol)
        m_inc = inc.fit(ys)
        m_dir = fit_surrogate(Xs, ys, kind, cfg, blocks)
        Z = rng.standard_normal((20, n))
        np.testing.assert_allclose(m_inc(Z), m_dir(Z), rtol=1e-6, atol=1e-6)
        mean = mean + 0.1
        chol = chol * 0.97
    assert inc.rebuilds >= 2


@pytest.mark.parametrize("seed", range(5))
def test_newton_and_brent_find_the_same_multiplier(seed):
    from algos.more.duals import cov_kl_from_scales, cov_kl_slope, cov_scales, mean_kl, mean_kl_slope, solve_multiplier

    spec = _frame(np.random.default_rng(300 + seed), 5, seed % 2 == 0)[-1]
    lower = spec.pd_bound()
    for warm in (None, lower + 3.0):
        a = solve_multiplier(lambda x: mean_kl(spec, x), lower, 0.1, warm)
        b = solve_multiplier(lambda x: mean_kl(spec, x), lower, 0.1, warm, lambda x: mean_kl_slope(spec, x))
        assert b == pytest.approx(a, rel=1e-9)
        kl = lambda x: cov_kl_from_scales(cov_scales(spec, x, 0.2)[0])
        a = solve_multiplier(kl, lower, 0.01, warm)
        b = solve_multiplier(kl, lower, 0.01, warm, lambda x: cov_kl_slope(spec, x, 0.2))
        assert b == pytest.approx(a, rel=1e-9)
        v, dv = cov_kl_slope(spec, b, 0.2)
        h = 1e-6 * b
        assert dv == pytest.approx((kl(b + h) - kl(b - h)) / (2 * h), rel=1e-5)


@pytest.mark.parametrize("kind,blocks", [("full", None), ("block", [7, 13])])
def test_row_block_features_match_the_gathered_layout(kind, blocks):
    from algos.more.surrogate import _pairs

    X = np.random.default_rng(13).standard_normal((9, 20))  # above the gather threshold
    I, J = _pairs(20, kind, None if blocks is None else tuple(blocks))
    np.testing.assert_array_equal(quadratic_features(X, kind, blocks), np.c_[X, X[:, I] * X[:, J]])
