"""Section 8 of the report: ALPHA x EPSILON maps, and which learning settings serve every robot."""

from __future__ import annotations

import math

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING, Group
from mjx_atron.analysis.report.heatmaps import WIDE_SHARE, WIDE_TIME, fig_settings_grid
from mjx_atron.analysis.report.numbers import fmt_pct
from mjx_atron.analysis.report.settings_region import (
    PAPER_SETTING,
    RobotCells,
    physics_answer,
    setting_text,
)
from mjx_atron.study.progress import window_text

TITLE = "8. ALPHA x EPSILON"
DEFINITIONS = {
    "converged": f"first entry into the optimal set held {HOLD_PERIODS} periods (the paper's "
                 "rule); share with its Wilson 95% CI",
    "median_time": "median convergence time of the converged trials, bootstrap 95% CI of the "
                   "median",
    "velocity_share": "the trials' mean velocity over the summary window (minutes 50-60 where "
                      "the trials reach them) / the landscape's best velocity, with the "
                      "bootstrap 95% CI of the mean likewise divided",
    "best": "a robot's setting of the highest velocity share (of the settings all robots ran)",
    "good": "a setting whose velocity share CI reaches the robot's best share "
            "(velocity_share_ci_hi >= the best's velocity_share)",
    "region": "the settings good for every robot (the morphology-independent region), per "
              "physics preset and learning strategy",
    "common": "without a region: the settings good for the most robots (at least two)",
    "disagree": "without a region: the robots for which some common setting is not good",
    "grid_steps": "the larger of the ALPHA-index and EPSILON-index differences to the nearest "
                  "setting of the region (of the common settings without one)",
    "wide_ci": f"a share's CI wider than {WIDE_SHARE:g}, a median time's wider than "
               f"{WIDE_TIME:g} of the median, or no CI (fewer than two trials): hatched",
    "paper_setting": list(PAPER_SETTING),
}  # fmt: skip


def _grids(ctx: ReportContext) -> list[tuple[Group, str, list[dict]]]:
    """(group, learning strategy, its cells of one q_init) with more than one ALPHA or EPSILON."""
    out = []
    for g in ctx.groups:
        for s in LEARNING:
            mine = [c for c in ctx.cell_rows
                    if c["group"] == g.name and c["strategy"] == s and c["n_trials"]]  # fmt: skip
            if not mine:
                continue
            mine = [c for c in mine if c["q_init"] == mine[0]["q_init"]]
            if len({c["alpha"] for c in mine}) > 1 or len({c["epsilon"] for c in mine}) > 1:
                out.append((g, s, mine))
    return out


def _caption(g: Group, s: str, window: str) -> str:
    if g.land is not None:
        best, v = g.land.best
        gait = f"its landscape's best-known gait ({best}, {v:.4f} m/s)"
    else:
        gait = f"its best-known gait: absent, no landscape ({g.land_note or 'none'})"
    return (f"{g.robot} ({g.physics}), {s}: (a) trials converged, (b) median time to converge, "
            f"(c) velocity over {window} as a fraction of {gait}.")


def _answers(ctx: ReportContext, grids) -> list[dict]:
    """physics_answer for each physics preset with a grid."""
    answers = []
    for physics in sorted({g.physics for g, _, _ in grids}):
        robots, left_out = [], {}
        for g, s, mine in grids:
            if g.physics != physics:
                continue
            if g.land is None:
                left_out[g.robot] = f"no landscape ({g.land_note or 'none'})"
                continue
            if not any(math.isfinite(c.get("velocity_share", math.nan)) for c in mine):
                left_out[g.robot] = (f"no velocity share under {s} (its landscape's best is "
                                     f"{g.land.best[1]:.4g} m/s, or no window velocity)")
                continue
            robots.append(RobotCells(g.robot, physics, s,
                                     {(c["alpha"], c["epsilon"]): c for c in mine}))  # fmt: skip
        gridded = {g.name for g, _, _ in grids}
        for g in ctx.groups:
            if g.physics == physics and g.name not in gridded:
                left_out[g.robot] = "no learning strategy ran more than one ALPHA or EPSILON"
        answers.append(physics_answer(physics, robots, left_out))
    return answers


