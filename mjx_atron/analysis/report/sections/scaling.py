"""Section 14 of the report (sweeps over millipede sizes only): settling and trends with size."""

from __future__ import annotations

import math

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.numbers import fmt_ci, fmt_num, fmt_pct
from mjx_atron.analysis.report.scaling import (
    DEFINITIONS,
    MIN_SIZES,
    ratio_ci,
    size_of,
    strategy_rows,
    trend,
)
from mjx_atron.study.progress import window_periods

TITLE = "14. Robots of growing size"
CLAIM = ("the paper (section 5): the strategy scales to robots of up to 60 modules, convergence "
         "slowing as they grow")  # fmt: skip
FIGURES = (("ratio", "learned / random level"), ("settled_share", "share settled"),
           ("settle_median_s", "median settling time (s)"),
           ("changes", "modules changing action a period"))  # fmt: skip


def _size_rows(groups, physics: str) -> list[dict]:
    """A row per (size, strategy) of one physics preset's millipede groups, by size."""
    out = []
    for g in sorted((g for g in groups if g.physics == physics), key=lambda g: size_of(g.robot)):
        per = strategy_rows(g, window_periods(g.n_periods, g.period_s))
        random = per.get("random")
        for strategy, r in per.items():
            ratio = ratio_ci(r["level"], random["mean_level"]) if random else (float("nan"),) * 3
            out.append({"robot": g.robot, "modules": g.morph.n_modules, "strategy": strategy,
                        "physics": physics, "ratio": ratio[0], "ratio_ci": list(ratio[1:]),
                        "settled_share": r["settled"] / r["trials"] if r["trials"] else math.nan,
                        **{k: v for k, v in r.items() if k != "level"}})  # fmt: skip
    return out


def _figure(rows: list[dict], physics: str, out_dir) -> str:
    fig = Figure(figsize=(9, 6.4), dpi=100)
    axes = fig.subplots(2, 2).ravel()
    for ax, (key, label) in zip(axes, FIGURES, strict=True):
        for strategy in sorted({r["strategy"] for r in rows}):
            if key in ("ratio", "settled_share", "settle_median_s") and strategy == "random":
                continue
            pts = [(r["modules"], r[key]) for r in rows if r["strategy"] == strategy]
            ax.plot(*zip(*pts, strict=True), marker="o", ms=3, lw=0.9, label=strategy)
        ax.set_xlabel("modules")
        ax.set_ylabel(label, fontsize=8)
        ax.legend(fontsize=7)
    fig.suptitle(f"millipede-N, {physics}", fontsize=10)
    fig.tight_layout()
    name = f"scaling_{physics}.png"
    fig.savefig(out_dir / name)
    return name


def _traces(rows: list[dict], physics: str, period_s: float, out_dir) -> str:
    learners = sorted({r["strategy"] for r in rows} - {"random"})
    fig = Figure(figsize=(9, 2.8 * max(1, len(learners))), dpi=100)
    axes = fig.subplots(max(1, len(learners)), 1, squeeze=False)[:, 0]
    sizes = sorted({r["modules"] for r in rows})
    cmap = colormaps["viridis"]
    for ax, strategy in zip(axes, learners, strict=False):
        for r in rows:
            if r["strategy"] != strategy:
                continue
            random = next((x for x in rows if x["robot"] == r["robot"]
                           and x["strategy"] == "random"), None)  # fmt: skip
            base = random["mean_level"] if random else float("nan")
            t = np.arange(r["trace"].size) * period_s / 60
            color = cmap(sizes.index(r["modules"]) / max(1, len(sizes) - 1))
            ax.plot(t, r["trace"] / base, color=color, lw=0.8, label=f"{r['modules']}")
        ax.axhline(1.0, color="#7f7f7f", lw=0.6, ls="--")
        ax.set_title(f"{strategy}: mean velocity / random's level, by module count", fontsize=9)
        ax.set_ylabel("x random")
        ax.legend(fontsize=6, ncol=6, loc="lower right")
    axes[-1].set_xlabel("learning time (min)")
    fig.tight_layout()
    name = f"scaling_traces_{physics}.png"
    fig.savefig(out_dir / name)
    return name


