"""Section 2 of the report: the ground truth, each group's landscape, checked against the trials."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.figures import fig_held
from mjx_atron.analysis.report.groups import (
    HELD_MIN_PERIODS,
    HELD_MIN_TRIALS,
    HELD_PERIODS,
    LEARNING,
)
from mjx_atron.analysis.stats import code_to_letters
from mjx_atron.study.ground_truth import TOLERANCE, GroundTruth
from mjx_atron.study.refine import TIE_Z

TITLE = "2. Ground truth: controller landscapes"
HELD_FIGURE_LINES = 6  # the most disagreeing controllers a held-velocity figure draws


def landscapes_section(ctx: ReportContext) -> Section:
    """Each group's landscape: how it was made, its best controller and optimal set; then the
    landscape against the velocities of the controllers the trials held.
    """
    doc = Section(TITLE)
    groups = ctx.groups
    doc.p(
        "Each controller (one action per active module) is run from the settled robot; the "
        "first period is dropped as the transient, and the robot is turned to a random heading "
        f"for each repeat. The optimal set is every controller within {TOLERANCE:.0%} of the "
        "best mean velocity; it defines convergence."
    )
    if not groups:
        doc.note("The sweep has no recorded groups: no landscape.")
        return doc
    rows, tight = [], []
    for g in groups:
        land = g.land
        if land is None:
            rows.append([g.robot, g.physics, "-", "-", "-", "-", "-", "-", g.land_note])
            continue
        learners = [t for t in g.trials if t["strategy"] in LEARNING]
        ends = [t["final_controller"] for t in learners if t["final_controller"]]
        in_opt = sum(bool(t["final_in_optimal"]) for t in learners)
        opt = land.optimal_letters
        how = (
            f"enumerated: all {land.space}"
            if land.enumerated
            else f"sampled: {len(land.controllers)} of {land.space} (uniform sample plus the "
            "final controllers of the trials)"
        )
        edge, close = _edge(land)
        if close:
            tight.append(g.label)
        rows.append(
            [
                g.robot,
                g.physics,
                how,
                f"`{land.best[0]}` {land.best[1]:.4f} m/s",
                edge,
                f"{len(opt)}: "
                + ", ".join(f"`{c}`" for c in opt[:12])
                + (" ..." if len(opt) > 12 else ""),
                f"{land.periods} x {land.repeats}",
                f"{in_opt} of {len(ends)} learning trials",
                g.land_note,
            ]
        )
    doc.table(
        [
            "robot",
            "physics",
            "controllers",
            "best",
            "fastest outside the set",
            "optimal set",
            "periods x repeats",
            "ended in the optimal set (= converged at the end)",
            "source",
        ],
        rows,
    )
    _second_stage_table(doc, groups)
    _landscape_check_table(doc, groups, ctx.out_dir)
    if tight:
        doc.note(
            "The edge of the optimal set lies within the landscape's noise for "
            f"{', '.join(tight)}: the fastest controller outside the set and the slowest "
            "inside it are less than one sd (over periods and repeats) apart (or, after a "
            f"second stage, a refined mean lies within {TIE_Z:g} standard errors of the cut), so "
            "which of them count as converged rests on noise. More runs would sharpen it: "
            "`mjx-atron report FOLDER --refine 32 --refine-repeats N` (the second stage), or "
            "delete the cached landscape and run `mjx-atron report FOLDER --landscape-repeats N`."
        )
    return doc


def _second_stage_table(doc: Section, groups) -> None:
    """The de-noised sets: each second stage's winner with its standard error, the controllers
    tied with it, and whether the set's edge lies outside the noise.
    """
    refined = [g for g in groups if g.land is not None and g.land.refinement is not None]
    if not refined:
        doc.p(
            "**Second stage.** No landscape here has one: each best is the maximum of the "
            "screen's noisy estimates (biased up). `refine = 32` in the sweep file (or `report "
            "--refine 32`) runs the screen's best 32 and every controller a trial ended on 10 "
            "more times each from fresh headings and cuts the optimal set from those means."
        )
        return
    doc.p(
        "**Second stage (the de-noised sets).** The screen's best K controllers and every "
        "controller a trial ended on, run again from fresh headings; each run is one sample. The "
        "best and the optimal set (within "
        f"{TOLERANCE:.0%} of the refined best) are these means'. Tied: not told apart from the "
        f"best (their difference under {TIE_Z:g} standard errors). The edge is outside the noise "
        f"where every refined mean lies {TIE_Z:g} standard errors or more from the set's cut."
    )
    rows = []
    for g in refined:
        r = g.land.refinement
        names = code_to_letters(r.codes, g.k).tolist()
        tied = [n for n, t in zip(names, r.tied, strict=True) if t]
        opt = [n for n, o in zip(names, r.optimal, strict=True) if o]
        rows.append([
            g.robot,
            g.physics,
            f"{len(names)} (best {r.top_k} of the screen and the trials' final controllers) "
            f"x {r.runs} runs",
            f"`{names[0]}` {r.mean[0]:.4f} ± {r.se[0]:.4f} m/s",
            f"{len(tied)}: " + ", ".join(f"`{n}`" for n in tied[:8])
            + (" ..." if len(tied) > 8 else ""),
            f"{len(opt)}",
            f"{r.edge_z:.1f} SE: " + ("outside the noise" if r.edge_outside_noise
                                      else "within the noise"),
        ])  # fmt: skip
    doc.table(
        ["robot", "physics", "controllers refined", "best ± standard error", "tied with the best",
         "optimal set", "edge from the cut"],
        rows,
    )  # fmt: skip


def _landscape_check_table(doc: Section, groups, out_dir):
    checks = [(g, g.check) for g in groups]
    checks = [(g, c) for g, c in checks if c is not None]
    if not checks:
        return
    doc.p(
        "**The landscape against the trials.** A landscape runs each controller from the settled "
        "spawn pose; a learning robot reaches it from wherever its history has brought it. For "
        f"every controller the trials' modules executed (exploration included) {HELD_PERIODS} "
        f"or more periods in a row, over at least {HELD_MIN_PERIODS} such periods of "
        f"{HELD_MIN_TRIALS} or more trials, the table "
        f"sets its mean velocity from the {HELD_PERIODS}th period in a row on beside the "
        "landscape's. It "
        f"disagrees where the two differ by more than {TOLERANCE:.0%} of the landscape's best. "
        "Held controllers are the ones learners preferred, so the sample leans to the fast ones; "
        "where it disagrees and a controller would change sides of the optimal set's edge, "
        "convergence (to the landscape's set) is not the gait the robot met."
    )
    unchecked = [g.label for g, c in checks if not c["controllers"]]
    checks = [(g, c) for g, c in checks if c["controllers"]]
    if not checks:
        doc.note(
            f"No controller was held {HELD_PERIODS} periods in a row often enough to be checked "
            "in any group (the trials are short, or their modules kept changing actions)."
        )
        return
    rows = []
    for g, c in checks:
        dis = [r for r in c["controllers"] if r["disagrees"]]
        moves = [
            f"`{r['controller']}` would {'join' if r['would_join'] else 'leave'}"
            for r in c["controllers"]
            if r["would_join"] or r["would_leave"]
        ]
        rows.append(
            [
                g.robot,
                g.physics,
                str(len(c["controllers"])),
                str(len(c["controllers"]) - len(dis)),
                "; ".join(
                    f"`{r['controller']}` {r['held_velocity']:.4f} against "
                    f"{r['landscape_velocity']:.4f} ({r['n_periods']} periods, "
                    f"{r['n_trials']} trials)"
                    for r in dis[:4]
                )
                + (f"; {len(dis) - 4} more" if len(dis) > 4 else "")
                or "-",
                ", ".join(moves) or "-",
            ]
        )
    doc.table(
        [
            "robot",
            "physics",
            "controllers held",
            "agree",
            "disagree: held against landscape (m/s)",
            "optimal set by held velocity",
        ],
        rows,
    )
    if unchecked:
        doc.note(f"Nothing held long enough to check in {', '.join(unchecked)}.")
    for g, c in checks:
        dis = [r["controller"] for r in c["controllers"] if r["disagrees"]]
        if not dis:
            continue
        name = fig_held(g, dis[:HELD_FIGURE_LINES], out_dir)
        doc.fig(
            name,
            f"{g.robot} ({g.physics}): velocity of the disagreeing controllers by how long the "
            "trials had held them (points: at least 5 periods), against the landscape (dashed).",
        )


def _edge(land: GroundTruth) -> tuple[str, bool]:
    """The fastest controller outside the optimal set, and whether the edge is within noise (the
    second stage's test where it ran, else the screen's sd).
    """
    r = land.refinement
    if r is not None:
        outside = np.flatnonzero(~r.optimal)
        if not outside.size:
            return "-", not r.edge_outside_noise
        i = int(outside[0])
        k = len(land.controllers[0])
        share = r.mean[i] / r.mean[0]
        return (f"`{code_to_letters(r.codes[i], k)}` {r.mean[i]:.4f} m/s ({share:.0%} of the best; "
                "second stage)", not r.edge_outside_noise)  # fmt: skip
    out = [i for i in land.order() if not land.optimal[i]]
    if not out:
        return "-", False
    i = out[0]
    inside = [j for j in land.order() if land.optimal[j]]
    j = inside[-1]
    best = land.best[1]
    ratio = land.mean_velocity[i] / best if best > 0 else float("nan")
    gap = land.mean_velocity[j] - land.mean_velocity[i]
    close = bool(gap < max(land.std_velocity[i], land.std_velocity[j]))
    text = f"`{land.controllers[i]}` {land.mean_velocity[i]:.4f} m/s ({ratio:.0%} of the best)"
    return text, close
