"""Section 12 of the report (sweeps with reward delay or noise only): convergence per level."""

from __future__ import annotations

import math

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.numbers import fmt_ci, fmt_num, fmt_pct
from mjx_atron.analysis.report.reward_levels import DEFINITIONS, reward_path_rows

TITLE = "12. The physical robots' reward path"
CLAIM = ("the paper (section 4): the physical quadrupedal's reward was noisier and its best two "
         "gaits closer than in simulation, which 'may explain' its convergence almost 3 minutes "
         "slower")  # fmt: skip


def _row(r: dict) -> list[str]:
    lo, hi = r["converged_ci"]
    share = f"{r['converged']}/{r['learners']} ({fmt_pct(lo)} - {fmt_pct(hi)})"
    return [r["strategy"], f"{r['alpha']:g} / {r['epsilon']:g}", f"{r['delay_s']:g}",
            f"{r['noise_m']:g}", str(r["n"]), share if r["learners"] else "-",
            fmt_ci(r["median_time_s"], r["median_time_ci"], 3),
            fmt_ci(r["velocity"], r["velocity_ci"]),
            fmt_ci(r["difference"], r["difference_ci"])]  # fmt: skip


def reward_path_section(ctx: ReportContext) -> Section:
    """Per group with reward-path cells: a table per level and the noise the gaits blur at;
    summary.json's "reward_path". A sweep without them gets no section (no blocks).
    """
    doc = Section(TITLE)
    found = [(g, reward_path_rows(g)) for g in ctx.groups]
    found = [(g, rows) for g, rows in found if rows]
    if not found:
        doc.blocks = []
        return doc
    doc.p("Definitions: " + "; ".join(f"**{k}**: {v}" for k, v in DEFINITIONS.items()) + ".")
    out = []
    doc.summary["reward_path"] = {"definitions": DEFINITIONS, "rows": out}
    for g, rows in found:
        doc.h3(g.label)
        doc.table(["strategy", "ALPHA / EPSILON", "delay (s a hop)", "noise sd (m)", "trials",
                   "converged", "median time (s)", "velocity (m/s)", "- baseline (m/s)"],
                  [_row(r) for r in rows])  # fmt: skip
        for (s, a), lost in {(r["strategy"], r["alpha"]): r["noise_lost_m"] for r in rows}.items():
            r = next(x for x in rows if x["strategy"] == s and x["alpha"] == a)
            lost_text = "no noise level of the sweep" if lost is None else f"{lost:g} m"
            doc.p(f"{s}, ALPHA {a:g}: gap between the best two gaits {fmt_num(r['gap_m'], 3)} m a "
                  f"period, so they blur at a noise sd of {fmt_num(r['noise_limit_m'], 3)} m "
                  f"(noise_limit); measured, fewer trials converge from {lost_text} (noise_lost)."
                  )  # fmt: skip
        out += [{"group": g.name, "robot": g.robot, "physics": g.physics, **r} for r in rows]
    timed = [r for r in out if r["baseline"] and (r["delay_s"] or r["noise_m"])
             and math.isfinite(r["median_time_s"])
             and math.isfinite(r["baseline_median_time_s"])]  # fmt: skip
    slower = sum(r["median_time_s"] > r["baseline_median_time_s"] for r in timed)
    doc.p(f"Against {CLAIM}: {slower} of {len(timed)} delay or noise cells with converged trials "
          "have a longer median convergence time than their baseline's (point estimates; the "
          "CIs are in the tables).")  # fmt: skip
    return doc
