"""Build the leaderboard (tables + figures) and write it as Markdown and as a self-contained HTML page.

The page content is built once as a list of :class:`Section` objects, then rendered twice: to
``README.md`` (GitHub Markdown) and to ``index.html`` (inline CSS, no scripts, images as relative
``plots/*.png`` files, so it works from ``file://``).
"""

from __future__ import annotations

import datetime as dt
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.leaderboard import plots
from benchmarks.leaderboard.data import Group
from benchmarks.leaderboard.ecdf import ecdfs
from benchmarks.leaderboard.stats import Estimate, iqm_ci

PLOTS_DIR = "plots"


@dataclass
class Table:
    """A table: caption, header cells and rows of cells (strings)."""

    caption: str
    header: list[str]
    rows: list[list[str]]


@dataclass
class Section:
    """A heading with paragraphs, tables and images (paths relative to the output folder)."""

    title: str
    level: int = 2
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    images: list[tuple[str, str]] = field(default_factory=list)  # (relative path, alt text)


def fmt(x: float) -> str:
    """Compact number: 4 significant digits, scientific for very large/small magnitudes."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    ax = abs(x)
    if ax and (ax >= 1e5 or ax < 1e-3):
        return f"{x:.3e}"
    return f"{x:.4g}"


def cell(e: Estimate | None) -> str:
    """``IQM [low, high]``."""
    if e is None:
        return "–"
    return f"{fmt(e.value)} [{fmt(e.low)}, {fmt(e.high)}]"


def _value(run: dict[str, Any], key: str) -> float:
    """A run's metric; ``opt_ms_per_iter`` is the optimizer time per iteration in ms (cf. thesis Table 5.1)."""
    if key == "opt_ms_per_iter":
        if run["opt_time"] is None or not run["n_iterations"]:
            return np.nan
        return 1000.0 * float(run["opt_time"]) / int(run["n_iterations"])
    return np.nan if run[key] is None else float(run[key])


def _column(group: Group, key: str) -> dict[str, np.ndarray]:
    return {a: np.array([_value(r, key) for r in runs], dtype=np.float64) for a, runs in group.runs.items()}


def group_table(group: Group, reps: int, seed: int) -> Table:
    """The ranked table of one group: IQM [95 % CI] of the final metrics per algorithm."""
    ret = iqm_ci(_column(group, "final_mean_return"), reps=reps, seed=seed)
    cols: list[tuple[str, dict[str, Estimate]]] = []
    if group.is_bbob:
        ret_title = "f − f_opt of the mean"
        cols.append(("mean reached 1e-8", iqm_ci(_column(group, "final_mean_success"), reps=reps, seed=seed)))
    else:
        ret_title = "return of the mean"
        cols.append(("sample return", iqm_ci(_column(group, "final_sample_return"), reps=reps, seed=seed)))
        cols.append(("success rate", iqm_ci(_column(group, "final_success_rate"), reps=reps, seed=seed)))
        if group.has_collision:
            cols.append(("collision rate", iqm_ci(_column(group, "final_collision_rate"), reps=reps, seed=seed)))
    cols.append((group.budget_unit, iqm_ci(_column(group, "evaluations"), reps=reps, seed=seed)))
    cols.append(("wall time [s]", iqm_ci(_column(group, "wall_time"), reps=reps, seed=seed)))
    cols.append(("optimizer ms/iter", iqm_ci(_column(group, "opt_ms_per_iter"), reps=reps, seed=seed)))
    order = sorted(group.runs, key=lambda a: -ret[a].value if a in ret else math.inf)
    rows = []
    for rank, algo in enumerate(order, 1):
        r = ret.get(algo)
        if r is not None and group.is_bbob:
            r = r.negated()
        rows.append([str(rank), algo, cell(r), *(cell(c.get(algo)) for _, c in cols), str(len(group.runs[algo]))])
    where = "of the samples at the final iteration" if not group.is_bbob else "at the final iteration"
    caption = (
        f"{group.label()} — IQM over seeds with 95 % stratified bootstrap CI (rliable, {reps} resamples) "
        f"of the final {ret_title} and the rates {where}; ranked by the {ret_title}. "
        "Optimizer ms/iter: ask + tell without the episodes (cf. thesis Table 5.1)."
    )
    return Table(caption, ["#", "algorithm", ret_title, *(t for t, _ in cols), "seeds"], rows)


