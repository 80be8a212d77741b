"""Section 9 of the report: the paper's claims, the comparison row by row, the paper's numbers."""

from __future__ import annotations

from mjx_atron.analysis.report.claims import MEASURES, claims_table
from mjx_atron.analysis.report.comparison import Comparison
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section, Status, glance_counts
from mjx_atron.analysis.report.groups import HOLD_PERIODS

TITLE = "9. Comparison with the paper"


def paper_section(ctx: ReportContext) -> Section:
    """The paper's claims, one row each with a verdict per preset, then every figure the paper
    gives for its simulations beside the sweep's, with a status each; summary.json's "claims"
    and "paper_comparison": the rows.
    """
    doc = Section(TITLE)
    paper = ctx.paper
    comparison = Comparison(ctx.groups, ctx.cells, ctx.minutes, paper, more=MEASURES)
    rows = comparison.build()
    doc.summary["paper_comparison"] = rows
    claims = claims_table(rows, comparison.presets())
    doc.summary["claims"] = claims
    n_not_run, n_planned = len(comparison.not_run), len(comparison.planned)
    if n_not_run:
        doc.p(
            f"**The sweep is unfinished: {n_planned - n_not_run} of its {n_planned} "
            "groups have run.** Rows about the robots still to run are marked not comparable, "
            "a physics preset none of whose groups has run has no rows yet, and rows that pool "
            "robots pool only those that have run."
        )
    _claims(doc, claims, comparison.presets())
    doc.h3("Every figure, beside ours")
    doc.p(
        "Every figure the paper gives for its simulations, beside ours. Status: **agrees** (no "
        "significant difference at 5%, or the paper's claim holds significantly), **differs "
        "(significant)**, **differs (qualitative)** (a claim the paper makes without a number, "
        "against ours, untested), **inconclusive** (the claim is neither confirmed nor "
        "contradicted significantly), **not comparable** (the sweep lacks the robot or strategy, "
        "or is shorter than the paper's 60-minute trials). Convergence is the paper's rule (the "
        f"first entry into the optimal set held {HOLD_PERIODS} periods, fallbacks allowed), "
        "with the trials still in the set at the end beside it; convergence times are over "
        "converged trials only. The paper's numbers, with their sources, are in "
        "`mjx_atron/analysis/report/paper_numbers.json`."
    )
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    doc.p("At a glance: " + ", ".join(f"{k}: {n}" for k, n in glance_counts(counts)) + ".")
    doc.table(
        ["result", "physics", "paper", "ours", "difference", "test", "status", "note"],
        [
            [
                r["result"],
                r["physics"],
                r["paper"],
                r["ours"],
                r["difference"],
                r["test"],
                Status(r["status"]),
                r["note"],
            ]
            for r in rows
        ],
    )
    doc.h3("The paper's numbers")
    doc.table(
        ["key", "value", "source"],
        [[f"`{k}`", _paper_value(v), v["source"]] for k, v in paper.items()],
    )
    return doc


def _claims(doc: Section, claims: list[dict], presets: list[str]) -> None:
    """The claims table: one row per claim of the paper, a number and a verdict per preset."""
    doc.h3("The paper's claims")
    doc.p(
        "One row per claim of the paper, with its number, ours under each physics preset, the "
        "test and a verdict. A verdict combines the claim's checks in the table below: "
        "**differs** if one differs, then differs (qualitative), not comparable, inconclusive, "
        "and **agrees** only where every check agrees; **not measured**: this package does not "
        "test the claim, and the test column says why. Convergence is the paper's rule (the "
        f"first entry into the optimal set held {HOLD_PERIODS} periods, fallbacks allowed)."
    )
    header = ["claim", "where", "paper", "test"]
    for physics in presets:
        header += [f"ours ({physics})", f"verdict ({physics})"]
    table = []
    for c in claims:
        test = f"not measured: {c['why_not']}" if c["why_not"] else c["test"]
        line = [c["text"], c["where"], c["paper"], test]
        for physics in presets:
            mine = c["physics"][physics]
            line += [mine["ours"], Status(mine["verdict"])]
        table.append(line)
    doc.table(header, table)


def _paper_value(v: dict) -> str:
    parts = []
    for key in ("value", "mean", "sd", "of", "n", "1", "2", "3", "4"):
        if key in v:
            val = v[key]
            text = ", ".join(map(str, val)) if isinstance(val, list) else str(val)
            parts.append(
                text if key == "value" else f"{key if key.isalpha() else key + '-step'} {text}"
            )
    unit = f" {v['unit']}" if "unit" in v else ""
    return "; ".join(parts) + unit
