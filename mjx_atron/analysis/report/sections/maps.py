"""Section 3 of the report: the velocity map with learned paths, or the ranked landscape."""

from __future__ import annotations

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_ranked, fig_velocity_map
from mjx_atron.analysis.report.groups import (
    HOLD_PERIODS,
    LEARNING,
    controller_path,
    main_trials,
    typical_trials,
)

TITLE = "3. Velocity map with learned paths"


def maps_section(ctx: ReportContext) -> Section:
    """Per group, the paper's Fig. 2b (4 active modules, enumerated) or its ranked landscape."""
    doc = Section(TITLE)
    groups, cells, out_dir = ctx.groups, ctx.cells, ctx.out_dir
    doc.p(
        "Robots with 4 active modules: the velocity of every controller on a 9x9 map (the paper's "
        "Fig. 2b; rows: actions of active modules 1 and 3, columns: modules 2 and 4, in the "
        "paper's order), with the censored preferred-controller paths of two typical trials per "
        "learning strategy (around the median convergence time, the paper's rule: the first "
        f"entry into the optimal set held {HOLD_PERIODS} periods). Other robots: the landscape "
        "ranked by velocity, with the controllers the learning trials ended on (a random trial's "
        "preferred controller is never what it runs, so random trials are not drawn)."
    )
    done = False
    for g in groups:
        if g.land is None:
            doc.note(f"{g.robot} ({g.physics}): no landscape, so no map ({g.land_note}).")
            continue
        main = main_trials(g, cells)
        if g.k == 4 and g.land.enumerated:
            paths = {}
            for s in LEARNING:
                if s in main:
                    paths[s] = [(r, controller_path(g, r)) for r in typical_trials(g, main[s], 2)]
            if not paths:
                doc.note(f"{g.robot} ({g.physics}): no learning trials, so no paths on the map.")
            name = fig_velocity_map(g, paths, out_dir)
            cap = (
                f"{g.robot} ({g.physics}): landscape velocity map and learned paths "
                "(arrows: transitions of the censored preferred controller)."
            )
        else:
            name = fig_ranked(g, {s: main[s] for s in LEARNING if s in main}, out_dir)
            cap = (
                f"{g.robot} ({g.physics}): landscape ranked by velocity; "
                "triangles: the learning trials' final controllers."
            )
        doc.h3(g.label)
        doc.fig(name, cap)
        done = True
    if not done:
        doc.note("No landscape to draw.")
    elif not any(g.k == 4 for g in groups):
        doc.note("The sweep has no robot with 4 active modules, so no 9x9 map (paper Fig. 2b).")
    return doc
