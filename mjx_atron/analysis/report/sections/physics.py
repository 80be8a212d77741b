"""Section 10 of the report: the same robots and strategies under two physics presets."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.groups import (
    HOLD_PERIODS,
    LEARNING,
    STRATEGY_ORDER,
    Group,
    main_trials,
    robot_order,
)
from mjx_atron.analysis.report.numbers import fmt_num, fmt_p, mean_sd

TITLE = "10. Physics presets"


def physics_section(ctx: ReportContext) -> Section:
    """Window velocity and convergence under the sweep's first two presets, robot by robot."""
    doc = Section(TITLE)
    groups, cells = ctx.groups, ctx.cells
    presets = sorted({g.physics for g in groups})
    if len(presets) < 2:
        which = presets[0] if presets else "none"
        doc.p(
            f"Only the `{which}` preset ran, so there is no comparison of physics presets "
            '(a sweep with physics = ["realistic", "ussr2008"] has one).'
        )
        return doc
    a, b = presets[:2]
    doc.p(
        f"The same robots and strategies under `{a}` and `{b}`: window velocity, and for the "
        "learning strategies convergence by the paper's rule (the first entry into the optimal "
        f"set held {HOLD_PERIODS} periods: converged trials, their mean time) and how many were "
        "still in the set at the end."
    )
    rows = []
    robots = sorted({g.robot for g in groups}, key=robot_order)
    for robot in robots:
        ga = next((g for g in groups if g.robot == robot and g.physics == a), None)
        gb = next((g for g in groups if g.robot == robot and g.physics == b), None)
        if ga is None or gb is None:
            rows.append([robot, "-", f"only under {a if ga else b}", "", "", "", "", ""])
            continue
        ma, mb = main_trials(ga, cells), main_trials(gb, cells)
        for s in STRATEGY_ORDER:
            if s not in ma or s not in mb:
                continue
            va = np.array([ga.trials[r]["velocity"] for r in ma[s]])
            vb = np.array([gb.trials[r]["velocity"] for r in mb[s]])
            p = (
                an.welch(va, vb)[2]
                if va.size > 1 and vb.size > 1 and np.ptp(np.r_[va, vb]) > 0
                else float("nan")
            )
            rows.append(
                [
                    robot,
                    s,
                    f"{fmt_num(va.mean())} ± {fmt_num(mean_sd(va)[1])}",
                    f"{fmt_num(vb.mean())} ± {fmt_num(mean_sd(vb)[1])}",
                    fmt_p(p),
                    _converged(ga, ma[s], s),
                    _converged(gb, mb[s], s),
                    f"{fmt_num(ga.land.best[1])} / {fmt_num(gb.land.best[1])}"
                    if ga.land and gb.land
                    else "-",
                ]
            )
    doc.table(
        [
            "robot",
            "strategy",
            f"velocity {a} (m/s)",
            f"velocity {b} (m/s)",
            "Welch P",
            f"converged {a}: first entry, mean; at the end",
            f"converged {b}: first entry, mean; at the end",
            f"best landscape {a} / {b}",
        ],
        rows,
    )
    return doc


def _converged(g: Group, rows: list[int], strategy: str) -> str:
    """'k/n, mean s; at the end m/n' of some learning trials ('-' for random or no landscape)."""
    if strategy not in LEARNING or g.land is None:
        return "-"
    first = [g.trials[r]["convergence_time_s"] for r in rows if g.trials[r]["converged"]]
    at_end = sum(bool(g.trials[r]["converged_at_end"]) for r in rows)
    mean = f", {np.mean(first):.0f} s" if first else ""
    return f"{len(first)}/{len(rows)}{mean}; at the end {at_end}/{len(rows)}"
