"""Section 6 of the report: the window velocity per robot and strategy (the paper's Fig. 4)."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_bars
from mjx_atron.analysis.report.groups import main_trials, robot_order, strategy_order
from mjx_atron.analysis.report.numbers import fmt_num, mean_ci, mean_sd
from mjx_atron.study.progress import window_text

TITLE = "6. Velocity per robot and strategy"


def _window_text(groups, minutes, paper) -> tuple[str, bool]:
    lo, hi = paper["fig4_window_min"]["value"]
    wins = {g.window for g in groups}
    if len(wins) == 1:
        text = window_text(groups[0].n_periods, groups[0].period_s)  # as the sweep printed it
    else:
        text = "the last 10 minutes (or second half) of each group"
    return text, minutes >= hi


def velocity_section(ctx: ReportContext) -> Section:
    """A bar chart and a table per physics preset; summary.json's "fig4": their numbers."""
    doc = Section(TITLE)
    groups, cells, minutes, out_dir = ctx.groups, ctx.cells, ctx.minutes, ctx.out_dir
    paper = ctx.paper
    text, full = _window_text(groups, minutes, paper)
    if full:
        doc.p(f"Mean velocity over {text} ± 1 sd over trials (the paper's Fig. 4 window).")
    else:
        doc.p(
            f"Mean velocity over {text} ± 1 sd over trials. The sweep's trials last {minutes:g} "
            f"min, shorter than the paper's 60, so the window is the last 10 minutes (the second "
            "half of trials shorter than 20 minutes) instead of the paper's minutes 50-60, as in "
            "the summary the sweep printed."
        )
    out = []
    doc.summary["fig4"] = out
    for g in groups:
        for s, rows in main_trials(g, cells).items():
            v = np.array([g.trials[r]["velocity"] for r in rows])
            m, sd = mean_sd(v)
            lo, hi = mean_ci(v)
            out.append(
                {
                    "robot": g.robot,
                    "physics": g.physics,
                    "strategy": s,
                    "n": len(rows),
                    "mean": m,
                    "sd": sd,
                    "ci_lo": lo,
                    "ci_hi": hi,
                }
            )
    if not out:
        doc.note("No trials.")
        return doc
    for physics in sorted({r["physics"] for r in out}):
        rows = [r for r in out if r["physics"] == physics]
        name = fig_bars(rows, physics, text, out_dir)
        doc.h3(physics)
        doc.fig(name, f"Velocity per robot and strategy ({physics}), {text}.")
        doc.table(
            ["robot", "strategy", "trials", "mean (m/s)", "sd", "bootstrap 95% CI"],
            [
                [
                    r["robot"],
                    r["strategy"],
                    str(r["n"]),
                    fmt_num(r["mean"]),
                    fmt_num(r["sd"]),
                    f"{fmt_num(r['ci_lo'])} - {fmt_num(r['ci_hi'])}",
                ]
                for r in sorted(
                    rows, key=lambda r: (robot_order(r["robot"]), strategy_order(r["strategy"]))
                )
            ],
        )
    return doc