def _table(doc: Section, ans: dict) -> None:
    rows = []
    for s, a in ans["strategies"].items():
        if "missing" in a:
            continue
        for r in a["robots"]:
            paper = a["paper"].get("share", {}).get(r)
            zero = a["epsilon_zero"].get("good_for", {}).get(r, [])
            rows.append([
                r, s, setting_text(a["best"][r]["setting"]), f"{a['best'][r]['share']:.2f}",
                f"{len(a['good'][r])} of {len(a['settings'])}",
                "-" if paper is None else f"{paper[0]:.2f} [{paper[1]:.2f}-{paper[2]:.2f}]",
                "-" if paper is None else fmt_pct(a["paper"]["converged"][r]),
                ", ".join(f"{x:g}" for x in zero) or "-",
            ])  # fmt: skip
    if rows:
        doc.table(["robot", "strategy", "best (ALPHA, EPSILON)", "share at best",
                   "settings good", "paper's setting: share [95% CI]", "paper's: converged",
                   "EPSILON 0 good at ALPHA"], rows)  # fmt: skip


def alpha_epsilon_section(ctx: ReportContext) -> Section:
    """The written answers per physics preset (summary.json's "alpha_epsilon"), then the maps of
    each group and learning strategy with more than one ALPHA or EPSILON.
    """
    doc = Section(TITLE)
    grids = _grids(ctx)
    if not grids:
        doc.p(
            "The sweep has no ALPHA x EPSILON grid: every robot and strategy ran with one ALPHA "
            "and one EPSILON (see `sweeps/alpha-epsilon.toml` for a sweep that has one)."
        )
        doc.summary["alpha_epsilon"] = {"definitions": DEFINITIONS, "answers": [], "maps": [],
                                        "missing": "no robot and strategy ran more than one "
                                                   "ALPHA or EPSILON"}  # fmt: skip
        return doc
    doc.p(
        "Per physics preset and learning strategy, over the settings every robot ran: a robot's "
        "*velocity share* in a setting is its trials' mean velocity over the summary window as a "
        "fraction of its landscape's best velocity. A setting is *good* for a robot when its "
        "share's bootstrap 95% CI reaches the share of the robot's best setting "
        "(`velocity_share_ci_hi` >= the best's `velocity_share` in summary.csv). The "
        "*morphology-independent region* is the settings good for every robot; without one, the "
        "*common* settings are those good for the most robots, and a robot *disagrees* when some "
        "common setting is not good for it. Distances are grid steps: the larger of the ALPHA- "
        "and EPSILON-index differences to the nearest setting."
    )
    a, e = PAPER_SETTING
    doc.p(
        f"Reading the maps: one row per ALPHA, one column per EPSILON. (a) The share of trials "
        f"converged (first entry into the optimal set held {HOLD_PERIODS} periods, the paper's "
        "rule; Wilson 95% CI), (b) the median time to converge of the converged trials "
        "(bootstrap 95% CI of the median), (c) the velocity share (bootstrap 95% CI of the "
        f"mean). A cell is hatched where its CI is wide: wider than {100 * WIDE_SHARE:.0f} "
        f"percentage points on (a) and (c), wider than {100 * WIDE_TIME:.0f}% of the median on "
        "(b), or no CI at all (fewer than two trials). The red outline is the paper's setting, "
        f"ALPHA {a:g} and EPSILON {e:g}; triangles on (c) mark the settings good for that "
        "robot. Every cell's value and CI are columns of summary.csv (`converged_fraction`, "
        "`converged_ci_*`, `convergence_s_median`, `convergence_s_median_ci_*`, "
        "`velocity_share`, `velocity_share_ci_*`)."
    )
    answers = _answers(ctx, grids)
    for ans in answers:
        doc.h3(f"Answers ({ans['physics']})")
        for line in ans["text"]:
            doc.p(line)
        _table(doc, ans)
    maps = []
    for g, s, mine in grids:
        window = window_text(g.n_periods, g.period_s)
        name, grid, mk = fig_settings_grid(g, s, mine, window, ctx.out_dir)
        doc.h3(f"{g.robot} ({g.physics}), {s}")
        doc.fig(name, _caption(g, s, window))
        maps.append({"group": g.name, "robot": g.robot, "physics": g.physics, "strategy": s,
                     "figure": name, "alphas": grid.alphas, "epsilons": grid.epsilons,
                     "window": window, "marks": mk,
                     "absent": {p.key: p.absent for p in grid.panels if p.absent}})  # fmt: skip
    doc.summary["alpha_epsilon"] = {"definitions": DEFINITIONS, "answers": answers, "maps": maps}
    return doc
