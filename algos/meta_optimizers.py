"""Meta-optimizers: turn any black-box optimizer into another one with the same ask/tell protocol.

* :class:`Restart` — restarts with a growing population when the inner optimizer stops
  (thesis 5.5.1.1). ``strategy="ipop"``: Auger & Hansen (2005), *A restart CMA evolution strategy
  with increasing population size*, CEC — every restart multiplies the population by
  ``popsize_factor`` (2). ``strategy="bipop"``: Hansen (2009), *Benchmarking a BI-population
  CMA-ES on the BBOB-2009 function testbed*, GECCO — a large-population regime (IPOP) interleaved
  with a small-population regime ``λ_s = ⌊λ_def (½ λ_l/λ_def)^{U²}⌋``, ``σ_s = σ₀ 10^{−2U}``,
  ``U ~ U(0, 1)``; the regime that has used fewer evaluations runs next.
* :class:`Reevaluate` — evaluates every sample ``repeats`` times and tells the inner optimizer the
  mean (or median) fitness, a simple noise-handling scheme.

Both wrappers are :class:`~algos.base.BlackBoxOptimizer` subclasses, so the shared shape checks and
non-finite fitness policy apply before the inner optimizer sees the data.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from algos.base import BlackBoxOptimizer, StopStatus
from algos.common.diagnostics import Diagnostics

OptimizerFactory = Callable[..., BlackBoxOptimizer]


#: ``resolver(name, dim, hyper) -> factory`` turning a registered optimizer name into a factory; set by
#: ``registry`` when it is imported (algos never import the registry: it is the one wiring point above them)
_name_resolver: Callable[[str, int, dict[str, Any]], OptimizerFactory] | None = None


def set_name_resolver(resolver: Callable[[str, int, dict[str, Any]], OptimizerFactory] | None) -> None:
    """Install how optimizer *names* given to the wrappers are resolved (``registry`` installs its own)."""
    global _name_resolver
    _name_resolver = resolver


def _factory(inner: str | OptimizerFactory, dim: int, hyper: dict[str, Any]) -> OptimizerFactory:
    """``inner`` as ``factory(x0=, sigma0=, seed=, popsize=)``; a string names a registered optimizer."""
    if isinstance(inner, str):
        if _name_resolver is None:
            raise RuntimeError(
                f"optimizer name {inner!r}: names are resolved by the registry; `import registry` first "
                "or pass a factory callable"
            )
        return _name_resolver(inner, dim, hyper)
    if not callable(inner):
        raise TypeError(f"inner must be a registered optimizer name or a factory callable, got {inner!r}")
    if hyper:
        raise TypeError(f"hyper-parameters {sorted(hyper)} can only be given with an optimizer name")
    return inner


class UniformX0:
    """``x0_sampler`` drawing each restart's initial mean uniformly from ``[low, high]^n`` (picklable)."""

    def __init__(self, low: float, high: float, dim: int) -> None:
        self.low, self.high, self.dim = float(low), float(high), int(dim)

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.low, self.high, self.dim)


class _Wrapper(BlackBoxOptimizer):
    """Base of the wrappers: the search distribution is that of the wrapped optimizer ``self.inner``."""

    inner: BlackBoxOptimizer

    @property
    def mean(self) -> np.ndarray:
        return self.inner.mean

    @property
    def cov(self) -> np.ndarray:
        return self.inner.cov


