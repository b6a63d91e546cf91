"""The BBOB track's summary table: first hits of the 51 precision targets, one row per run and target.

Columns :data:`CSV_COLUMNS` = ``algo,function,dim,instance,target,evals``: ``target`` one of
:data:`~benchmarks.bbob.suite.TARGETS`, ``evals`` the evaluations until it was first reached
(``inf`` if never). ``pszoo bbob`` writes it as ``summary.csv`` from its runs in the store; it is
read here — the one reader of that file (the leaderboard's ECDFs use :func:`read_frame`).
:func:`frame_from_runs` builds the table from runner runs (the track's, and ``pszoo bench``'s BBOB
runs), from the first hits the protocols store in a run's last row (``extra["target_hits"]``).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.bbob.suite import TARGETS, parse_id

CSV_COLUMNS = ("algo", "function", "dim", "instance", "target", "evals")


def write_summary(path: Path, frame: pd.DataFrame) -> None:
    """Write the summary table ``frame`` (columns :data:`CSV_COLUMNS`) to ``path``, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for algo, f_id, dim, inst, target, evals in frame[list(CSV_COLUMNS)].itertuples(index=False):
            runtime = "inf" if math.isinf(evals) else int(evals)
            w.writerow([algo, int(f_id), int(dim), int(inst), f"{target:.10g}", runtime])
    tmp.replace(path)


def read_frame(path: str | os.PathLike[str]) -> pd.DataFrame:
    """The summary as a DataFrame, checked for its columns; ``evals`` as float (``inf`` = never reached)."""
    df = pd.read_csv(path)
    missing = [c for c in CSV_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; expected {list(CSV_COLUMNS)}")
    df["evals"] = pd.to_numeric(df["evals"], errors="coerce").astype(float).fillna(np.inf)
    return df


def frame_from_runs(runs: Iterable[tuple[str, str, Mapping[str, Any]]]) -> pd.DataFrame:
    """The summary table of runner runs, one ``(algo label, task id, last row's extra)`` each; runs
    without ``target_hits`` (stored before the runner tracked them) are left out."""
    records = []
    for algo, task, extra in runs:
        hits = extra.get("target_hits")
        if hits is None:
            continue
        if len(hits) != len(TARGETS):
            raise ValueError(f"run of {algo!r} on {task!r}: {len(hits)} target hits, expected {len(TARGETS)}")
        function, dim, instance = parse_id(task)
        for target, hit in zip(TARGETS, hits):
            records.append((algo, function, dim, instance, float(target), math.inf if hit is None else float(hit)))
    return pd.DataFrame.from_records(records, columns=list(CSV_COLUMNS))


def read_summary(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The summary as dicts with typed values (``evals`` is ``math.inf`` if never reached)."""
    df = read_frame(path)
    return [
        {
            "algo": str(r.algo),
            "function": int(r.function),
            "dim": int(r.dim),
            "instance": int(r.instance),
            "target": float(r.target),
            "evals": float(r.evals),
        }
        for r in df.itertuples(index=False)
    ]
