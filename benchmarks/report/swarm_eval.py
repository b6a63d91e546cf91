"""Leaderboard sections for the swarm evaluation protocols (``pszoo swarm-eval`` results files).

Reads every ``<name>.json`` written by :mod:`benchmarks.swarm_eval.protocols` in a folder and builds, per
file, a section with its figure (distance curves, capture-probability curves, caught-per-episode
bars) and table, the exact command and budgets; then a *claims* section that checks the thesis's
statements on the measured numbers (:func:`claims`), and a gallery of the GIFs found in the page's
``gifs/`` folder (``python -m benchmarks.swarm_eval.render benchmarks/swarm_eval/gifs.yaml``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.report import claims as claims_mod
from benchmarks.report import plots
from benchmarks.report.render import (
    PLOTS_DIR,
    ROW_ANCHORS,
    Section,
    Table,
    anchor,
    badge,
    commit_label,
    fmt,
    relative,
    relative_command,
)

FORMAT = "pszoo-swarm-eval"
DIST_FLOOR = 5e-3  # bottom of the log-scale distance axes (the consensus controller reaches 0)


def load_results(folder: str | Path) -> dict[str, dict[str, Any]]:
    """``name -> results document`` for the protocol results in ``folder`` (sorted by name)."""
    out = {}
    for path in sorted(Path(folder).glob("*.json")):
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"swarm-eval results file {path} is unreadable: {exc}") from None
        if isinstance(doc, dict) and doc.get("format") == FORMAT:
            out[doc["name"]] = doc
    return out


def _runs(doc: Mapping[str, Any], setting: str) -> list[dict[str, Any]]:
    return [r for r in doc["runs"] if r["setting"] == setting]


def _policy_note(doc: Mapping[str, Any]) -> str:
    parts = []
    for label, p in doc["policies"].items():
        if p["kind"] == "checkpoint":
            steps = p.get("env_steps")
            budget = f"{steps:,} env steps" if isinstance(steps, int) else "unknown budget"
            kw = p.get("task_kwargs") or {}
            obs = "/".join(str(kw[k]) for k in ("obs_model", "feature_set") if k in kw)
            parts.append(f"{label} = `{p['path']}` ({p['policy']} on {obs}, trained on {p['task_id']} with "
                         f"{p.get('n_agents_trained')} agents, {budget})")  # fmt: skip
        else:
            parts.append(f"{label} = {p['kind']} `{p['spec']}`")
    return "Policies: " + "; ".join(parts) + "."


def _commit(sha: Any) -> str:
    return commit_label(str(sha)) if sha else "unknown"


def _header(doc: Mapping[str, Any]) -> list[str]:
    return [p for p in (str(doc.get("description") or ""),) if p] + [
        f"Protocol `{doc['protocol']}`, seed {doc['seed']}, {doc['episodes']} episodes per curve in batches of "
        f"{doc['batch']} copies; episode k starts from `reset(seed={doc['seed']} + k)` for every policy (identical "
        f"initial states, checked and digested per run). Reproduce: `{relative_command(doc.get('command', ''))}` "
        f"(config `{relative(doc['source'])}`; git {_commit(doc.get('git_sha'))}, {doc.get('created', '')}).",
        _policy_note(doc),
    ]


def _panels(n: int) -> tuple[Any, Any]:
    fig, axes = plots.plt.subplots(1, n, figsize=(4.3 * n, 3.5), squeeze=False)
    return fig, axes[0]


def _opening(doc: Mapping[str, Any], title: str) -> tuple[Section, dict[str, Any], Any, Any]:
    """A protocol's section with its header, the policy colours and one figure panel per setting."""
    s = Section(f"{doc['name']} — {title}", level=3)
    s.paragraphs += _header(doc)
    fig, axes = _panels(len(doc["settings"]))
    return s, _colors(doc), fig, axes


def _colors(doc: Mapping[str, Any]) -> dict[str, Any]:
    return plots._colors(list(doc["policies"]))


