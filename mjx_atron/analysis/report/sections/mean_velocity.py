"""Section 5 of the report: mean velocity over time, convergence, and where the trials ended."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_mean_velocity
from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING, main_cells_note, main_trials
from mjx_atron.study.ground_truth import TOLERANCE

TITLE = "5. Mean velocity over time and convergence"
SHARE_LEVELS = (0.9, 0.8, 0.7)  # of the best: the levels the where-they-ended table counts


def mean_velocity_section(ctx: ReportContext) -> Section:
    """Per group, the paper's Fig. 3; then how near the best the trials' final controllers came."""
    doc = Section(TITLE)
    groups, cells, out_dir = ctx.groups, ctx.cells, ctx.out_dir
    doc.p(
        "Mean velocity over trials, per minute, per strategy (the paper's Fig. 3); the bars are "
        "the mean ± sd of the convergence time of each learning strategy's converged trials, by "
        f"the paper's rule (the first entry into the optimal set held {HOLD_PERIODS} periods)."
    )
    for g in groups:
        main = main_trials(g, cells)
        if not main:
            continue
        name = fig_mean_velocity(g, main, out_dir)
        doc.h3(g.label)
        doc.fig(name, f"{g.robot} ({g.physics}): mean velocity vs time, convergence bars.")
        note = main_cells_note(g, cells)
        if note:
            doc.note(note)
    if not groups:
        doc.note("No recorded groups.")
        return doc
    _ended_table(doc, groups, cells)
    return doc


def _ended_table(doc: Section, groups, cells):
    """Where the trials ended: the final controller's landscape velocity as a share of the best."""
    rows = []
    for g in groups:
        if g.land is None:
            continue
        for strategy, trial_rows in main_trials(g, cells, LEARNING).items():
            share = np.array([g.trials[r]["final_share_of_best"] for r in trial_rows])
            if share.size == 0:
                continue
            rows.append(
                [g.robot, g.physics, strategy, str(share.size)]
                + [str(int((share >= s).sum())) for s in SHARE_LEVELS]
                + [f"{np.median(share):.0%}"]
            )
    if not rows:
        return
    doc.p(
        "**Where the learning trials ended.** Convergence asks for the optimal set (within "
        f"{TOLERANCE:.0%} of the best); the table says how near the rest came: the landscape "
        "velocity of each learning trial's final controller (censored, as for convergence) as a "
        "share of the landscape's best, counted at three levels."
    )
    doc.table(
        ["robot", "physics", "strategy", "trials"]
        + [f">= {s:.0%} of the best" for s in SHARE_LEVELS]
        + ["median share"],
        rows,
    )
