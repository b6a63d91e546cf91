"""Argument checks shared by the optimizers and learners: clear errors that name the offending item."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np


def check_hyper(cls: type, overrides: dict[str, Any]) -> None:
    """Raise ``TypeError`` naming the allowed fields when ``overrides`` has unknown names."""
    allowed = [f.name for f in fields(cls)]
    bad = sorted(k for k in overrides if k not in allowed)
    if bad:
        raise TypeError(f"{cls.__name__}: unknown hyper-parameter(s) {bad}; allowed: {allowed}")


def int_seed(seed: Any) -> int:
    """``seed`` as a Python int; ``ValueError`` for anything but an int (``bool`` included)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an int, got {seed!r}")
    return int(seed)


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum`` (numpy integers accepted, bools not), else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        what = "a positive int" if minimum == 1 else f"an int >= {minimum}"
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value)


def positive_number(name: str, value: Any) -> float:
    """``value`` as a positive finite float (ints and numpy scalars accepted, bools not), else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def agent_blocks(value: Any) -> tuple[int, ...]:
    """``value`` as a non-empty tuple of positive ints (agent block sizes); ``ValueError`` naming it otherwise."""
    try:
        blocks = tuple(int(b) for b in value)
    except (TypeError, ValueError):
        raise ValueError(f"blocks must be a sequence of positive ints, got {value!r}") from None
    if not blocks or any(b < 1 for b in blocks) or any(int(b) != b for b in value):
        raise ValueError(f"blocks must be a sequence of positive ints, got {value!r}")
    return blocks

