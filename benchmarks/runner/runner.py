"""Run a grid of trials: skip what the store has done, claim the rest, execute, record, show progress.

``rerun`` claims finished runs too, without touching their results: each one is replaced only when
its new attempt is complete (:meth:`Store.record`). An interrupted rerun leaves its unfinished runs
claimed; a later call without ``rerun`` finishes exactly those.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from tqdm.auto import tqdm

from benchmarks.runner.executors import LocalExecutor, RayExecutor
from benchmarks.runner.grid import TrialSpec
from benchmarks.runner.provenance import git_sha, package_versions
from benchmarks.runner.store import Store
from benchmarks.runner.trial import execute_trial, trial_payload


@dataclass
class GridReport:
    """What a call of :func:`run_grid` did."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)  # (label, last line of the error)
    resumed_reruns: int = 0  # finished runs with a claimed, unrecorded rerun that this call ran again


def _label(spec: TrialSpec) -> str:
    return f"{spec.algo}@{spec.task}#s{spec.seed}"


def run_grid(
    specs: Sequence[TrialSpec],
    store: Store,
    executor: LocalExecutor | RayExecutor,
    progress: bool = True,
    rerun: bool = False,
) -> GridReport:
    """Run every spec whose run is not ``done`` or has a pending claim (``rerun``: every spec); counts and failures."""
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("the grid contains duplicate trials (same experiment, task, algorithm, seed and settings)")
    status, pending = store.statuses(ids), store.pending(ids)
    todo = list(specs) if rerun else [s for s in specs if status.get(s.run_id) != "done" or s.run_id in pending]
    report = GridReport(total=len(specs), skipped=len(specs) - len(todo))
    if not rerun:
        report.resumed_reruns = sum(status.get(s.run_id) == "done" for s in todo)
    if not todo:
        return report
    store.claim_many(todo, git_sha(), package_versions())  # one transaction: all claimed or none
    best: dict[str, tuple[float, str]] = {}
    bar = tqdm(total=len(specs), initial=report.skipped, desc="runs", unit="run", disable=not progress, smoothing=0)
    try:
        for i, result in executor.run(execute_trial, [trial_payload(s, store.path) for s in todo]):
            spec = todo[i]
            replaced = store.record(spec.run_id, result)
            if result["status"] == "done":
                report.done += 1
                rows = result["iterations"]
                final = next((r["mean_return"] for r in reversed(rows) if r["mean_return"] is not None), None)
                if final is not None and math.isfinite(final) and final > best.get(spec.task, (-math.inf, ""))[0]:
                    best[spec.task] = (final, spec.algo)
                value, algo = best.get(spec.task, (math.nan, "-"))
                bar.set_postfix_str(f"best {spec.task}: {value:.4g} ({algo})", refresh=False)
            else:
                err = (result.get("error") or "").strip().splitlines()
                msg = err[-1] if err else "unknown error"
                report.failed.append((_label(spec), msg if replaced else f"{msg} (the previous result is kept)"))
                bar.set_postfix_str(f"FAILED {_label(spec)}", refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return report


def summarize(report: GridReport) -> str:
    """One-paragraph text summary of a :class:`GridReport`."""
    lines = [f"{report.total} runs: {report.done} run now, {report.skipped} already done, {len(report.failed)} failed"]
    if report.resumed_reruns:
        lines[0] += f"; resumed the interrupted rerun of {report.resumed_reruns} finished run(s)"
    lines += [f"  FAILED {label}: {err}" for label, err in report.failed]
    return "\n".join(lines)
