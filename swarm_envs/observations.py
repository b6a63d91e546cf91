"""Observation models: builders over the shared neighbour data (thesis 4.3.4, App. A.6).

Every task describes its observation by a set of *pair features* (one row per neighbour ``j`` of
agent ``i``, e.g. ``[d, cos phi, sin phi, ...]``), an optional second set (evaders, for
:mod:`swarm_envs.tasks.pursuit_multi`) and *local features* of the agent itself. The models turn
these into one observation per agent:

* ``set``: ``{"neighbors": (K, F), "mask": (K,), ["evaders": (M, G), "evader_mask": (M,)],
  ["local": (L,)]}`` — padded rows in increasing neighbour index, mask 1.0 for valid rows; the
  input of mean-embedding / pooling policies.
* ``hist2d``: a normalised 8 x 8 histogram over (distance, bearing) of the neighbours (mean of the
  one-hot codes, all zeros when there is none), then the local features.
* ``rbf``: mean activation of 8 x 8 Gaussian RBFs, centres evenly over distance ``[0, 1]`` and
  bearing ``[-pi, pi)`` (periodic), widths equal to the centre spacing; then the local features.
* ``concat``: neighbour rows sorted by distance (nearest first), flattened, then the mask and the
  local features.
* ``moments``: mean, standard deviation, skewness and excess kurtosis of every pair feature over
  the neighbours (zeros when undefined), then the local features.

The first three pair columns of every feature set are ``d / d_norm``, ``cos phi``, ``sin phi``;
``hist2d`` and ``rbf`` use exactly these two quantities (the thesis's *basic* information).
All spaces are finite float32 boxes; values are clipped to them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from swarm_envs.neighbors import Neighborhood

OBS_MODELS: tuple[str, ...] = ("set", "hist2d", "rbf", "concat", "moments")
BINS = 8  # thesis A.6.2 / A.6.3: 8 x 8


@dataclass(frozen=True)
class FeatureBlock:
    """Names and bounds of a feature vector (pair rows, evader rows or local features)."""

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]

    @property
    def size(self) -> int:
        return len(self.names)

    def clip(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        return np.clip(x, np.asarray(self.low, np.float32), np.asarray(self.high, np.float32), out=out)


def unit_block(names: tuple[str, ...], signed: tuple[bool, ...]) -> FeatureBlock:
    """Features in ``[0, 1]`` (unsigned) or ``[-1, 1]`` (signed)."""
    return FeatureBlock(names, tuple(-1.0 if s else 0.0 for s in signed), tuple(1.0 for _ in signed))


@dataclass(frozen=True)
class Feature:
    """One declaration of a group of feature columns: names, bounds and the function computing them.

    ``compute(nb)`` returns one column per name: ``(M,)`` per edge of ``nb`` for pair features,
    ``(E, N)`` per agent for local features. Tasks list their features once
    (:meth:`swarm_envs.core.SwarmTask.pair_features`); block and columns are derived from the list.
    """

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    compute: Callable[[Neighborhood], Sequence[np.ndarray]]

    @classmethod
    def unit(
        cls, names: tuple[str, ...], signed: tuple[bool, ...], compute: Callable[[Neighborhood], Sequence[np.ndarray]]
    ) -> Feature:
        """Columns in ``[0, 1]`` (unsigned) or ``[-1, 1]`` (signed)."""
        b = unit_block(names, signed)
        return cls(b.names, b.low, b.high, compute)


def block_of(features: Sequence[Feature]) -> FeatureBlock:
    """The :class:`FeatureBlock` (names and bounds, in order) of a feature list."""
    return FeatureBlock(
        tuple(n for f in features for n in f.names),
        tuple(x for f in features for x in f.low),
        tuple(x for f in features for x in f.high),
    )


def columns_of(features: Sequence[Feature], nb: Neighborhood) -> list[np.ndarray]:
    """All columns of a feature list, in order; checks each group returns one column per name."""
    cols: list[np.ndarray] = []
    for f in features:
        part = list(f.compute(nb))
        if len(part) != len(f.names):
            raise RuntimeError(f"feature {f.names} computed {len(part)} columns, expected {len(f.names)}")
        cols += part
    return cols


def _box(low, high, shape) -> spaces.Box:
    low = np.broadcast_to(np.asarray(low, np.float32), shape)
    high = np.broadcast_to(np.asarray(high, np.float32), shape)
    return spaces.Box(low.copy(), high.copy(), shape, np.float32)


def _dist_bearing(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return rows[..., 0], np.arctan2(rows[..., 2], rows[..., 1])


def _rbf(d: np.ndarray, phi: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Mean RBF activations over the K axis: (E, N, K) -> (E, N, BINS * BINS)."""
    mu_d = np.linspace(0.0, 1.0, BINS)
    sig_d = mu_d[1] - mu_d[0]
    width_p = 2.0 * np.pi / BINS
    mu_p = -np.pi + width_p * (np.arange(BINS) + 0.5)
    act_d = np.exp(-0.5 * ((d[..., None] - mu_d) / sig_d) ** 2)
    dp = (phi[..., None] - mu_p + np.pi) % (2.0 * np.pi) - np.pi
    act_p = np.exp(-0.5 * (dp / width_p) ** 2)
    n = np.maximum(weight.sum(axis=-1), 1.0)
    out = np.einsum("enk,enka,enkb->enab", weight, act_d, act_p) / n[..., None, None]
    return out.reshape(*d.shape[:2], BINS * BINS)


