"""Section 10 of the report: the same robots and strategies under two physics presets."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.groups import STRATEGY_ORDER, main_trials, robot_order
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
    doc.p(f"The same robots and strategies under `{a}` and `{b}`: window velocity, convergence.")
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
            ca = [ga.trials[r]["convergence_time_s"] for r in ma[s] if ga.trials[r]["converged"]]
            cb = [gb.trials[r]["convergence_time_s"] for r in mb[s] if gb.trials[r]["converged"]]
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
                    f"{len(ca)}/{va.size}" + (f", {np.mean(ca):.0f} s" if ca else ""),
                    f"{len(cb)}/{vb.size}" + (f", {np.mean(cb):.0f} s" if cb else ""),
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
            f"converged {a}, mean",
            f"converged {b}, mean",
            f"best landscape {a} / {b}",
        ],
        rows,
    )
    return doc