# ------------------------------------------------------------------------- protocols
def distance_section(doc: Mapping[str, Any], plot_dir: Path) -> Section:
    s, colors, fig, axes = _opening(doc, "mean distance between agents (thesis Fig. 4.5)")
    rows = []
    for ax, st in zip(axes, doc["settings"]):
        for r in _runs(doc, st["key"]):
            mean, lo, hi = (np.array(r[k]) for k in ("mean", "ci_low", "ci_high"))
            t = np.arange(len(mean))
            ax.plot(t, mean, color=colors[r["policy"]], lw=1.5, label=r["policy"])
            ax.fill_between(
                t, np.maximum(lo, DIST_FLOOR), np.maximum(hi, DIST_FLOOR), color=colors[r["policy"]], alpha=0.2, lw=0
            )
            rows.append([st["key"], r["policy"], fmt(mean[0]), fmt(_at(mean, 50)), fmt(_at(mean, 100)),
                         fmt(_at(mean, 200)), fmt(mean[-1]), _reach(mean, 0.1), str(r["episodes"])])  # fmt: skip
        ax.set_yscale("log")
        ax.set_ylim(bottom=DIST_FLOOR)
        ax.set_title(f"{st['key']} ({st['task'].removeprefix('pszoo/')})", fontsize=9)
        ax.set_xlabel("time step")
        ax.set_ylabel("mean distance between agents")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=plots.LEGEND_PT)
    title = f"{doc['name']}: mean ± 95 % CI over episodes (log scale, cut at {DIST_FLOOR})"
    img = plots.save(fig, plot_dir / f"swarm-eval-{doc['name']}.png", title)
    s.images.append((f"{PLOTS_DIR}/{img.name}", f"mean inter-agent distance, {doc['name']}"))
    s.tables.append(Table(
        f"{doc['name']} — mean distance between agents (world units, world 100 x 100) at selected steps, and the "
        "first step at which it is below 10 % of its initial value.",
        ["setting", "policy", "t=0", "t=50", "t=100", "t=200", f"t={doc['runs'][0]['steps']}", "t(<10 %)", "episodes"],
        rows,
    ))  # fmt: skip
    return s


def _at(x: np.ndarray, t: int) -> float:
    return float(x[t]) if t < len(x) else math.nan


def _reach(curve: np.ndarray, frac: float) -> str:
    idx = np.flatnonzero(curve <= frac * curve[0])
    return str(int(idx[0])) if idx.size else "–"


