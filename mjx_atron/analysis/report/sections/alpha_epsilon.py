"""Section 8 of the report: final velocity and convergence over the sweep's ALPHA x EPSILON grid."""

from __future__ import annotations

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_heatmaps
from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING

TITLE = "8. ALPHA x EPSILON"


def alpha_epsilon_section(ctx: ReportContext) -> Section:
    """Per group and learning strategy with more than one ALPHA or EPSILON, its two maps."""
    doc = Section(TITLE)
    groups, cell_rows, out_dir = ctx.groups, ctx.cell_rows, ctx.out_dir
    drawn = False
    for g in groups:
        for s in LEARNING:
            mine = [
                c
                for c in cell_rows
                if c["group"] == g.name and c["strategy"] == s and c["n_trials"]
            ]
            if not mine:
                continue
            q0 = mine[0]["q_init"]
            mine = [c for c in mine if c["q_init"] == q0]
            if len({c["alpha"] for c in mine}) < 2 and len({c["epsilon"] for c in mine}) < 2:
                continue
            name = fig_heatmaps(g, s, mine, out_dir)
            doc.h3(f"{g.robot} ({g.physics}), {s}")
            doc.fig(
                name,
                f"{g.robot} ({g.physics}), {s}: final velocity and convergence time per "
                "ALPHA and EPSILON (convergence by the paper's rule: the first entry into the "
                f"optimal set held {HOLD_PERIODS} periods).",
            )
            drawn = True
    if not drawn:
        doc.p(
            "The sweep has no ALPHA x EPSILON grid: every robot and strategy ran with one ALPHA "
            "and one EPSILON (see `sweeps/alpha-epsilon.toml` for a sweep that has one)."
        )
    return doc