def verdict(trends: dict) -> str:
    """Against the claim: slows where the median settling time's slope CI lies above 0."""
    t = trends.get("settle_median_s", {})
    lo, hi = t.get("ci", [math.nan, math.nan])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "not decided (too few sizes settled)"
    if lo > 0:
        return "slows as robots grow: the median settling time rises with the module count"
    if hi < 0:
        return "speeds up as robots grow: the median settling time falls with the module count"
    return "no trend: the median settling time's slope is within its CI of 0"


def scaling_section(ctx: ReportContext) -> Section:
    """Per physics preset with millipede-N groups of at least MIN_SIZES sizes: a table, two
    figures and trends; summary.json's "scaling". Other sweeps get no section (no blocks).
    """
    doc = Section(TITLE)
    found = {}
    for physics in sorted({g.physics for g in ctx.groups}):
        groups = [g for g in ctx.groups if g.physics == physics and size_of(g.robot)]
        if len({size_of(g.robot) for g in groups}) >= MIN_SIZES:
            found[physics] = (_size_rows(groups, physics), groups[0].period_s)
    if not found:
        doc.blocks = []
        return doc
    doc.p("Definitions: " + "; ".join(f"**{k}**: {v}" for k, v in DEFINITIONS.items()) + ".")
    out = {"definitions": DEFINITIONS, "physics": {}}
    doc.summary["scaling"] = out
    for physics, (rows, period_s) in found.items():
        doc.h3(f"millipede-N ({physics})")
        doc.fig(_figure(rows, physics, ctx.out_dir),
                f"Per module count ({physics}): the learned level over random's, the share of "
                "trials settled, their median settling time, and the modules still changing "
                "action late in the trial.")  # fmt: skip
        doc.fig(_traces(rows, physics, period_s, ctx.out_dir),
                f"Mean velocity over time as a multiple of random's level ({physics}), one line "
                "per module count.")  # fmt: skip
        doc.table(["robot", "modules", "strategy", "trials", "level (m/s)", "x random (95% CI)",
                   "settled", "median settling (s, 95% CI)", "changes a period (95% CI)"],
                  [[r["robot"], str(r["modules"]), r["strategy"], str(r["trials"]),
                    fmt_num(r["mean_level"], 4),
                    "-" if r["strategy"] == "random" else fmt_ci(r["ratio"], r["ratio_ci"], 3),
                    f"{r['settled']}/{r['trials']} ({fmt_pct(r['settled_ci'][0])} - "
                    f"{fmt_pct(r['settled_ci'][1])})",
                    fmt_ci(r["settle_median_s"], r["settle_median_ci"], 0),
                    fmt_ci(r["changes"], r["changes_ci"], 3)] for r in rows])  # fmt: skip
        trends = {}
        for strategy in sorted({r["strategy"] for r in rows} - {"random"}):
            mine = [r for r in rows if r["strategy"] == strategy]
            x = [r["modules"] for r in mine]
            trends[strategy] = {key: trend(x, [r[key] for r in mine]) for key, _ in FIGURES}
            trends[strategy]["verdict"] = verdict(trends[strategy])
            t = trends[strategy]
            slope = {k: fmt_ci(t[k]["slope"], t[k]["ci"], 1 if k == "settle_median_s" else 4)
                     for k, _ in FIGURES}  # fmt: skip
            doc.p(f"{strategy}: per module, the median settling time changes by "
                  f"{slope['settle_median_s']} s, the share settled by {slope['settled_share']}, "
                  f"the learned / random level by {slope['ratio']}. Against {CLAIM}: "
                  f"{t['verdict']}.")  # fmt: skip
        out["physics"][physics] = {
            "rows": [{k: v for k, v in r.items() if k != "trace"} for r in rows],
            "trends": trends,
        }
    return doc