def build(
    groups: Sequence[Group],
    out_dir: Path,
    provenance: dict[str, Any],
    bbob: pd.DataFrame | None = None,
    reps: int = 2000,
    curve_reps: int = 300,
    seed: int = 0,
    source: str = "",
    experiments: dict[str, dict[str, Any]] | None = None,
    command: str = "",
) -> list[Section]:
    """All sections of the page; writes the figures under ``out_dir/plots``.

    Groups on swarm tasks get the swarm subsections of :mod:`benchmarks.leaderboard.swarm`
    (thesis-style curves and a final-return table per experiment and task id) instead of one
    table per task label.
    """
    from benchmarks.leaderboard.swarm import is_swarm_group, swarm_sections, thesis_ordering

    plot_dir = out_dir / PLOTS_DIR
    plot_dir.mkdir(parents=True, exist_ok=True)
    for old in plot_dir.glob("*.png"):
        old.unlink()
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    intro = Section("policy-search-zoo leaderboard", level=1)
    intro.paragraphs.append(
        f"Generated {stamp} from {source or 'the results store'}. Every table states its budget and seed count; "
        "values are interquartile means (IQM) over seeds with 95 % stratified bootstrap confidence intervals "
        "(rliable, Agarwal et al. 2021), as in the thesis."
    )
    if command:
        intro.paragraphs.append(f"Rendered with: {command}")
    sections = [intro]
    if not groups:
        intro.paragraphs.append("No finished runs in the store yet.")
    for exp in sorted({g.experiment for g in groups}):
        head = Section(f"Experiment {exp}", level=2)
        info = (experiments or {}).get(exp)
        if info:
            if info.get("description"):
                head.paragraphs.append(str(info["description"]))
            head.paragraphs.append(f"Config: {info.get('source')}. Run with: " + " ; ".join(info["commands"]))
        sections.append(head)
        swarm = [g for g in groups if g.experiment == exp and is_swarm_group(g)]
        if swarm:
            ordering = thesis_ordering((info or {}).get("source"))
            sections.extend(
                swarm_sections(swarm, plot_dir, reps=reps, curve_reps=curve_reps, seed=seed, ordering=ordering)
            )
        for g in (g for g in groups if g.experiment == exp and not is_swarm_group(g)):
            s = Section(f"{g.task} — {g.task_id}", level=3)
            s.paragraphs.append(f"{g.label()}.")
            s.tables.append(group_table(g, reps, seed))
            img = plots.learning_curves(g, plot_dir / f"curves-{g.slug}.png", reps=curve_reps, seed=seed)
            s.images.append((f"{PLOTS_DIR}/{img.name}", f"learning curves of {exp} / {g.task}, {g.label()}"))
            sections.append(s)
    if bbob is not None and len(bbob):
        sections.extend(bbob_sections(bbob, plot_dir))
    sections.append(provenance_section(provenance))
    return sections


def bbob_sections(df: pd.DataFrame, plot_dir: Path) -> list[Section]:
    """ECDF figures per dimension: all functions together, then one panel per function."""
    s = Section("BBOB runtime ECDFs", level=2)
    s.paragraphs.append(
        "From the BBOB track's summary (`results/bbob/summary.csv`): fraction of (run, target) pairs reached "
        "within FEvals/DIM evaluations, 51 targets 10^2 … 10^-8. Run counts per algorithm in the legends."
    )
    out = [s]
    for dim in sorted(int(d) for d in df["dim"].unique()):
        funcs = sorted(int(f) for f in df.loc[df["dim"] == dim, "function"].unique())
        panels = {"all functions": ecdfs(df, dim)}
        panels.update({f"f{f}": ecdfs(df, dim, [f]) for f in funcs})
        path = plots.ecdf_figure(panels, dim, plot_dir / f"bbob-ecdf-{dim}d.png")
        n_runs = max((c.runs for c in panels["all functions"].values()), default=0)
        sub = Section(f"BBOB {dim}-D", level=3)
        sub.paragraphs.append(f"{len(funcs)} function(s), up to {n_runs} runs per algorithm.")
        sub.images.append((f"{PLOTS_DIR}/{path.name}", f"BBOB runtime ECDFs in {dim}-D"))
        out.append(sub)
    return out


def provenance_section(prov: dict[str, Any]) -> Section:
    """Git commits, package versions and run statuses behind the page."""
    s = Section("Provenance", level=2)
    status = ", ".join(f"{n} {k}" for k, n in sorted(prov.get("status", {}).items())) or "no runs"
    s.paragraphs.append(f"Runs in the store: {status} (only `done` runs are shown).")
    s.tables.append(
        Table("Git commits of the shown runs", ["git SHA", "runs"], [[k, str(v)] for k, v in prov["git_sha"].items()])
    )
    s.tables.append(
        Table(
            "Package versions of the shown runs",
            ["package", "version(s)"],
            [[k, ", ".join(v)] for k, v in prov["versions"].items()],
        )
    )
    return s


# --------------------------------------------------------------------------- writers
def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(sections: Sequence[Section]) -> str:
    """GitHub Markdown of the page."""
    out: list[str] = []
    for s in sections:
        out += ["#" * s.level + " " + s.title, ""]
        for p in s.paragraphs:
            out += [p, ""]
        for t in s.tables:
            out += [f"*{_md_cell(t.caption)}*", ""]
            out.append("| " + " | ".join(_md_cell(h) for h in t.header) + " |")
            out.append("|" + "|".join("---" for _ in t.header) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in t.rows]
            out.append("")
        for src, alt in s.images:
            out += [f"![{alt}]({src})", ""]
    return "\n".join(out).rstrip() + "\n"


CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1400px;
       padding: 0 1em; color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #aaa; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.9em; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 0.3em; max-width: 1100px; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f0f0f0; } td:nth-child(2) { text-align: left; font-weight: 600; }
tbody tr:nth-child(even) { background: #fafafa; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0 1.5em; border: 1px solid #eee; }
"""


def to_html(sections: Sequence[Section], title: str = "policy-search-zoo leaderboard") -> str:
    """A self-contained HTML page (inline CSS, no scripts, relative image paths)."""
    e = html.escape
    body: list[str] = []
    for s in sections:
        body.append(f"<h{s.level}>{e(s.title)}</h{s.level}>")
        body += [f"<p>{e(p)}</p>" for p in s.paragraphs]
        for t in s.tables:
            body.append(f"<table><caption>{e(t.caption)}</caption>")
            body.append("<thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in t.header) + "</tr></thead><tbody>")
            body += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in t.rows]
            body.append("</tbody></table>")
        body += [f'<img src="{e(src)}" alt="{e(alt)}">' for src, alt in s.images]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f'<link rel="icon" href="data:,"><title>{e(title)}</title><style>{CSS}</style></head>\n<body>\n'
        + "\n".join(body)
        + "\n</body></html>\n"
    )


def write(sections: Sequence[Section], out_dir: Path) -> tuple[Path, Path]:
    """Write ``README.md`` and ``index.html`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md, page = out_dir / "README.md", out_dir / "index.html"
    md.write_text(to_markdown(sections))
    page.write_text(to_html(sections))
    return md, page
