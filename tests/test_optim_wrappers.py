"""Restart (IPOP/BIPOP) and Reevaluate wrappers."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import registry  # noqa: F401  (installs the optimizer-name resolver of the wrappers)
from algos.base import BlackBoxOptimizer
from algos.meta_optimizers import Reevaluate, Restart, UniformX0
from algos.xnes import XNES


def rastrigin(X: np.ndarray) -> np.ndarray:
    return 10 * X.shape[1] + np.sum(X**2 - 10 * np.cos(2 * np.pi * X), axis=1)


def drive(opt, f, max_iter: int = 10_000, target: float | None = None) -> None:
    for _ in range(max_iter):
        if opt.stop():
            return
        X = opt.ask()
        opt.tell(X, f(X))
        if target is not None and opt.best_f >= target:
            return


def test_ipop_doubles_population_on_each_restart():
    opt = Restart("cma_es", 3, x0=np.zeros(3), sigma0=0.5, seed=1, strategy="ipop", max_restarts=3, tolx=1e-4)
    assert isinstance(opt, BlackBoxOptimizer)
    lam0 = opt.popsize
    drive(opt, lambda X: -np.sum(X**2, axis=1))
    assert [p for _, p, _ in opt.restarts] == [2 * lam0, 4 * lam0, 8 * lam0]
    s = opt.stop()
    assert s and "max_restarts" in s.reason and "pycma" in s.reason


def test_bipop_uses_both_regimes_and_respects_budget():
    rng_x0 = UniformX0(-4, 4, 4)
    opt = Restart(
        "cma_es",
        4,
        x0=rng_x0(np.random.default_rng(0)),
        sigma0=2.0,
        seed=5,
        strategy="bipop",
        max_restarts=20,
        max_evals=20_000,
        x0_sampler=rng_x0,
        tolx=1e-6,
    )
    drive(opt, lambda X: -rastrigin(X))
    assert opt.stop() and opt.evaluations < 20_000 + 10 * opt.popsize
    pops = [p for _, p, _ in opt.restarts]
    lam0 = opt.default_popsize
    assert any(p < 2 * lam0 for p in pops[1:]), pops  # a small-regime run
    assert max(pops) >= 4 * lam0, pops  # the large regime grows
    assert opt.regime_evals["large"] > 0 and opt.regime_evals["small"] > 0


def test_ipop_cma_solves_rastrigin_5d_where_one_run_fails():
    def f(X):
        return -rastrigin(X)

    x0 = np.full(5, 3.0)
    one = Restart("cma_es", 5, x0=x0, sigma0=2.0, seed=2, max_restarts=0)
    drive(one, f)
    ipop = Restart(
        "cma_es",
        5,
        x0=x0,
        sigma0=2.0,
        seed=2,
        max_restarts=8,
        max_evals=100_000,
        x0_sampler=UniformX0(-4, 4, 5),
    )
    drive(ipop, f, target=-1e-8)
    assert -one.best_f > 0.5  # a single default-population run ends in a local optimum
    assert -ipop.best_f < 1e-8 and len(ipop.restarts) >= 1


def factory(x0, sigma0, seed, popsize=None):
    return XNES(3, x0=x0, sigma0=sigma0, seed=seed, **({} if popsize is None else {"popsize": popsize}))


@pytest.mark.parametrize("inner", [factory, "cma_es"])
def test_restart_with_factory_and_round_trip(inner):
    opt = Restart(inner, 3, sigma0=0.3, seed=3, max_restarts=2, x0_sampler=UniformX0(-1, 1, 3))
    for _ in range(5):
        X = opt.ask()
        opt.tell(X, -np.sum(X**2, axis=1))
    state = pickle.loads(pickle.dumps(opt.state_dict()))
    a = [opt.ask() for _ in range(1)][0]
    other = Restart(inner, 3, sigma0=0.3, seed=99, max_restarts=2)
    other.load_state_dict(state)
    np.testing.assert_array_equal(a, other.ask())


def test_restart_seeded_determinism_across_restarts():
    runs = []
    for _ in range(2):
        opt = Restart("xnes", 2, sigma0=1.0, seed=11, max_restarts=3, tol_fun_iters=3, tol_fun=1e-3)
        drive(opt, lambda X: -np.sum(X**2, axis=1), max_iter=300)
        runs.append((opt.restarts, opt.mean))
    assert runs[0][0] == runs[1][0] and len(runs[0][0]) >= 1
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_restart_bad_arguments():
    with pytest.raises(ValueError, match="strategy"):
        Restart("cma_es", 3, strategy="lpop")
    with pytest.raises(KeyError, match="unknown algorithm"):
        Restart("cma_ess", 3)
    with pytest.raises(TypeError, match="optimizer name"):
        Restart(lambda **kw: None, 3, popsize=4)
    with pytest.raises(TypeError, match="allowed"):
        Restart("xnes", 3, nonsense=1)


def test_reevaluate_averages_noise():
    inner = XNES(2, x0=np.ones(2), sigma0=0.5, seed=0)
    opt = Reevaluate(inner, repeats=4)
    X = opt.ask()
    assert X.shape == (4 * inner.popsize, 2) and opt.popsize == 4 * inner.popsize
    np.testing.assert_array_equal(X[0], X[3])
    noise = np.random.default_rng(1)
    d = opt.tell(X, -np.sum(X**2, axis=1) + noise.normal(0, 0.1, len(X)))
    assert d["noise_std"] == pytest.approx(0.1, rel=0.5)
    assert inner.evaluations == inner.popsize and opt.evaluations == 4 * inner.popsize
    with pytest.raises(ValueError, match="consecutive rows"):
        X2 = opt.ask()
        opt.tell(np.roll(X2, 1, axis=0), np.zeros(len(X2)))
    with pytest.raises(ValueError, match="multiple of repeats"):  # rows of the pending ask (a refused tell keeps it)
        opt.tell(X2[:-1], np.zeros(len(X2) - 1))


def test_reevaluate_helps_on_noisy_sphere():
    def noisy(rng):
        return lambda X: -np.sum(X**2, axis=1) * np.exp(rng.normal(0, 1.0, len(X)))

    finals = {}
    for r in (1, 8):
        vals = []
        for seed in range(3):
            inner = XNES(5, x0=np.full(5, 2.0), sigma0=1.0, seed=seed)
            opt = Reevaluate(inner, repeats=r, aggregate="median")
            f = noisy(np.random.default_rng(100 + seed))
            while opt.evaluations < 8000:
                X = opt.ask()
                opt.tell(X, f(X))
            vals.append(float(np.sum(opt.mean**2)))
        finals[r] = np.median(vals)
    assert finals[8] < finals[1]


def test_reevaluate_round_trip_and_restart_composition():
    opt = Reevaluate(Restart("cma_es", 3, sigma0=0.5, seed=4, max_restarts=1), repeats=2)
    for _ in range(3):
        X = opt.ask()
        opt.tell(X, -np.sum(X**2, axis=1))
    state = pickle.loads(pickle.dumps(opt.state_dict()))
    a = opt.ask()
    other = Reevaluate(Restart("cma_es", 3, sigma0=0.5, seed=0, max_restarts=1), repeats=2)
    other.load_state_dict(state)
    np.testing.assert_array_equal(a, other.ask())
