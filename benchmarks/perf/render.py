"""Render README's performance table from the committed records (``benchmarks/perf/results/*.json``).

Every row with ``headline: true`` of every record becomes one table row: what was compared, why
both sides did the same work, both sides' rates per CPU-second, the ratio, the target (with a
verdict where it is a ratio bound), and the record it came from (file, row key, commit, date, load).
The table sits between :data:`BEGIN` and :data:`END` in README.md; nothing else is touched.
``tests/test_perf_records.py`` checks that the committed README is exactly what this renders. ::

    python -m benchmarks.perf.render            # rewrite README.md's table
    python -m benchmarks.perf.render --check    # exit 1 if README.md's table is out of date
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from benchmarks.perf.record import REPO, RESULTS, Side, fmt_rate, fmt_ratio, load_records

README = REPO / "README.md"
BEGIN = "<!-- perf-table:begin (rendered by python -m benchmarks.perf.render; do not edit) -->"
END = "<!-- perf-table:end -->"
#: table order: these records first (in this order), then the rest alphabetically
ORDER = ("trpo_bench", "swarm_bench", "ecosystem_bench", "optim_bench", "episodic_bench", "fancy_gym_anchor")
HEADER = (
    "| comparison | equal work | ours, per CPU-second | baseline, per CPU-second | ratio (CPU) | target | record |",
    "|---|---|---:|---:|---:|---|---|",
)
_BOUND = re.compile(r"^\s*(>=|<=)\s*([0-9.]+)\s*(.*)$")


def verdict(row: dict[str, Any]) -> str:
    """The row's target with "met" / "not met" where it is a bound: on the ratio (``>= 5x``, ``>= 0.5``)
    or, with any other unit, on ours' rate per CPU-second (``>= 5000 env steps per CPU-s``)."""
    target = row["target"]
    m = _BOUND.match(target)
    if not m:
        return target or "—"
    op, bound, unit = m.group(1), float(m.group(2)), m.group(3).strip()
    if unit == "s wall":  # a bound on the whole run's wall time (ours' summed wall seconds)
        value = sum(Side(**row["ours"]).wall_s)
    else:
        value = row["ratio"] if unit in ("", "x") else Side(**row["ours"]).rate_cpu
    ok = value >= bound if op == ">=" else value <= bound
    typed = f"{bound:,.0f}".replace(",", " ") if bound.is_integer() else m.group(2)
    shown = f"{m.group(2)}×" if unit in ("", "x") else f"{typed} {unit}"
    text = f"{'≥' if op == '>=' else '≤'} {shown} — {'met' if ok else '**not met**'}"
    if unit == "s wall":
        text += f" ({value:,.0f} s)".replace(",", " ")
    if not ok and unit in ("", "x") and float(fmt_ratio(value)) == bound:  # the rounded ratio hides the miss
        text += f" ({value:.4f} before rounding)"
    return text


def provenance(rec: dict[str, Any], key: str) -> str:
    """The record cell: file link, row key, commit (dirty named plainly), date, load before -> after."""
    sha = rec["git"]["sha"][:7] + (" (dirty tree)" if rec["git"]["dirty"] else "")
    date = rec["date"][:16].replace("T", " ") + " UTC"
    load = f"load {rec['load_before'][0]:.1f} → {rec['load_after'][0]:.1f}"
    note = f"; {rec['note']}" if rec["note"] else ""
    return f"[{rec['name']}](benchmarks/perf/results/{rec['name']}.json) `{key}`, {sha}, {date}, {load}{note}"


def table_row(rec: dict[str, Any], row: dict[str, Any]) -> str:
    o, b = Side(**row["ours"]), Side(**row["baseline"])
    cells = (
        row["label"],
        row["equal_work"],
        f"{fmt_rate(o.rate_cpu)} {o.unit}",
        f"{b.label}: {fmt_rate(b.rate_cpu)}",
        f"**{fmt_ratio(row['ratio'])}×**",
        verdict(row),
        provenance(rec, row["key"]),
    )
    for c in cells:
        if "|" in c or "\n" in c:
            raise ValueError(f"record {rec['name']!r} row {row['key']!r}: a cell holds '|' or a newline: {c!r}")
    return "| " + " | ".join(cells) + " |"


def ordered(records: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    first = [records[n] for n in ORDER if n in records]
    return first + [records[n] for n in sorted(records) if n not in ORDER]


def table(records: dict[str, dict[str, Any]]) -> str:
    """The Markdown table of every headline row, with the command line of each record below it."""
    lines = list(HEADER)
    for rec in ordered(records):
        lines += [table_row(rec, row) for row in rec["rows"] if row["headline"]]
    lines += ["", "Commands that produced the records (`make perf` re-runs them and re-renders this table):", ""]
    lines += [f"- `{rec['command']}`" for rec in ordered(records)]
    return "\n".join(lines)


def render(text: str, records: dict[str, dict[str, Any]]) -> str:
    """``text`` (README.md's) with the part between the markers replaced by :func:`table`."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"README.md must hold exactly one {BEGIN!r} ... {END!r} pair")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{table(records)}\n{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only check that README.md is up to date")
    p.add_argument("--results", type=Path, default=RESULTS)
    p.add_argument("--readme", type=Path, default=README)
    a = p.parse_args(argv)
    text = a.readme.read_text()
    new = render(text, load_records(a.results))
    if a.check:
        if new != text:
            print(f"{a.readme.name}: the performance table is out of date; run python -m benchmarks.perf.render")
            return 1
        return 0
    if new != text:
        a.readme.write_text(new)
    print(f"{a.readme.name}: performance table rendered from {a.results.name}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
