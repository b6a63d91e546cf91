"""torchrl's step-to-next-step move (``step_mdp``) by plain dict operations, for envs whose data are
plain ``TensorDict`` trees of tensors.

:class:`FastStepMDP` wraps the env's own ``torchrl.envs.utils._StepMDP`` (the object
``EnvBase.step_and_maybe_reset`` and the collectors call after every step) and returns what it
returns — the root entries of the step's TensorDict except ``"next"``, the done, ``"_reset"`` and
reward keys (nested TensorDicts as shallow copies: a new structure over the same tensors), with the
observation, done and state keys of ``"next"`` placed over them — built from the key trees that
``_StepMDP`` precomputed, with one ``TensorDict._new_unsafe`` per nested level instead of
tensordict's generic ``empty`` / ``_set_str`` / ``copy`` calls (about a third of its cost).
Anything else — lazy stacks, named or locked TensorDicts, non-tensor data, TensorDict subclasses,
missing nested entries — goes to ``_StepMDP`` itself, so every input gets torchrl's result
(tests/test_swarm_torchrl.py compares the two, leaf by leaf).
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase

_NO = object()


class _Fallback(Exception):
    """The input is not a plain TensorDict tree of tensors: torchrl's generic path handles it."""


def _plain(td: Any) -> bool:
    return type(td) is TensorDict and not td.is_locked and not td._has_names()


def _shallow(td: TensorDict) -> TensorDict:
    """``td.copy()`` (a new structure over the same tensors) of a plain tree, without tensordict's
    generic clone machinery."""
    return TensorDict._new_unsafe(_entries_of(td), batch_size=td.batch_size, device=td.device)


def _entries_of(td: TensorDict) -> dict[str, Any]:
    """A new entry dict of ``td``: its tensors, shallow copies of its nested levels."""
    entries = {}
    for key, value in td._tensordict.items():
        if type(value) is TensorDict:
            if not _plain(value):
                raise _Fallback
            value = _shallow(value)
        elif type(value) is not torch.Tensor and not isinstance(value, torch.nn.Parameter):
            raise _Fallback
        entries[key] = value
    return entries


class _Borrowed:
    """A nested TensorDict of the input kept whole where ``"next"`` has the same nested entry: the
    merge in :func:`_place` builds its new structure (no shallow copy made and dropped first)."""

    __slots__ = ("td",)

    def __init__(self, td: TensorDict) -> None:
        self.td = td


def _exclude(tree: dict, td: TensorDict, merge: dict | None) -> dict[str, Any]:
    """The entries of ``td`` not excluded by ``tree`` (``None`` leaf: drop; sub-tree: recurse); nested
    TensorDicts kept whole are shallow copies, as torchrl's ``_StepMDP._exclude`` (or
    :class:`_Borrowed` where ``merge``, the next-tree at this level, merges into them)."""
    out: dict[str, Any] = {}
    for key, value in td._tensordict.items():
        sub = tree.get(key, _NO)
        if type(value) is TensorDict:
            if not _plain(value):
                raise _Fallback
            into = merge.get(key) if merge is not None else None
            if sub is _NO:
                out[key] = _Borrowed(value) if type(into) is dict else _shallow(value)
            elif sub is not None:
                kept = _exclude(sub, value, into if type(into) is dict else None)
                if kept:  # torchrl drops a nested entry left empty
                    out[key] = TensorDict._new_unsafe(kept, batch_size=value.batch_size, device=value.device)
        elif type(value) is not torch.Tensor and not isinstance(value, torch.nn.Parameter):
            raise _Fallback  # non-tensor data (cloned by torchrl), subclasses
        elif sub is _NO:
            out[key] = value
    return out


def _place(tree: dict, src: TensorDict, dst: dict[str, Any]) -> None:
    """Put the entries of ``src`` named by ``tree`` into ``dst`` (absent leaves are skipped, as torchrl
    allows), merging nested levels into the entries ``dst`` already has (``_StepMDP._grab_and_place``)."""
    entries = src._tensordict
    for key, sub in tree.items():
        val = entries.get(key, None)
        if val is None:
            if sub is not None:
                raise _Fallback
            continue
        if type(val) is TensorDict:
            if not _plain(val):
                raise _Fallback
            if sub is None:
                dst[key] = _shallow(val)
                continue
            cur = dst.get(key, None)
            borrowed = type(cur) is _Borrowed
            if borrowed:
                cur = cur.td
            elif cur is not None and not _plain(cur):
                raise _Fallback
            if cur is None or cur.batch_size != val.batch_size:
                merged, device = {}, val.device
            else:  # a borrowed level is the input's (its nested levels copied); else this call's own copy
                merged = _entries_of(cur) if borrowed else dict(cur._tensordict)
                device = cur.device
            _place(sub, val, merged)
            dst[key] = TensorDict._new_unsafe(merged, batch_size=val.batch_size, device=device)
        elif sub is not None or type(val) is not torch.Tensor:
            raise _Fallback
        else:
            dst[key] = val


class FastStepMDP:
    """``generic(td)`` (a ``torchrl.envs.utils._StepMDP`` with ``keep_other=True``) for plain
    TensorDict trees by dict operations; other inputs go to ``generic`` itself."""

    def __init__(self, generic: Any) -> None:
        if not generic.keep_other:
            raise ValueError("FastStepMDP reproduces _StepMDP(keep_other=True) only")
        self.generic = generic
        self._exclude_tree = generic.exclude_from_root
        self._next_tree = generic.keys_from_next

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not _plain(tensordict):
            return self.generic(tensordict)
        nxt = tensordict._tensordict.get("next", None)
        if not _plain(nxt):
            return self.generic(tensordict)
        try:
            root = _exclude(self._exclude_tree, tensordict, self._next_tree)
            _place(self._next_tree, nxt, root)
        except _Fallback:
            return self.generic(tensordict)
        return TensorDict._new_unsafe(root, batch_size=tensordict.batch_size, device=tensordict.device)


__all__ = ["FastStepMDP"]