def capture_section(doc: Mapping[str, Any], plot_dir: Path) -> Section:
    s, colors, fig, axes = _opening(doc, "probability that the evader is caught (thesis Figs. 4.8, 4.9)")
    rows = []
    for ax, st in zip(axes, doc["settings"]):
        for r in _runs(doc, st["key"]):
            p = np.array(r["p_caught"])
            ax.step(np.arange(1, len(p) + 1), p, where="post", color=colors[r["policy"]], lw=1.5, label=r["policy"])
            lo, hi = r["p_final_ci"]
            rows.append([st["key"], r["policy"], fmt(_at(p, 99)), fmt(_at(p, 499)), f"{fmt(r['p_final'])} "
                         f"[{fmt(lo)}, {fmt(hi)}]", fmt(r["median_capture_step"] or math.nan),
                         str(r["episodes"])])  # fmt: skip
        plots.rate_axis(ax)
        ax.set_title(f"{st['key']} ({st['task'].removeprefix('pszoo/')})", fontsize=9)
        ax.set_xlabel("time step t")
        ax.set_ylabel("P(caught by t)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=plots.LEGEND_PT)
    img = plots.save(fig, plot_dir / f"swarm-eval-{doc['name']}.png", f"{doc['name']}: fraction of episodes ended by t")
    s.images.append((f"{PLOTS_DIR}/{img.name}", f"capture probability, {doc['name']}"))
    T = doc["runs"][0]["steps"]
    s.tables.append(
        Table(
            f"{doc['name']} — probability that the evader is caught by step t (T = {T}: Wilson 95 % interval) and the "
            "median capture step of the caught episodes.",
            [
                "setting",
                "policy",
                "P(t ≤ 100)",
                "P(t ≤ 500)",
                f"P(t ≤ {T}) [95 % CI]",
                "median capture step",
                "episodes",
            ],  # fmt: skip
            rows,
        )
    )
    return s


def pooling_section(doc: Mapping[str, Any], plot_dir: Path) -> Section:
    s = Section(f"{doc['name']} — trials that found a catching policy (thesis Table 4.1)", level=3)
    s.paragraphs += _header(doc)
    thesis = {"mean": "10/16", "softmax": "6/16", "max": "4/16"}
    rows = []
    for group, c in doc["pooling"].items():
        trials = ", ".join(f"{k}: {fmt(v)}" for k, v in c["p_final"].items())
        rows.append([group, f"{c['catching']}/{c['trials']}", thesis.get(group, "–"), trials])
    s.tables.append(Table(
        f"{doc['name']} — a trial counts as catching when its deterministic policy catches the evader within "
        f"{doc['runs'][0]['steps']} steps in at least {fmt(doc['catch_threshold'])} of {doc['episodes']} episodes.",
        ["pooling", "catching trials (here)", "thesis (16 trials, 1e7 steps)", "capture probability per trial"],
        rows,
    ))  # fmt: skip
    return s


def multi_section(doc: Mapping[str, Any], plot_dir: Path) -> Section:
    s = Section(f"{doc['name']} — evaders caught per episode (thesis Fig. 4.10)", level=3)
    s.paragraphs += _header(doc)
    colors = _colors(doc)
    fig, axes = _panels(2)
    rows = []
    runs = doc["runs"]
    for i, r in enumerate(runs):
        lo, hi = r["ci_caught"]
        err = [[r["mean_caught"] - lo], [hi - r["mean_caught"]]]
        axes[0].bar(i, r["mean_caught"], color=colors[r["policy"]], yerr=err)
        cum = np.array(r["cumulative"])
        axes[1].plot(np.arange(len(cum)), cum, color=colors[r["policy"]], lw=1.5, label=r["policy"])
        rows.append([r["setting"], r["policy"], f"{fmt(r['mean_caught'])} [{fmt(lo)}, {fmt(hi)}]",
                     fmt(float(np.median(r["caught"]))), str(r["episodes"])])  # fmt: skip
    axes[0].set_xticks(range(len(runs)), [r["policy"] for r in runs], fontsize=8, rotation=20)
    axes[0].set_ylabel("evaders caught per episode")
    axes[0].set_title("mean ± 95 % CI", fontsize=9)
    axes[1].set_xlabel("time step")
    axes[1].set_ylabel("evaders caught so far (mean)")
    axes[1].legend(fontsize=plots.LEGEND_PT)
    for ax in axes:
        ax.grid(alpha=0.3)
    img = plots.save(fig, plot_dir / f"swarm-eval-{doc['name']}.png", f"{doc['name']}: PursuitMulti-v0")
    s.images.append((f"{PLOTS_DIR}/{img.name}", f"evaders caught, {doc['name']}"))
    s.tables.append(Table(
        f"{doc['name']} — evaders caught per {runs[0]['steps']}-step episode (mean [95 % CI], median).",
        ["setting", "policy", "caught per episode", "median", "episodes"],
        rows,
    ))  # fmt: skip
    return s


BUILDERS = {"distance": distance_section, "capture": capture_section, "pooling": pooling_section,
            "multi": multi_section}  # fmt: skip


# ---------------------------------------------------------------------------- claims
@dataclass
class Claim:
    statement: str
    measured: str
    verdict: str  # "holds" | "does not hold" | "not measured"


def _run(results: Mapping[str, Any], name: str, setting_prefix: str, policy: str) -> dict[str, Any] | None:
    doc = results.get(name)
    if doc is None:
        return None
    return next((r for r in doc["runs"] if r["setting"].startswith(setting_prefix) and r["policy"] == policy), None)


def claims(results: Mapping[str, Mapping[str, Any]]) -> list[Claim]:
    """The thesis statements of issue 10, checked on the measured numbers."""
    out = []
    # 1. NN+ reaches the steady-state distance 20-30 steps before the PD controller
    nn = _run(results, "fig4_5_rendezvous", "(a)", "nn_plus")
    pd = _run(results, "fig4_5_rendezvous", "(a)", "consensus")
    st = "NN+ reaches the steady-state distance 20–30 steps before the PD (consensus) controller (4.4.2, Fig. 4.5a)"
    if nn and pd:
        m_nn, m_pd = np.array(nn["mean"]), np.array(pd["mean"])
        level = 1.1 * _steady(m_nn)
        t_nn, t_pd = _first(m_nn <= level), _first(m_pd <= level)
        gap = (t_pd - t_nn) if (t_nn is not None and t_pd is not None) else None
        measured = (f"level = 1.1 × NN+'s final distance = {fmt(level)}: NN+ reaches it at step {t_nn}, PD at step "
                    f"{t_pd if t_pd is not None else f'> {len(m_pd) - 1}'}; final distance NN+ {fmt(m_nn[-1])}, "
                    f"PD {fmt(m_pd[-1])}")  # fmt: skip
        verdict = (
            "holds"
            if (t_pd is None or (gap is not None and gap >= 20))
            else ("holds in direction (NN+ earlier by fewer than 20 steps)" if gap and gap > 0 else "does not hold")
        )
        out.append(Claim(st, measured, verdict))
    else:
        out.append(Claim(st, "fig4_5_rendezvous not run", "not measured"))
    # 1b. the thesis's own comparison: NN+ vs the NN and RBF embeddings
    st = (
        "NN+ reaches the mean distance of the NN and RBF embeddings 20–30 steps earlier and ends at about half "
        "their steady-state distance (4.4.2, Fig. 4.5a)"
    )
    others = {k: _run(results, "fig4_5_rendezvous", "(a)", k) for k in ("nn", "rbf")}
    if nn and all(others.values()):
        m_nn = np.array(nn["mean"])
        parts, ok = [], []
        for k, r in others.items():
            m = np.array(r["mean"])
            level = 1.1 * _steady(m)
            t_k, t_nn = _first(m <= level), _first(m_nn <= level)
            ratio = _steady(m_nn) / _steady(m)
            t_nn_s = "never" if t_nn is None else f"at step {t_nn}"
            parts.append(f"{k}: reaches 1.1 × its final distance ({fmt(level)}) at step {t_k}, NN+ {t_nn_s}; "
                         f"NN+ / {k} steady-state distance {fmt(ratio)}")  # fmt: skip
            ok.append(t_nn is not None and t_k is not None and t_k - t_nn >= 20 and ratio <= 0.6)
        out.append(Claim(st, "; ".join(parts), "holds" if all(ok) else "does not hold"))
    else:
        out.append(Claim(st, "fig4_5_rendezvous (NN+, NN, RBF) not run", "not measured"))
    # 2. policies trained at N=20 work at N=100
    st = "policies trained with N = 20 work with N = 100 (Fig. 4.5b)"
    r100 = _run(results, "fig4_5b_rendezvous_n100", "(b)", "nn_plus")
    c100 = _run(results, "fig4_5b_rendezvous_n100", "(b)", "consensus")
    if r100:
        m = np.array(r100["mean"])
        measured = (f"NN+ at N = 100: mean distance {fmt(m[0])} → {fmt(m[-1])} after {len(m) - 1} steps "
                    f"({fmt(100 * m[-1] / m[0])} % of the start)")  # fmt: skip
        if c100:
            measured += f"; consensus {fmt(c100['mean'][0])} → {fmt(c100['mean'][-1])}"
        out.append(Claim(st, measured, "holds" if m[-1] <= 0.1 * m[0] else "does not hold"))
    else:
        out.append(Claim(st, "fig4_5b_rendezvous_n100 not run", "not measured"))
    # 2b. local rendezvous with fewer agents
    st = (
        "local rendezvous: the policy trained with 20 agents does worse with 10 (fewer agents see each other), "
        "and the learned policy ends closer together than the PD controller (Fig. 4.5c/d)"
    )
    l20 = {k: _run(results, "fig4_5cd_rendezvous_local", "(c)", k) for k in ("nn_plus_local", "consensus")}
    l10 = {k: _run(results, "fig4_5cd_rendezvous_local", "(d)", k) for k in ("nn_plus_local", "consensus")}
    if all(l20.values()) and all(l10.values()):
        f = {f"{k} N={n}": _steady(r["mean"]) for n, d in ((20, l20), (10, l10)) for k, r in d.items()}
        measured = "final mean distance: " + ", ".join(f"{k} {fmt(v)}" for k, v in f.items())
        worse = f["nn_plus_local N=10"] > f["nn_plus_local N=20"]
        closer = f["nn_plus_local N=20"] < f["consensus N=20"] and f["nn_plus_local N=10"] < f["consensus N=10"]
        out.append(Claim(st, measured, "holds" if worse and closer else "does not hold"))
    else:
        out.append(Claim(st, "fig4_5cd_rendezvous_local not run", "not measured"))
    # 3. capture probability rises with more pursuers
    st = "the capture probability rises with more pursuers (Fig. 4.8: 5 → 10 → 20 → 50)"
    doc = results.get("fig4_8_capture")
    if doc:
        parts, verdicts = [], []
        for pol in ("nn_plus", "voronoi", "rbf_163k"):
            ps = [(s["key"], r["p_final"]) for s in doc["settings"] if "local" not in s["key"]
                  for r in _runs(doc, s["key"]) if r["policy"] == pol]  # fmt: skip
            if len(ps) >= 2:
                vals = [p for _, p in ps]
                rising = all(b >= a for a, b in zip(vals, vals[1:])) and vals[-1] > vals[0]
                verdicts.append(rising)
                parts.append(f"{pol}: " + ", ".join(f"{k.split()[-1]} {fmt(p)}" for k, p in ps))
        any_catch = any(r["p_final"] > 0 for r in doc["runs"] if r["policy"] == "nn_plus")
        verdict = "holds for some policies" if any(verdicts) else "does not hold"
        if verdicts and all(verdicts):
            verdict = "holds"
        if not any_catch:
            verdict += " (the trained NN+ policy never catches at this budget)"
        out.append(Claim(st, "P(caught by T): " + "; ".join(parts), verdict))
    else:
        out.append(Claim(st, "fig4_8_capture not run", "not measured"))
    # 3b. NN+ gives the quickest capture with 10 pursuers; with 5 all methods struggle
    st = "with 10 pursuers the NN+ policy catches quickest of all methods, with 5 all methods struggle (Fig. 4.8a/b)"
    if doc:
        n10 = {r["policy"]: r for r in _runs(doc, "(b) N=10")}
        n5 = {r["policy"]: r for r in _runs(doc, "(a) N=5")}
        if "nn_plus" in n10 and n5:

            def t_half(r: Mapping[str, Any]) -> int | None:  # first step with P(caught) >= 0.5
                return _first(np.array(r["p_caught"]) >= 0.5)

            halves = {k: t_half(r) for k, r in n10.items()}
            measured = "N=10, first step with P(caught) ≥ 0.5: " + ", ".join(
                f"{k} {v if v is not None else 'never'}" for k, v in halves.items()
            )
            measured += "; P(caught by T) N=5 vs N=10: " + ", ".join(
                f"{k} {fmt(n5[k]['p_final'])} vs {fmt(n10[k]['p_final'])}" for k in n5 if k in n10
            )
            quickest = halves["nn_plus"] is not None and all(
                v is None or halves["nn_plus"] <= v for k, v in halves.items() if k != "nn_plus"
            )
            struggle = all(n5[k]["p_final"] < n10[k]["p_final"] for k in n5 if k in n10 and n10[k]["p_final"] > 0)
            verdict = {(True, True): "holds", (True, False): "quickest holds, struggling with 5 does not",
                       (False, True): "struggling with 5 holds, NN+ is not the quickest",
                       (False, False): "does not hold"}[(quickest, struggle)]  # fmt: skip
            out.append(Claim(st, measured, verdict))
    # 4. mean pooling finds catching policies most often
    st = "mean pooling finds catching policies most often (Table 4.1: mean 10/16, softmax 6/16, max 4/16)"
    doc = results.get("table4_1_pooling")
    if doc:
        c = doc["pooling"]
        measured = ", ".join(f"{g} {v['catching']}/{v['trials']}" for g, v in c.items())
        best = max(v["catching"] for v in c.values())
        if best == 0:
            verdict = "not testable at this budget: no trial found a catching policy"
        else:
            top = [g for g, v in c.items() if v["catching"] == best]
            verdict = "holds" if top == ["mean"] else ("holds (tied)" if "mean" in top else "does not hold")
        out.append(Claim(st, measured, verdict))
    else:
        out.append(Claim(st, "table4_1_pooling not run", "not measured"))
    # 5. concatenation fails with 50 agents
    st = "concatenation fails with 50 agents (Fig. 4.10)"
    doc = results.get("fig4_10_multi")
    if doc:
        caught = {r["policy"]: r for r in doc["runs"]}
        measured = ", ".join(f"{k} {fmt(v['mean_caught'])}" for k, v in caught.items()) + " evaders per episode"
        if "concat" in caught:
            learned = {k: v["mean_caught"] for k, v in caught.items() if k not in ("random", "concat")}
            worst = all(caught["concat"]["mean_caught"] <= v for v in learned.values())
            rnd = caught.get("random", {}).get("mean_caught")
            verdict = "holds" if worst else "does not hold"
            lo_hi = {k: v["ci_caught"] for k, v in caught.items() if k not in ("random", "concat")}
            c_lo, c_hi = caught["concat"]["ci_caught"]
            overlap = [k for k, (lo, hi) in lo_hi.items() if lo <= c_hi and c_lo <= hi]
            if worst and overlap:
                verdict += f" in the means, but its 95 % CI overlaps {', '.join(overlap)}"
            if rnd is not None and max(learned.values(), default=0) <= rnd:
                verdict += " (but no learned policy beats random actions at this budget)"
            out.append(Claim(st, measured, verdict))
        else:
            out.append(Claim(st, measured, "not measured"))
    else:
        out.append(Claim(st, "fig4_10_multi not run", "not measured"))
    return out


#: the steady state of a mean-distance curve: its last STEADY_STEPS steps
STEADY_STEPS = 50


def _steady(curve: Any) -> float:
    """The steady-state distance of a mean-distance curve: its mean over the last :data:`STEADY_STEPS` steps."""
    return float(np.mean(np.asarray(curve)[-STEADY_STEPS:]))


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def gallery_section(out_dir: Path) -> Section | None:
    """The GIFs listed in ``out_dir/gifs/gifs.json`` (written by :mod:`benchmarks.swarm_eval.render`)."""
    manifest = out_dir / "gifs" / "gifs.json"
    if not manifest.is_file():
        return None
    s = Section("Watch it: trained policies beside their baselines", level=3)
    s.paragraphs.append(
        "Each GIF starts the trained policy (left) and its scripted baseline (right) from the same initial state "
        "(same seed). All of them: `python -m benchmarks.swarm_eval.render benchmarks/swarm_eval/gifs.yaml "
        f"{out_dir / 'gifs'}`."
    )
    for e in json.loads(manifest.read_text()):
        s.paragraphs.append(f"{e['caption']} `{e['command']}`")
        s.images.append((f"gifs/{e['file']}", e["caption"]))
    return s


CLAIMS_TITLE = "Claims: thesis statements against our measurements"
ROW_ANCHORS["swarm-claim-"] = CLAIMS_TITLE


def verdict_kind(text: str) -> str:
    """The verdict class of a swarm claim's verdict text (for its badge): only a plain "holds" holds;
    a partial or qualified one is "not significant"; an untestable one "not run"."""
    if text == "holds":
        return claims_mod.HOLDS
    if text.startswith("does not hold"):
        return claims_mod.FAILS
    if text.startswith("not testable") or text.startswith("not measured"):
        return claims_mod.NOT_RUN
    return claims_mod.NOT_SIGNIFICANT


def summary_bullet(folder: str | Path) -> str | None:
    """The summary line of the evaluation protocols: one verdict badge per claim, linked to its row."""
    import re

    found = claims(load_results(folder))
    if not found:
        return None
    links = []
    for k, x in enumerate(found):
        ref = re.findall(r"\(([^()]*)\)\s*$", x.statement)
        links.append(f"[{badge(verdict_kind(x.verdict))}: {ref[-1] if ref else x.statement[:40]}](#swarm-claim-{k})")
    title = "Swarm evaluation protocols (thesis 4.4)"
    return (
        f"**[swarm evaluation]({'#' + anchor(title)})** (thesis 4.4, trained policies vs baselines) — claims: "
        + ", ".join(links)
    )


def eval_sections(folder: str | Path, out_dir: Path) -> list[Section]:
    """All evaluation sections for the results in ``folder`` (figures into ``out_dir/plots``)."""
    results = load_results(folder)
    head = Section("Swarm evaluation protocols (thesis 4.4)", level=2)
    head.paragraphs.append(
        f"From the `pszoo swarm-eval` results in `{folder}`: the trained policies of the runs above (and of "
        "benchmarks/configs/swarm_eval_policies.yaml / table4_1_pooling.yaml), the scripted baselines (consensus + "
        "PD, Voronoi pursuit of Zhou et al.) and random actions, from identical starts. Every budget is REDUCED from "
        "the thesis's (stated per section); the checkpoints used are committed in leaderboard/swarm/checkpoints/."
    )
    sections = [head]
    if not results:
        head.paragraphs.append("No protocol results yet.")
        return sections
    plot_dir = out_dir / PLOTS_DIR
    for doc in results.values():
        sections.append(BUILDERS[doc["protocol"]](doc, plot_dir))
    c = Section(CLAIMS_TITLE, level=3)
    found = claims(results)
    c.tables.append(Table(
        "Each thesis statement of chapter 4.4, what we measured (see the sections above) and whether it holds at our "
        "budgets.",
        ["thesis statement", "measured", "verdict"],
        [[x.statement, x.measured, f"{badge(verdict_kind(x.verdict))} — {x.verdict}"] for x in found],
        row_ids=[f"swarm-claim-{k}" for k in range(len(found))],
    ))  # fmt: skip
    sections.append(c)
    gallery = gallery_section(out_dir)
    if gallery is not None:
        sections.append(gallery)
    return sections
