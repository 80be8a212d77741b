"""Section 11 of the report (sweeps with faults only): velocity around each fault, recovery time."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.fault_recovery import DEFINITIONS, PHASES, fault_rows
from mjx_atron.analysis.report.numbers import fmt_ci, fmt_num, fmt_pct
from mjx_atron.study.ground_truth import safe_name

TITLE = "11. Faults"
CLAIM = "the paper (section 5): the strategy \"seamlessly adapted to failed modules\""


def ci_text(d: dict, digits: int = 4) -> str:
    """A fault_recovery.ci_summary as 'mean (lo - hi)'; '-' without values (its mean is nan)."""
    return fmt_ci(d["mean"], (d["ci_lo"], d["ci_hi"]), digits)


def times_text(r: dict | None, done_key: str = "recovered") -> str:
    """A fault_recovery.time_summary as a table cell: k/n (share CI), median (CI); None: -."""
    if r is None:
        return "-"
    lo, hi = r["share_ci"]
    text = f"{r[done_key]}/{r['n']} ({fmt_pct(lo)} - {fmt_pct(hi)})"
    if r[done_key]:
        mlo, mhi = r["median_ci"]
        text += f", median {fmt_num(r['median_s'], 3)} s ({fmt_num(mlo, 3)} - {fmt_num(mhi, 3)})"
    return text


def verdict(row: dict) -> str:
    """Against the paper's claim: adapted where the after phase is not below the paired trials."""
    after = row["after"]["difference"]
    if not after["n"] or not math.isfinite(after["ci_hi"]):
        return "not decided (no after phase or too few pairs)"
    if after["ci_hi"] >= 0:
        return "adapted: after the window not slower than the same trials without the fault"
    return "not adapted: after the window still slower than the same trials without the fault"


def _figure(g, rows: list[dict], out_dir) -> str:
    cols = 1 if len(rows) <= 3 else 2  # (a sweep of every fault kind: two columns, not a tower)
    n = math.ceil(len(rows) / cols)
    fig = Figure(figsize=(8 * cols, 2.4 * n), dpi=100)
    grid = fig.subplots(n, cols, squeeze=False)
    axes = grid.ravel()[: len(rows)]
    for ax in grid.ravel()[len(rows):]:
        ax.set_visible(False)
    t = np.arange(g.n_periods) * g.period_s / 60
    for ax, r in zip(axes, rows, strict=True):
        ax.plot(t, r["trace_paired"], color="#7f7f7f", lw=0.8, label="no fault (paired)")
        ax.plot(t, r["trace_fault"], color="#d62728", lw=0.8, label="fault")
        lo, hi = (x / 60 for x in r["window_s"])
        ax.axvspan(lo, max(hi, lo + g.period_s / 60), color="#ffbb78", alpha=0.4)
        ax.set_title(f"{g.robot} {g.physics} {r['strategy']}: {r['faults']}", fontsize=9)
        ax.set_ylabel("velocity (m/s)")
        ax.legend(fontsize=7, loc="upper left")
    for c in range(cols):  # the lowest plot of each column
        axes[c::cols][-1].set_xlabel("learning time (min)")
    fig.tight_layout()
    name = f"faults_{safe_name(g.name)}.png"
    fig.savefig(out_dir / name)
    return name


def faults_section(ctx: ReportContext) -> Section:
    """Per group with faults: a figure, a table of phases and recovery; summary.json's "faults".
    A sweep without faults gets no section (its blocks are empty).
    """
    doc = Section(TITLE)
    found = [(g, fault_rows(g.run.reward, g.run.trials, g.period_s)) for g in ctx.groups]
    found = [(g, rows) for g, rows in found if rows]
    if not found:
        doc.blocks = []
        return doc
    doc.p(
        "Each fault cell against the same trials without the fault (trial i of both shares its "
        "random stream until the fault starts). Definitions: "
        + "; ".join(f"**{k}**: {v}" for k, v in DEFINITIONS.items()) + "."
    )
    out = []
    doc.summary["faults"] = {"definitions": DEFINITIONS, "rows": out}
    for g, rows in found:
        doc.h3(g.label)
        doc.fig(_figure(g, rows, ctx.out_dir),
                f"Mean velocity of the fault trials and their paired fault-free trials, "
                f"{g.robot} ({g.physics}); shaded: the fault window.")  # fmt: skip
        doc.table(
            ["faults", "strategy", "pairs",
             *(f"{ph}: fault - paired (m/s, 95% CI)" for ph in PHASES),
             "recovered (fault)", "recovered (paired: the rule's floor)", "verdict"],
            [[r["faults"], r["strategy"], str(r["pairs"]),
              *(ci_text(r[ph]["difference"]) for ph in PHASES),
              times_text(r["recovery"]["fault"]), times_text(r["recovery"]["paired"]),
              verdict(r)] for r in rows],
        )  # fmt: skip
        for r in rows:
            out.append({"group": g.name, "robot": g.robot, "physics": g.physics,
                        **{k: v for k, v in r.items() if not k.startswith("trace_")},
                        "verdict": verdict(r)})  # fmt: skip
    adapted = sum(r["verdict"].startswith("adapted") for r in out)
    doc.p(f"Against {CLAIM}: {adapted} of {len(out)} fault cells adapted by this test (the after "
          "phase's difference CI reaches 0 or above).")  # fmt: skip
    return doc
