"""What an optimizer's ``tell`` reports: one :class:`Diagnostics` record for every optimizer.

The fields every black-box optimizer shares (thesis notation: the two parts of KL(new ‖ old), the
entropy and σ ratio of the new search distribution, whether the mean/covariance update was
accepted) are named fields; what only some report (``sigma``, ``loss``, ``path_length``,
``model_failure``, a meta-optimizer's ``restart`` / ``noise_std``, ...) goes into ``extra``. The
record is read-only and also a ``Mapping``, so ``d["kl_mean"]``, ``"sigma" in d`` and ``dict(d)``
work; a field that is ``None`` (not reported) is not a key.

>>> d = Diagnostics(model_type="xnes", kl_mean=0.01, entropy=1.5, extra={"sigma": 0.3})
>>> d["kl_mean"], d["sigma"], "kl_cov" in d
(0.01, 0.3, False)
>>> d2 = d.replace(n_nonfinite=2).with_extra(restart=1)
>>> sorted(d2)
['entropy', 'kl_mean', 'model_type', 'n_nonfinite', 'restart', 'sigma']
>>> Diagnostics.from_mapping({"model_type": "cma", "kl_mean": 0.0, "loss": 3.0}).extra
{'loss': 3.0}
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Diagnostics"]


@dataclass(frozen=True)
class Diagnostics(Mapping[str, Any]):
    """Diagnostics of one ``tell`` (``None``: not reported by this optimizer)."""

    model_type: str | None = None
    kl_mean: float | None = None
    kl_cov: float | None = None
    entropy: float | None = None
    step_size_factor: float | None = None
    accepted_mean: bool | None = None
    accepted_cov: bool | None = None
    #: samples whose fitness was NaN/±inf (replaced by the base class's non-finite policy)
    n_nonfinite: int = 0
    #: ``True`` when the batch had no finite value and the update was skipped
    skipped: bool | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def fields_(cls) -> tuple[str, ...]:
        """The named fields (everything but ``extra``)."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "extra")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Diagnostics:
        """Named keys into fields, the rest into ``extra``."""
        if isinstance(values, Diagnostics):
            return values
        names = cls.fields_()
        known = {k: v for k, v in values.items() if k in names}
        return cls(**known, extra={k: v for k, v in values.items() if k not in names})

    def replace(self, **changes: Any) -> Diagnostics:
        """A copy with some values changed; unknown names go into ``extra``."""
        names = self.fields_()
        own = {k: v for k, v in changes.items() if k in names}
        other = {k: v for k, v in changes.items() if k not in names}
        out = dataclasses.replace(self, **own)
        return out.with_extra(**other) if other else out

    def with_extra(self, **values: Any) -> Diagnostics:
        """A copy with more ``extra`` entries (a named field given here is set instead)."""
        names = self.fields_()
        if any(k in names for k in values):
            return self.replace(**values)
        return dataclasses.replace(self, extra={**self.extra, **values})

    # -- Mapping ---------------------------------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        if key in self.extra:
            return self.extra[key]
        if key in self.fields_():
            value = getattr(self, key)
            if value is not None:
                return value
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        yield from (k for k in self.fields_() if getattr(self, k) is not None)
        yield from self.extra

    def __len__(self) -> int:
        return sum(1 for _ in self)
