"""FIFO sample buffer of the MORE family (thesis 5.4.1, footnote 4; Q_max of Table B.1).

Samples and their fitness values are kept across iterations; once more than ``capacity`` samples
have been added the oldest are discarded first. Storage is a preallocated ring of arrays, so adding
a batch is a couple of slice assignments (no per-sample Python loop).
"""

from __future__ import annotations

import numpy as np


class SampleBuffer:
    """Ring buffer of ``(x, y)`` pairs with first-in, first-out eviction."""

    def __init__(self, dim: int, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"buffer capacity must be >= 1, got {capacity}")
        self.dim = int(dim)
        self.capacity = int(capacity)
        self._X = np.empty((self.capacity, self.dim))
        self._y = np.empty(self.capacity)
        self._next = 0  # slot the next sample goes to
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def add(self, X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Append rows of ``X`` (shape ``(k, dim)``) with fitness ``y`` (shape ``(k,)``).

        Returns the slots written and, per slot, whether it held a sample before (now evicted).
        """
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.dim or y.shape != (X.shape[0],):
            raise ValueError(f"buffer.add: expected X (k, {self.dim}) and y (k,), got {X.shape} and {y.shape}")
        k = X.shape[0]
        if k >= self.capacity:  # only the newest `capacity` rows survive
            X, y, k = X[-self.capacity :], y[-self.capacity :], self.capacity
        idx = (self._next + np.arange(k)) % self.capacity
        evicted = idx < self._size  # the ring fills slots 0, 1, … so occupied slots are those below size
        self._X[idx] = X
        self._y[idx] = y
        self._next = int((self._next + k) % self.capacity)
        self._size = min(self._size + k, self.capacity)
        return idx, evicted

    def data(self) -> tuple[np.ndarray, np.ndarray]:
        """All stored samples, oldest first, as copies ``(X (Q, dim), y (Q,))``."""
        if self._size < self.capacity:
            return self._X[: self._size].copy(), self._y[: self._size].copy()
        order = np.r_[self._next : self.capacity, 0 : self._next]
        return self._X[order], self._y[order]

    def slots(self) -> tuple[np.ndarray, np.ndarray]:
        """Views of the occupied slots in slot order (slots ``0 … len − 1``; not chronological)."""
        return self._X[: self._size], self._y[: self._size]

    def clear(self) -> None:
        self._next = 0
        self._size = 0
