"""Runtime ECDFs from the BBOB summary table (:mod:`benchmarks.bbob.summary`).

The table (``results/bbob/summary.csv``, read with :func:`benchmarks.bbob.summary.read_frame`) has
one row per run and target precision, ``evals`` the evaluations until the target was first reached
(``inf`` if never). The ECDF of an algorithm at ``x`` is the fraction of all (run, target) pairs
reached within ``x · dim`` evaluations — COCO's "fraction of function, target pairs" over FEvals/DIM.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class ECDF:
    """Sorted finite runtimes divided by the dimension and the number of all (run, target) pairs."""

    x: np.ndarray
    total: int
    runs: int

    def fraction(self) -> np.ndarray:
        """ECDF value at each ``x`` (a step just after it)."""
        return np.arange(1, self.x.size + 1) / self.total

    @property
    def final(self) -> float:
        """Fraction of (run, target) pairs reached at all."""
        return self.x.size / self.total if self.total else 0.0


def ecdfs(df: pd.DataFrame, dim: int, functions: list[int] | None = None) -> dict[str, ECDF]:
    """``algo -> ECDF`` over the given functions (all if ``None``) in dimension ``dim``."""
    sub = df[df["dim"] == dim]
    if functions is not None:
        sub = sub[sub["function"].isin(functions)]
    out = {}
    for algo, g in sub.groupby("algo", sort=True):
        ev = g["evals"].to_numpy(dtype=np.float64)
        finite = np.sort(ev[np.isfinite(ev)]) / dim
        runs = ev.size // max(1, g["target"].nunique())
        out[str(algo)] = ECDF(finite, int(ev.size), int(runs))
    return out
