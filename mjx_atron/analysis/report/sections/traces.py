"""Section 4 of the report: the reward traces of typical learning trials (the paper's Fig. 2c/d)."""

from __future__ import annotations

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_traces
from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING, main_trials, typical_trials

TITLE = "4. Reward traces of typical trials"


def traces_section(ctx: ReportContext) -> Section:
    """Per group, the median-convergence trial of each learning strategy."""
    doc = Section(TITLE)
    groups, cells, out_dir = ctx.groups, ctx.cells, ctx.out_dir
    doc.p(
        "The median-convergence trial of each learning strategy (convergence by the paper's rule: "
        f"the first entry into the optimal set held {HOLD_PERIODS} periods): its velocity in "
        "every period, and as a step line the landscape velocity of its censored preferred "
        "controller (the paper's Fig. 2c/d), labelled with the controller at each transition."
    )
    any_fig = False
    for g in groups:
        main = main_trials(g, cells, LEARNING)
        if not main:
            continue
        picks = {s: typical_trials(g, rows, 1)[0] for s, rows in main.items()}
        name = fig_traces(g, picks, out_dir)
        doc.h3(g.label)
        doc.fig(name, f"{g.robot} ({g.physics}): reward traces of typical trials.")
        any_fig = True
        if g.land is None:
            doc.note(f"No landscape for {g.robot} ({g.physics}): no expected-velocity lines.")
    if not any_fig:
        doc.note("The sweep has no normal or accelerated trials.")
    return doc
