"""Run a grid of trials: skip what the store has done, claim the rest, execute, record, show progress.

``rerun`` claims finished runs too, without touching their results: each one is replaced only when
its new attempt is complete (:meth:`Store.record`). An interrupted rerun leaves its unfinished runs
claimed; a later call without ``rerun`` finishes exactly those.

Runs claimed by another live runner on the same database are left to it (reported as ``taken``);
while a grid runs, a background thread renews this runner's leases, and when it ends (also by an
exception or Ctrl-C) the claims it did not finish are released for the next runner.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

from tqdm.auto import tqdm

from benchmarks.runner.executors import LocalExecutor, RayExecutor
from benchmarks.runner.grid import TrialSpec
from benchmarks.runner.provenance import git_sha, package_versions
from benchmarks.runner.store import LEASE_SECONDS, GridTaken, LeaseLost, Store
from benchmarks.runner.trial import execute_trial, trial_payload


@dataclass
class GridReport:
    """What a call of :func:`run_grid` did."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)  # (label, last line of the error)
    resumed_reruns: int = 0  # finished runs with a claimed, unrecorded rerun that this call ran again
    taken: list[tuple[str, str]] = field(default_factory=list)  # (label, owner) left to another runner


class _LeaseKeeper(threading.Thread):
    """Renews a runner's leases every quarter lease, on its own connection, until stopped."""

    def __init__(self, store: Store, run_ids: Sequence[str], lease: float) -> None:
        super().__init__(daemon=True, name="pszoo-lease")
        self.path, self.owner, self.ids, self.lease = store.path, store.owner, list(run_ids), lease
        self.done: set[str] = set()
        self.stop = threading.Event()

    def run(self) -> None:
        store = Store(self.path)
        store.owner = self.owner
        try:
            while not self.stop.wait(self.lease / 4):
                store.renew([i for i in self.ids if i not in self.done], self.lease)
        finally:
            store.close()


def _label(spec: TrialSpec) -> str:
    return f"{spec.algo}@{spec.task}#s{spec.seed}"


def run_grid(
    specs: Sequence[TrialSpec],
    store: Store,
    executor: LocalExecutor | RayExecutor,
    progress: bool = True,
    rerun: bool = False,
    lease: float = LEASE_SECONDS,
) -> GridReport:
    """Run every spec whose run is not ``done`` or has a pending claim (``rerun``: every spec); counts and failures.

    Raises :class:`GridTaken` when every such run is claimed by another live runner."""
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
    taken = store.claim_many(todo, git_sha(), package_versions(), lease)  # one transaction: all claimed or none
    if taken:
        held = {s.run_id for s, _ in taken}
        report.taken = [(_label(s), owner) for s, owner in taken]
        todo = [s for s in todo if s.run_id not in held]
        if not todo:
            owners = sorted({owner for _, owner in taken})
            raise GridTaken(
                f"all {len(taken)} run(s) left to do in {store.path} are claimed by another runner "
                f"({', '.join(owners)}, as host:pid:start); wait for it to finish, or stop it and run again"
            )
    keeper = _LeaseKeeper(store, [s.run_id for s in todo], lease)
    keeper.start()
    best: dict[str, tuple[float, str]] = {}
    bar = tqdm(total=len(specs), initial=report.skipped, desc="runs", unit="run", disable=not progress, smoothing=0)
    try:
        for i, result in executor.run(execute_trial, [trial_payload(s, store.path) for s in todo]):
            spec = todo[i]
            keeper.done.add(spec.run_id)
            try:
                replaced = store.record(spec.run_id, result)
            except LeaseLost as exc:
                report.failed.append((_label(spec), f"{exc}; this result is not recorded"))
                bar.update(1)
                continue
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
        keeper.stop.set()
        keeper.join()
        store.release([s.run_id for s in todo if s.run_id not in keeper.done])
    return report


def summarize(report: GridReport) -> str:
    """One-paragraph text summary of a :class:`GridReport`."""
    lines = [f"{report.total} runs: {report.done} run now, {report.skipped} already done, {len(report.failed)} failed"]
    if report.resumed_reruns:
        lines[0] += f"; resumed the interrupted rerun of {report.resumed_reruns} finished run(s)"
    if report.taken:
        owners = sorted({owner for _, owner in report.taken})
        lines.append(f"  {len(report.taken)} run(s) left to another runner on this database: {', '.join(owners)}")
    lines += [f"  FAILED {label}: {err}" for label, err in report.failed]
    return "\n".join(lines)
