"""Bit-exact golden records of task outputs (a helper, imported explicitly; holds no tests).

A record is one ``.npz`` file of arrays keyed ``"<task id>:<name>"``. :func:`assert_matches_record`
checks a task's freshly computed arrays against it with no tolerance: the same names, dtypes and
shapes, integer and boolean arrays equal, float arrays equal bit for bit (NaN where the record has
NaN). :func:`write_record` rewrites a record from the current code (a deliberate act: a golden
test module run as a script, ``python tests/test_<name>_golden.py``, calls it). Used by
``tests/test_mujoco_golden.py`` and ``tests/test_fetch_golden.py``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np


def assert_matches_record(path: Path, task_id: str, got: Mapping[str, np.ndarray]) -> None:
    """Assert that ``got`` (``name -> array``) equals the arrays of ``task_id`` in the record ``path``."""
    with np.load(path) as golden:
        expected = {k.split(":", 1)[1]: golden[k] for k in golden.files if k.startswith(f"{task_id}:")}
    assert expected, f"no golden arrays for {task_id} in {path.name}"
    assert sorted(got) == sorted(expected)
    for key, want in expected.items():
        have = got[key]
        assert have.dtype == want.dtype and have.shape == want.shape, key
        assert np.array_equal(have, want, equal_nan=have.dtype.kind == "f"), f"{task_id} {key} differs"


def write_record(path: Path, tasks: Iterable[str], outputs: Callable[[str], Mapping[str, np.ndarray]]) -> None:
    """Rewrite the record ``path`` from ``outputs(task_id)`` of every task in ``tasks`` (the repository
    root goes first on ``sys.path``, so that a test module run as a script imports this checkout)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    arrays = {f"{t}:{k}": v for t in tasks for k, v in outputs(t).items()}
    path.parent.mkdir(exist_ok=True)
    np.savez_compressed(path, **arrays)
    print(f"wrote {len(arrays)} arrays to {path}")
