"""Run a grid of trials: skip what the store has done, claim the rest, execute, record, show progress."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

from tqdm.auto import tqdm

from benchmarks.runner.executors import LocalExecutor, RayExecutor
from benchmarks.runner.grid import TrialSpec
from benchmarks.runner.provenance import git_sha, package_versions
from benchmarks.runner.store import Store
from benchmarks.runner.trial import execute_trial


@dataclass
class GridReport:
    """What a call of :func:`run_grid` did."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)  # (label, first line of the error)


def _label(spec: TrialSpec) -> str:
    return f"{spec.algo}@{spec.task}#s{spec.seed}"


def run_grid(
    specs: Sequence[TrialSpec],
    store: Store,
    executor: LocalExecutor | RayExecutor,
    progress: bool = True,
    rerun: bool = False,
) -> GridReport:
    """Run every spec whose run is not ``done`` in ``store`` (``rerun``: every spec); counts and failures."""
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("the grid contains duplicate trials (same experiment, task, algorithm, seed and settings)")
    status = store.statuses(ids)
    todo = list(specs) if rerun else [s for s in specs if status.get(s.run_id) != "done"]
    report = GridReport(total=len(specs), skipped=len(specs) - len(todo))
    if not todo:
        return report
    sha, versions = git_sha(), package_versions()
    for s in todo:
        store.claim(s, sha, versions)
    best: dict[str, tuple[float, str]] = {}
    bar = tqdm(total=len(specs), initial=report.skipped, desc="runs", unit="run", disable=not progress, smoothing=0)
    try:
        for i, result in executor.run(execute_trial, [asdict(s) for s in todo]):
            spec = todo[i]
            store.record(spec.run_id, result)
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
                report.failed.append((_label(spec), err[-1] if err else "unknown error"))
                bar.set_postfix_str(f"FAILED {_label(spec)}", refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return report


def summarize(report: GridReport) -> str:
    """One-paragraph text summary of a :class:`GridReport`."""
    lines = [f"{report.total} runs: {report.done} run now, {report.skipped} already done, {len(report.failed)} failed"]
    lines += [f"  FAILED {label}: {err}" for label, err in report.failed]
    return "\n".join(lines)
