"""Section 13 of the report (sweeps with carried cells only): adaptation after a reconfiguration."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from mjx_atron.analysis.report.adaptation import DEFINITIONS, adaptation_rows
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.numbers import fmt_num
from mjx_atron.analysis.report.sections.faults import ci_text, times_text
from mjx_atron.study.ground_truth import safe_name
from mjx_atron.study.progress import window_periods

TITLE = "13. Self-reconfiguration"
CLAIM = ("the paper (section 5): after a self-reconfiguration the modules keep learning in the "
         "new shape")  # fmt: skip


def verdict(row: dict) -> str:
    """Against the claim: carried learners that start behind learning from scratch did not keep
    what they learned; ahead or level, they did (the early phase's paired difference).
    """
    d = row["early"]["difference"]
    if not d["n"] or not math.isfinite(d["ci_lo"]):
        return "not decided (too few pairs)"
    if d["ci_lo"] > 0:
        return "kept learning: ahead of learning B from scratch after the switch"
    if d["ci_hi"] < 0:
        return "behind: slower than learning B from scratch after the switch"
    return "level: no faster or slower than learning B from scratch after the switch"


def _figure(g, rows: list[dict], out_dir) -> str:
    fig = Figure(figsize=(8, 2.2 + 1.6 * len(rows)), dpi=100)
    axes = fig.subplots(len(rows), 1, squeeze=False)[:, 0]
    for ax, r in zip(axes, rows, strict=True):
        for key, color, label in (("trace_scratch", "#7f7f7f", "from scratch (paired)"),
                                  ("trace_carried", "#1f77b4", "carried")):  # fmt: skip
            trace = r[key]
            ax.plot(np.arange(trace.size) * g.period_s / 60, trace, color=color, lw=0.8,
                    label=label)  # fmt: skip
        ax.axhline(0.95 * r["level"], color="#2ca02c", lw=0.6, ls="--", label="0.95 x level")
        ax.set_title(f"{g.robot} {g.physics} {r['strategy']}: carried from {r['carry_from']} s",
                     fontsize=9)  # fmt: skip
        ax.set_ylabel("velocity (m/s)")
        ax.legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("learning time on B (min; carried: since the switch)")
    fig.tight_layout()
    name = f"reconfiguration_{safe_name(g.name)}.png"
    fig.savefig(out_dir / name)
    return name


def reconfiguration_section(ctx: ReportContext) -> Section:
    """Per carried group: a figure and a table against B from scratch; summary.json's
    "reconfiguration". A sweep without carried cells gets no section (no blocks).
    """
    doc = Section(TITLE)
    by_name = {g.name: g for g in ctx.groups}
    found = []
    for g in ctx.groups:
        scratch = by_name.get(g.name.removesuffix("__carried"))
        if g.name.endswith("__carried") and scratch is not None:
            rows = adaptation_rows(g, scratch, window_periods(scratch.n_periods,
                                                              scratch.period_s))
            if rows:
                found.append((g, rows))
    if not found:
        doc.blocks = []
        return doc
    doc.p("Definitions: " + "; ".join(f"**{k}**: {v}" for k, v in DEFINITIONS.items()) + ".")
    out = []
    doc.summary["reconfiguration"] = {"definitions": DEFINITIONS, "rows": out}
    for g, rows in found:
        doc.h3(g.label)
        doc.fig(_figure(g, rows, ctx.out_dir),
                f"Mean velocity of the carried trials of {g.robot} ({g.physics}) and their "
                "paired trials learning from scratch, from the switch on.")  # fmt: skip
        doc.table(
            ["carried from", "strategy", "pairs", "level (m/s)",
             "early: carried - scratch (m/s, 95% CI)", "adapted (carried)",
             "adapted (scratch)", "converged (carried)", "converged (scratch)", "verdict"],
            [[r["carry_from"], r["strategy"], str(r["pairs"]), fmt_num(r["level"], 4),
              ci_text(r["early"]["difference"]), times_text(r["adaptation"]["carried"], "reached"),
              times_text(r["adaptation"]["scratch"], "reached"),
              times_text(r.get("convergence", {}).get("carried"), "reached"),
              times_text(r.get("convergence", {}).get("scratch"), "reached"), verdict(r)]
             for r in rows],
        )  # fmt: skip
        for r in rows:
            out.append({"group": g.name, "robot": g.robot, "physics": g.physics,
                        **{k: v for k, v in r.items() if not k.startswith("trace_")},
                        "verdict": verdict(r)})  # fmt: skip
    kept = sum(r["verdict"].startswith(("kept", "level")) for r in out)
    doc.p(f"Against {CLAIM}: {kept} of {len(out)} carried cells were not behind learning the new "
          "shape from scratch after the switch (the early phase's paired difference CI reaches "
          "0 or above).")  # fmt: skip
    return doc
