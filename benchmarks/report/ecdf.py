"""Runtime ECDFs from the BBOB track's summary CSV.

The BBOB track (``benchmarks/bbob.py``) writes ``results/bbob/summary.csv`` with the columns
``algo,function,dim,instance,target,evals``: one row per run and target precision
(``10**(2 - 0.2 k)``, k = 0..50), ``evals`` the evaluations until the target was first reached
(``inf`` if never). The ECDF of an algorithm at ``x`` is the fraction of all (run, target) pairs
reached within ``x · dim`` evaluations — COCO's "fraction of function, target pairs" over FEvals/DIM.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

COLUMNS = ("algo", "function", "dim", "instance", "target", "evals")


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


def read_summary(path: str | Path) -> pd.DataFrame:
    """The summary CSV, checked for its columns; ``evals`` as float (``inf`` = never reached)."""
    df = pd.read_csv(path)
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; expected {list(COLUMNS)}")
    df["evals"] = pd.to_numeric(df["evals"], errors="coerce").astype(float).fillna(np.inf)
    return df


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
