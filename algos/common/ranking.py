"""Rank-based fitness shaping shared by the evolution strategies (xNES, BBRL)."""

from __future__ import annotations

import math

import numpy as np


def xnes_utilities(lam: int) -> np.ndarray:
    """Rank-based utilities of Wierstra et al. (2014) for ``lam`` samples, best first:
    ``max(0, ln(λ/2 + 1) − ln k)`` normalised to sum 1, minus ``1/λ`` (so they sum to 0)."""
    u = np.maximum(0.0, math.log(lam / 2.0 + 1.0) - np.log(np.arange(1, lam + 1)))
    return u / u.sum() - 1.0 / lam