class Restart(_Wrapper):
    """IPOP/BIPOP restarts of ``inner`` (a registered name or ``factory(x0=, sigma0=, seed=, popsize=)``).

    ``x0_sampler(rng) -> x0`` draws the initial mean of each restart (default: the constructor's
    ``x0``); ``max_evals`` and ``max_restarts`` bound the whole run. ``state_dict`` pickles only if
    the factory and ``x0_sampler`` do (module-level functions or :class:`UniformX0`, not lambdas). ``restarts`` lists
    ``(evaluations at restart, popsize, reason the previous run stopped)``.
    """

    name = "restart"

    def __init__(
        self,
        inner: str | OptimizerFactory,
        dim: int,
        x0: Any = None,
        sigma0: float = 1.0,
        seed: int | None = None,
        *,
        strategy: str = "ipop",
        popsize_factor: float = 2.0,
        max_restarts: int = 9,
        max_evals: float = math.inf,
        x0_sampler: Callable[[np.random.Generator], np.ndarray] | None = None,
        **hyper: Any,
    ) -> None:
        super().__init__(dim, x0, sigma0, seed)
        if strategy not in ("ipop", "bipop"):
            raise ValueError(f"Restart: strategy must be 'ipop' or 'bipop', got {strategy!r}")
        if not popsize_factor >= 1.0:
            raise ValueError(f"Restart: popsize_factor must be >= 1, got {popsize_factor!r}")
        if int(max_restarts) != max_restarts or max_restarts < 0:
            raise ValueError(f"Restart: max_restarts must be an int >= 0, got {max_restarts!r}")
        self.strategy = strategy
        self.popsize_factor = float(popsize_factor)
        self.max_restarts = int(max_restarts)
        self.max_evals = float(max_evals)
        self.x0_sampler = x0_sampler
        self._make = _factory(inner, self.dim, dict(hyper))
        self.inner = self._make(x0=self.x0, sigma0=self.sigma0, seed=self._child_seed())
        self.default_popsize = int(self.inner.popsize)
        self.large_popsize = self.default_popsize
        self.regime = "large"
        self.regime_evals = {"large": 0, "small": 0}
        self.restarts: list[tuple[int, int, str]] = []
        self._final: StopStatus | None = None

    def _child_seed(self) -> int:
        return int(self.rng.integers(2**62))

    # -- protocol ----------------------------------------------------------------------
    @property
    def popsize(self) -> int:
        return int(self.inner.popsize)

    def _ask(self) -> np.ndarray:
        return self.inner.ask()

    def _tell(self, X: np.ndarray, f: np.ndarray) -> Diagnostics:
        diag = Diagnostics.from_mapping(self.inner.tell(X, f))
        self.regime_evals[self.regime] += X.shape[0]
        diag = diag.with_extra(restart=len(self.restarts), popsize=self.popsize, regime=self.regime)
        inner_stop = self.inner.stop()
        if inner_stop and self._final is None:
            self._restart(inner_stop.reason)
        return diag

    def stop(self) -> StopStatus:
        """True once ``max_evals`` is used up or the last allowed run has stopped."""
        if self._final is not None:
            return self._final
        if self.evaluations >= self.max_evals:
            return StopStatus(True, f"max_evals: {self.evaluations} evaluations >= {self.max_evals:g}")
        return StopStatus(False)

    # -- restarts ------------------------------------------------------------------------
    def _restart(self, reason: str) -> None:
        if len(self.restarts) >= self.max_restarts:
            self._final = StopStatus(True, f"max_restarts ({self.max_restarts}) reached; last run: {reason}")
            return
        sigma = self.sigma0
        if self.strategy == "ipop":
            self.large_popsize = int(math.ceil(self.large_popsize * self.popsize_factor))
            popsize = self.large_popsize
        else:
            self.regime = "large" if self.regime_evals["large"] <= self.regime_evals["small"] else "small"
            if self.regime == "large":
                self.large_popsize = int(math.ceil(self.large_popsize * self.popsize_factor))
                popsize = self.large_popsize
            else:
                u = float(self.rng.uniform())
                ratio = 0.5 * self.large_popsize / self.default_popsize
                popsize = max(2, int(self.default_popsize * ratio ** (u * u)))
                sigma = self.sigma0 * 10.0 ** (-2.0 * u)
        x0 = self.x0 if self.x0_sampler is None else self.x0_sampler(self.rng)
        self.restarts.append((self.evaluations, popsize, reason))
        self.inner = self._make(x0=x0, sigma0=sigma, seed=self._child_seed(), popsize=popsize)


class Reevaluate(_Wrapper):
    """Ask for every sample of ``inner`` ``repeats`` times (consecutive rows); tell it the aggregate.

    ``ask`` returns ``np.repeat(inner.ask(), repeats, axis=0)``; ``tell`` expects the same rows and
    passes the ``aggregate`` (``"mean"`` or ``"median"``) of each sample's ``repeats`` fitness values
    on (after the non-finite policy has been applied to the whole batch).
    """

    name = "reevaluate"

    def __init__(self, inner: BlackBoxOptimizer, repeats: int = 2, aggregate: str = "mean") -> None:
        super().__init__(inner.dim, inner.mean, 1.0, None)
        if int(repeats) != repeats or repeats < 1:
            raise ValueError(f"Reevaluate: repeats must be an int >= 1, got {repeats!r}")
        if aggregate not in ("mean", "median"):
            raise ValueError(f"Reevaluate: aggregate must be 'mean' or 'median', got {aggregate!r}")
        self.inner = inner
        self.repeats = int(repeats)
        self.aggregate = aggregate

    @property
    def popsize(self) -> int:
        return int(self.inner.popsize) * self.repeats

    def _ask(self) -> np.ndarray:
        return np.repeat(self.inner.ask(), self.repeats, axis=0)

    def _tell(self, X: np.ndarray, f: np.ndarray) -> Diagnostics:
        r = self.repeats
        if X.shape[0] % r:
            raise ValueError(f"Reevaluate.tell: number of rows {X.shape[0]} is not a multiple of repeats={r}")
        Xu = X[::r]
        if not np.array_equal(np.repeat(Xu, r, axis=0), X):
            raise ValueError(f"Reevaluate.tell: X must hold each sample {r} times in consecutive rows (as asked)")
        F = f.reshape(-1, r)
        fu = F.mean(axis=1) if self.aggregate == "mean" else np.median(F, axis=1)
        noise_std = float(np.mean(F.std(axis=1, ddof=1))) if r > 1 else float("nan")
        return Diagnostics.from_mapping(self.inner.tell(Xu, fu)).with_extra(noise_std=noise_std)

    def stop(self) -> StopStatus:
        return self.inner.stop()
