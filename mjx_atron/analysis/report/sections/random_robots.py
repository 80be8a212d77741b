"""Section 15 of the report (sweeps of many robots only): the title claim on a sample of robots."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.numbers import fmt_num, fmt_p, fmt_pct, wilson_ci
from mjx_atron.analysis.report.robot_sample import (
    DEFINITIONS,
    FDR,
    FEATURES,
    MIN_ROBOTS,
    dependence,
    robot_rows,
)
from mjx_atron.sim.model import build_robot
from mjx_atron.study.ground_truth import safe_name
from mjx_atron.study.progress import summary_window
from mjx_atron.viz.record import run_clip
from mjx_atron.viz.video import render_clip

TITLE = "15. Many robots: the title claim"
CLAIM = "the paper's title: one learner works whatever the morphology"
GALLERY = 5  # robots at each end of the ratio's ranking
GALLERY_MINUTES = 2.0  # of each best trial's start (report --gallery)
GALLERY_SIZE = (320, 240)
GALLERY_FPS = 10.0


def render_gallery(g, trial: int, path, minutes: float = GALLERY_MINUTES) -> None:
    """A GIF of a group's trial (its run folder's actions replayed in C MuJoCo)."""
    clip = run_clip(g.run.path, trial, minutes)
    render_clip(clip, path, GALLERY_FPS, *GALLERY_SIZE)


def _pairs(g) -> int:
    """Self-collision pairs of a group's robot (its model's explicit pairs)."""
    return int(build_robot(g.morph, g.physics).mj_model.npair) if g.morph.self_collision else 0


def _figure(rows: list[dict], strategy: str, out_dir) -> str:
    fig = Figure(figsize=(10, 6.4), dpi=100)
    axes = fig.subplots(2, 4).ravel()
    ratio = np.array([r["ratio"] for r in rows], float)
    sig = np.array([r["significant"] for r in rows])
    finite = ratio[np.isfinite(ratio) & (ratio > 0)]
    axes[0].hist(np.log2(finite), bins=30, color="#1f77b4")
    axes[0].axvline(0.0, color="#7f7f7f", lw=0.8, ls="--")
    axes[0].set_xlabel("log2(learned / random)", fontsize=8)
    axes[0].set_ylabel("robots", fontsize=8)
    for ax, f in zip(axes[1:], FEATURES, strict=True):
        x = np.array([r[f] for r in rows], float)
        ax.scatter(x[~sig], ratio[~sig], s=6, color="#d62728", label="not significant")
        ax.scatter(x[sig], ratio[sig], s=6, color="#1f77b4", label="significant")
        ax.axhline(1.0, color="#7f7f7f", lw=0.6, ls="--")
        ax.set_xlabel(f, fontsize=8)
        ax.set_ylabel("learned / random", fontsize=8)
    axes[1].legend(fontsize=6)
    fig.suptitle(f"{strategy}: one point a robot", fontsize=10)
    fig.tight_layout()
    name = f"robots_{strategy}.png"
    fig.savefig(out_dir / name)
    return name


def verdict(share: float, lo: float) -> str:
    """The title claim, read from the share of robots significantly better than random."""
    if not math.isfinite(share):
        return "not decided"
    if lo >= 0.9:
        return "holds for this sample: at least 90% of the robots learn better than random"
    if share >= 0.5:
        return "holds for most robots of this sample, not for every one"
    return "does not hold for this sample: most robots do not learn better than random"


def random_robots_section(ctx: ReportContext) -> Section:
    """Per learning strategy over the sweep's robots (at least MIN_ROBOTS with random trials):
    ratios, multiple-test-corrected significance, dependence on shape, the two ends of the
    ranking; summary.json's "robots". Other sweeps get no section (no blocks).
    """
    doc = Section(TITLE)
    groups = [g for g in ctx.groups if any(t["strategy"] == "random" for t in g.run.trials)]
    if len({g.robot for g in groups}) < MIN_ROBOTS:
        doc.blocks = []
        return doc
    window = summary_window(groups[0].n_periods, groups[0].period_s)
    rows = robot_rows(groups, window, _pairs)
    doc.p("Definitions: " + "; ".join(f"**{k}**: {v}" for k, v in DEFINITIONS.items()) + ".")
    out = {"definitions": DEFINITIONS, "strategies": {}}
    doc.summary["robots"] = out
    verdicts = {}
    for strategy in sorted({r["strategy"] for r in rows}):
        mine = [r for r in rows if r["strategy"] == strategy]
        n_sig = sum(r["significant"] for r in mine)
        lo, hi = wilson_ci(n_sig, len(mine))
        share = n_sig / len(mine)
        ratios = np.array([r["ratio"] for r in mine], float)
        doc.h3(f"{strategy} against random, {len(mine)} robots")
        doc.fig(_figure(mine, strategy, ctx.out_dir),
                f"{strategy}: the distribution of learned / random velocity ratios over the "
                "robots, and each ratio against the robot's shape features (blue: significantly "
                f"better than random, Benjamini-Hochberg FDR {FDR:g}).")  # fmt: skip
        dep = dependence(mine)
        doc.table(["feature", "Spearman rho", "P", "robots"],
                  [[f"{k} ({FEATURES[k]})", fmt_num(d["rho"], 2), fmt_p(d["p"]), str(d["n"])]
                   for k, d in dep.items()])  # fmt: skip
        ranked = sorted((r for r in mine if math.isfinite(r["ratio"])), key=lambda r: -r["ratio"])
        ends = ranked[:GALLERY] + ranked[-GALLERY:] if len(ranked) > 2 * GALLERY else ranked
        doc.table(["robot", "modules", "ratio", "adjusted P", "GIF of its best trial"],
                  [[r["robot"], str(r["modules"]), fmt_num(r["ratio"], 2),
                    fmt_p(r["p_adjusted"]),
                    f"`mjx-atron render --run groups/{r['group']} --trial {r['best_trial']} "
                    f"--minutes 2 --out {r['robot']}.gif`"] for r in ends])  # fmt: skip
        if ctx.gallery:
            by_name = {g.name: g for g in groups}
            for r in ends:
                name = f"gallery_{strategy}_{safe_name(r['robot'])}.gif"
                render_gallery(by_name[r["group"]], r["best_trial"], ctx.out_dir / name)
                doc.fig(name, f"{r['robot']} ({r['modules']} modules): its best {strategy} "
                              f"trial, the first {GALLERY_MINUTES:g} minutes; learned / random "
                              f"{fmt_num(r['ratio'], 2)}.")  # fmt: skip
        verdicts[strategy] = verdict(share, lo)
        doc.p(f"{n_sig} of {len(mine)} robots ({fmt_pct(share)}, 95% CI {fmt_pct(lo)} - "
              f"{fmt_pct(hi)}) learn significantly better than random; median ratio "
              f"{fmt_num(float(np.nanmedian(ratios)), 2)}. Against {CLAIM}: "
              f"{verdicts[strategy]}.")  # fmt: skip
        out["strategies"][strategy] = {
            "robots": len(mine), "significant": n_sig, "share_ci": [lo, hi],
            "median_ratio": float(np.nanmedian(ratios)), "dependence": dep,
            "verdict": verdicts[strategy], "rows": mine,
        }  # fmt: skip
    return doc
