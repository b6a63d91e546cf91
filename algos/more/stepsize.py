"""Evolution-path step-size control of CAS-MORE (thesis 5.3.2).

The path accumulates the normalised mean steps

    p_{t+1} = (1 − c_σ) p_t + √(c_σ(2 − c_σ)/(2ε_μ)) · Σ_t^{-½}(μ_{t+1} − μ_t),

and its length is compared with the length of a path of unit steps that meet at the desired angle θ
(θ = π/2: uncorrelated; the thesis uses θ = 3π/8):

    ℓ_{t+1} = √((1 − c_σ)² ℓ_t² + c_σ(2 − c_σ) + 2(1 − c_σ) ℓ_t √(c_σ(2 − c_σ)) cos θ),  ℓ_0 = 0.

The desired entropy change is ``δ = α(1 − ‖p‖/ℓ)`` and the covariance is scaled by ``σ² = exp(−2δ/n)``
(``σ = exp(−δ/n)`` scales the standard deviations, so the entropy changes by exactly ``−δ``).
``Σ_t^{-½}`` is taken as the inverse Cholesky factor ``L_t⁻¹`` (same length as the symmetric root).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

DESIRED_ANGLE = 3.0 * math.pi / 8.0


def desired_length(prev: float, c_sigma: float, theta: float = DESIRED_ANGLE) -> float:
    """One step of the desired-length recursion ℓ_{t+1}(ℓ_t)."""
    g = c_sigma * (2.0 - c_sigma)
    keep = (1.0 - c_sigma) * prev
    return math.sqrt(keep * keep + g + 2.0 * keep * math.sqrt(g) * math.cos(theta))


@dataclass
class EvolutionPath:
    """State of the step-size control: the path vector and the desired length."""

    dim: int
    c_sigma: float
    eps_mu: float
    alpha: float = 1.0
    theta: float = DESIRED_ANGLE
    path: np.ndarray = field(default=None)  # type: ignore[assignment]
    desired: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.c_sigma < 1.0:
            raise ValueError(f"c_sigma must lie in (0, 1), got {self.c_sigma}")
        if self.path is None:
            self.path = np.zeros(self.dim)

    def update(self, step_z: np.ndarray) -> float:
        """Add the normalised mean step ``L_t⁻¹(μ_{t+1} − μ_t)``; return the entropy change ``δ``."""
        c = self.c_sigma
        self.path = (1.0 - c) * self.path + math.sqrt(c * (2.0 - c) / (2.0 * self.eps_mu)) * np.asarray(step_z)
        self.desired = desired_length(self.desired, c, self.theta)
        return self.alpha * (1.0 - math.sqrt(float(self.path @ self.path)) / self.desired)

    def factor(self, delta: float) -> float:
        """Standard-deviation factor ``σ = exp(−δ/n)``."""
        return math.exp(-delta / self.dim)