def _hist(d: np.ndarray, phi: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Normalised 2-D histogram over the K axis: (E, N, K) -> (E, N, BINS * BINS)."""
    E, N, _ = d.shape
    db = np.clip((d * BINS).astype(np.intp), 0, BINS - 1)
    pb = np.clip(((phi + np.pi) / (2.0 * np.pi) * BINS).astype(np.intp), 0, BINS - 1)
    cell = (np.arange(E * N).reshape(E, N, 1) * BINS * BINS + db * BINS + pb).ravel()
    h = np.bincount(cell, weights=weight.ravel(), minlength=E * N * BINS * BINS).reshape(E, N, -1)
    return h / np.maximum(weight.sum(axis=-1), 1.0)[..., None]


def _moments(rows: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Mean, std, skewness, excess kurtosis per feature over K: (E, N, K, F) -> (E, N, 4 F)."""
    n = weight.sum(axis=-1)[..., None]
    w = weight[..., None]
    safe = np.maximum(n, 1.0)
    mean = (rows * w).sum(axis=-2) / safe
    c = (rows - mean[..., None, :]) * w
    var = (c**2).sum(axis=-2) / safe
    std = np.sqrt(var)
    ok = var > 1e-12
    sv = np.where(ok, var, 1.0)
    skew = np.where(ok, (c**3).sum(axis=-2) / safe / sv**1.5, 0.0)
    kurt = np.where(ok, (c**4).sum(axis=-2) / safe / sv**2 - 3.0, 0.0)
    return np.concatenate([mean, std, skew, kurt], axis=-1)


class ObservationModel:
    """Builds batched observations ``(E, N, ...)`` and the per-agent space of one model."""

    def __init__(
        self,
        model: str,
        k: int,
        pair: FeatureBlock,
        local: FeatureBlock,
        evaders: FeatureBlock | None = None,
        n_evaders: int = 0,
    ) -> None:
        if model not in OBS_MODELS:
            raise ValueError(f"obs_model must be one of {OBS_MODELS}, got {model!r}")
        self.model, self.k, self.pair, self.local = model, k, pair, local
        self.evaders, self.n_evaders = evaders, n_evaders
        self.space = self._make_space()

    # ----------------------------------------------------------------- spaces
    def _set_blocks(self) -> list[tuple[FeatureBlock, int]]:
        blocks = [(self.pair, self.k)]
        if self.evaders is not None:
            blocks.append((self.evaders, self.n_evaders))
        return blocks

    def _make_space(self) -> spaces.Space:
        L = self.local.size
        if self.model == "set":
            d: dict[str, spaces.Space] = {
                "neighbors": _box(self.pair.low, self.pair.high, (self.k, self.pair.size)),
                "mask": _box(0.0, 1.0, (self.k,)),
            }
            if self.evaders is not None:
                d["evaders"] = _box(self.evaders.low, self.evaders.high, (self.n_evaders, self.evaders.size))
                d["evader_mask"] = _box(0.0, 1.0, (self.n_evaders,))
            if L:
                d["local"] = _box(self.local.low, self.local.high, (L,))
            return spaces.Dict(d)
        lows: list[np.ndarray] = []
        highs: list[np.ndarray] = []
        for block, k in self._set_blocks():
            lo, hi = np.asarray(block.low, np.float32), np.asarray(block.high, np.float32)
            if self.model in ("hist2d", "rbf"):
                lows.append(np.zeros(BINS * BINS, np.float32))
                highs.append(np.ones(BINS * BINS, np.float32))
            elif self.model == "concat":
                lows += [np.tile(lo, k), np.zeros(k, np.float32)]
                highs += [np.tile(hi, k), np.ones(k, np.float32)]
            else:  # moments
                span = hi - lo
                big = np.float32(max(k, 1))
                lows += [lo, np.zeros_like(lo), np.full_like(lo, -np.sqrt(big)), np.full_like(lo, -2.0)]
                highs += [hi, span, np.full_like(lo, np.sqrt(big)), np.full_like(lo, big)]
        lows.append(np.asarray(self.local.low, np.float32))
        highs.append(np.asarray(self.local.high, np.float32))
        low, high = np.concatenate(lows), np.concatenate(highs)
        return spaces.Box(low, high, low.shape, np.float32)

    # ---------------------------------------------------------------- builders
    def build(
        self,
        nb: Neighborhood,
        pair_cols: list[np.ndarray],
        local: np.ndarray,
        evader_rows: np.ndarray | None = None,
        evader_mask: np.ndarray | None = None,
    ) -> np.ndarray | dict[str, np.ndarray]:
        """``pair_cols``: F per-edge columns (M,) of ``nb``; ``local`` (E, N, L); evaders (E, N, M_e, G)."""
        # pair features are bounded by construction; set rows are float32, embeddings use float64
        dtype = np.float32 if self.model == "set" else np.float64
        rows = nb.padded_columns(pair_cols, dtype)
        weight = nb.mask.astype(dtype)
        local = self.local.clip(local.astype(np.float32))
        sets = [(rows, weight)]
        if self.evaders is not None:
            ev = self.evaders.clip(evader_rows.astype(dtype))
            sets.append((ev, evader_mask.astype(dtype)))
        if self.model == "set":
            out = {"neighbors": rows, "mask": weight}
            if self.evaders is not None:
                out["evaders"], out["evader_mask"] = sets[1]
            if local.shape[-1]:
                out["local"] = local
            return out
        parts = []
        for r, w in sets:
            if self.model in ("hist2d", "rbf"):
                d, phi = _dist_bearing(r)
                parts.append((_hist if self.model == "hist2d" else _rbf)(d, phi, w))
            elif self.model == "concat":
                key = np.where(w > 0, r[..., 0], np.inf)
                order = np.argsort(key, axis=-1, kind="stable")
                r = np.take_along_axis(r, order[..., None], axis=-2)
                w = np.take_along_axis(w, order, axis=-1)
                parts += [r.reshape(*r.shape[:2], -1), w]
            else:
                parts.append(_moments(r, w))
        parts.append(local)
        flat = np.concatenate([p.astype(np.float32) for p in parts], axis=-1)
        return np.clip(flat, self.space.low, self.space.high)
