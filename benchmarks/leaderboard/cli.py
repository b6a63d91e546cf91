"""``pszoo leaderboard [--db PATH] [--out DIR] [--bbob-summary CSV] [--experiments ...]``."""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from benchmarks.leaderboard.data import load_groups, provenance
from benchmarks.leaderboard.ecdf import read_summary
from benchmarks.leaderboard.render import build, write
from benchmarks.runner.cli import DEFAULT_DB
from benchmarks.runner.store import Store

DEFAULT_OUT = "leaderboard"
DEFAULT_BBOB_SUMMARY = "results/bbob/summary.csv"


def leaderboard_main(argv: Sequence[str]) -> int:
    """Render the leaderboard from the results store (and the BBOB summary if present)."""
    p = argparse.ArgumentParser(prog="pszoo leaderboard", description="render leaderboard/ from the results store")
    p.add_argument("--db", nargs="+", default=[DEFAULT_DB], help=f"results database(s) (default {DEFAULT_DB})")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT}/)")
    p.add_argument("--bbob-summary", default=DEFAULT_BBOB_SUMMARY, help="BBOB track summary CSV (used if present)")
    p.add_argument("--experiments", nargs="+", default=None, help="only these experiment names")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples for the tables")
    p.add_argument("--curve-reps", type=int, default=300, help="bootstrap resamples per curve point")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    p.add_argument("--swarm-eval", default=None, help="folder of `pszoo swarm-eval` results to add (swarm page)")
    args = p.parse_args(argv)
    groups, prov, experiments = [], {"git_sha": {}, "versions": {}, "status": {}}, {}
    for db in args.db:
        if not Path(db).exists():
            print(f"pszoo leaderboard: no results database at {db}; run `pszoo bench CONFIG` first", file=sys.stderr)
            return 2
        with Store(db) as store:
            groups += load_groups(store, args.experiments)
            experiments.update(store.experiments())
            _merge(prov, provenance(store, args.experiments))
    summary = Path(args.bbob_summary)
    bbob = read_summary(summary) if summary.exists() else None
    out = Path(args.out)
    sections = build(
        groups,
        out,
        prov,
        bbob,
        reps=args.reps,
        curve_reps=args.curve_reps,
        seed=args.seed,
        source=", ".join(args.db),
        experiments=experiments,
        command=shlex.join(["pszoo", "leaderboard", *argv]),
    )
    if args.swarm_eval:  # evaluation sections before the provenance (their figures after build's plot cleanup)
        from benchmarks.leaderboard.swarm_eval import eval_sections

        sections[-1:-1] = eval_sections(args.swarm_eval, out)
    md, page = write(sections, out)
    extra = f" + BBOB ECDFs from {summary}" if bbob is not None else ""
    print(f"wrote {md} and {page} ({len(groups)} task table(s){extra})")
    return 0


def _merge(into: dict, prov: dict) -> None:
    for k, n in prov["git_sha"].items():
        into["git_sha"][k] = into["git_sha"].get(k, 0) + n
    for k, n in prov["status"].items():
        into["status"][k] = into["status"].get(k, 0) + n
    for k, v in prov["versions"].items():
        into["versions"][k] = sorted(set(into["versions"].get(k, [])) | set(v))
