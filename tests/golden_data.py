"""Where the golden reference data lives (``../shared/golden`` beside the checkout).

Resolution order: ``$PSZOO_GOLDEN_DIR``, ``<repo>/../shared/golden``, ``/work/shared/golden``.
Without any of them the golden tests are skipped with a reason — except under CI (``CI=true``),
where missing golden data is an error, so a wrong path can never pass silently
(:func:`system_deps.missing`, shared with the system-package requirements).
"""

from __future__ import annotations

import os
from pathlib import Path

from system_deps import missing

_CANDIDATES = [
    Path(os.environ["PSZOO_GOLDEN_DIR"]) if os.environ.get("PSZOO_GOLDEN_DIR") else None,
    Path(__file__).resolve().parents[2] / "shared" / "golden",
    Path("/work/shared/golden"),
]
GOLDEN: Path = next((p for p in _CANDIDATES if p is not None and p.is_dir()), _CANDIDATES[1])


def require_golden() -> Path:
    """The golden folder; skips (or, under CI, fails) the calling test when it is missing."""
    if not GOLDEN.is_dir():
        missing(f"golden data not found (looked in {[str(p) for p in _CANDIDATES if p]}); set PSZOO_GOLDEN_DIR")
    return GOLDEN
