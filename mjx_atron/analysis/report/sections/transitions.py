"""Section 7 of the report: the controller transitions before convergence (the paper's Table 1)."""

from __future__ import annotations

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.groups import (
    HOLD_PERIODS,
    LEARNING,
    MAX_BLIP,
    main_trials,
    robot_order,
    transition_table,
)
from mjx_atron.analysis.report.numbers import fmt_num, fmt_pct
from mjx_atron.core.learner import INIT_PERIODS

TITLE = "7. Controller transitions (Table 1)"


def transitions_section(ctx: ReportContext) -> Section:
    """Per group and learning strategy, beside the paper's; summary.json's "transitions"."""
    doc = Section(TITLE)
    groups, cells, paper = ctx.groups, ctx.cells, ctx.paper
    doc.p(
        "Transitions of the censored preferred controller up to and including the one into the "
        "optimal set, per converged trial, by the paper's rule (the first entry held "
        f"{HOLD_PERIODS} periods; later fallbacks are not counted); a transition's size is the "
        f"number of modules whose action changed. Changes lasting {MAX_BLIP} periods or less are "
        "censored; trials without an explicit initial Q are read from period "
        f"{INIT_PERIODS} on (after the initial phase)."
    )
    out = []
    doc.summary["transitions"] = out
    rows = []
    for g in sorted(groups, key=lambda g: (g.k != 4, robot_order(g.robot), g.physics)):
        for s, idx in main_trials(g, cells, LEARNING).items():
            tr = transition_table(g, idx)
            if tr is None:
                continue
            n = tr["n_transitions"]
            sizes = [tr["size_counts"].get(k, 0) for k in (1, 2, 3, 4)]
            more = sum(v for k, v in tr["size_counts"].items() if k > 4)
            out.append(
                {
                    "group": g.name,
                    "robot": g.robot,
                    "physics": g.physics,
                    "strategy": s,
                    **{k: v for k, v in tr.items()},
                }
            )
            rows.append(
                [
                    g.label,
                    s,
                    f"{tr['n_counted']} of {tr['n_trials']}",
                    f"{fmt_num(tr['mean'], 2)} ({fmt_num(tr['sd'], 2)})",
                    *[
                        (f"{fmt_pct(v / n)} ({v})" if n else "-") if k <= g.k else "n/a"
                        for k, v in zip((1, 2, 3, 4), sizes, strict=True)
                    ],
                    (f"{fmt_pct(more / n)} ({more})" if n else "-") if g.k > 4 else "n/a",
                ]
            )
    for s in LEARNING:
        ref = paper[f"table1_transitions_{s}"]
        sh = paper[f"table1_share_{s}"]
        rows.append(
            [
                "**paper** (4-active quadrupedal)",
                s,
                f"{ref['n']}",
                f"{ref['mean']} ({ref['sd']})",
                *[fmt_pct(sh[str(k)]) for k in (1, 2, 3, 4)],
                "n/a",
            ]
        )
    doc.table(
        [
            "robot",
            "strategy",
            "converged trials counted",
            "transitions per trial, mean (sd)",
            "1-step",
            "2-step",
            "3-step",
            "4-step",
            "5+-step",
        ],
        rows,
    )
    if not out:
        doc.note("No converged learning trials: no transitions to count.")
    return doc
