"""``write_report``: read a sweep folder, analyse its groups, and write the report's files.

The report is the sections of ``sections.SECTIONS``, in order, rendered as report.md and as a
self-contained report.html; beside them summary.json (what the sections found, per cell, per
trial) and summary.csv (one row per cell).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from mjx_atron.analysis.report.answer import answer_lines
from mjx_atron.analysis.report.comparison import load_paper_numbers
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Doc, render_html, render_markdown
from mjx_atron.analysis.report.groups import (
    CSV_FIELDS,
    HOLD_PERIODS,
    MAX_BLIP,
    Group,
    build_groups,
    cell_summary,
)
from mjx_atron.analysis.report.sections import SECTIONS
from mjx_atron.core.defaults import PERIOD_S
from mjx_atron.core.learner import INIT_PERIODS
from mjx_atron.study.ground_truth import (
    TOLERANCE,
    ReportError,
    json_ready,
    log_to_stderr,
    sweep_refine_settings,
)
from mjx_atron.study.refine import summary as refinement_summary
from mjx_atron.study.results import RunFolderError, SweepResults, load_run, run_as_sweep

FORMAT = "mjx-atron-report/1"
CONVERGENCE_TEXT = (
    "**Convergence, two rules.** *Converged* (the paper's, sections 3.1-3.3, and the report's "
    "unless a table says otherwise): the censored preferred controller enters the optimal set "
    f"and stays in it at least {HOLD_PERIODS} periods; its time is that first entry's, and later "
    "fallbacks out of the set are allowed and counted (`fallbacks`, `n_with_fallbacks`). An entry "
    f"fewer than {HOLD_PERIODS} periods before the end does not count. *Converged at the end* "
    "(stricter): in the optimal set from some period to the end of the trial, timed from that "
    "period (`converged_at_end`, `convergence_at_end_*` in summary.csv and summary.json). Random "
    "trials are not learners (their preferred controller is never what they run): they have "
    "neither, and their convergence columns are empty."
)


def _load(sweep_dir: Path) -> SweepResults:
    try:
        res = load_run(sweep_dir)
    except RunFolderError as e:
        raise ReportError(str(e)) from None
    except (OSError, json.JSONDecodeError, KeyError, ValueError) as e:
        raise ReportError(f"{sweep_dir}: cannot read the sweep folder: {e}") from None
    return res if isinstance(res, SweepResults) else run_as_sweep(res)


def _cells(sweep: SweepResults) -> list[dict]:
    """The sweep's cells (cells.csv), typed."""
    out = []
    for c in sweep.cells:
        out.append(
            {
                "cell": int(c["cell"]),
                "robot": c["robot"],
                "physics": c["physics"],
                "strategy": c["strategy"],
                "alpha": float(c["alpha"]),
                "epsilon": float(c["epsilon"]),
                "q_init": c.get("q_init", "") or "",
                "trials": int(c["trials"]),
                "group": c.get("group") or f"{c['robot']}__{c['physics']}",
            }
        )
    return out


def write_report(
    sweep_dir,
    out_dir=None,
    landscape_limit: int = 729,
    landscape_periods: int = 3,
    landscape_repeats: int = 2,
    log=log_to_stderr,
    engine: str = "jax",
    refine: int | None = None,
    refine_repeats: int | None = None,
    gallery: bool = False,
) -> Path:
    """Write the report of a sweep folder, or of a run folder (a one-cell sweep), into out_dir
    (default sweep_dir/report); returns it.

    Refuses (ReportError) an out_dir that exists. Landscapes are read from, or computed into,
    sweep_dir/landscapes/ (computing runs physics with `engine`: minutes on a CPU). refine,
    refine_repeats: the landscapes' second stage (ground_truth.with_second_stage); None: the
    sweep file's (none by default). gallery: render the GIFs of the robots section 15 ranks
    at both ends (C MuJoCo replays of their best trials: seconds each).
    """
    t_start = time.perf_counter()
    sweep_dir = Path(sweep_dir)
    out_dir = Path(out_dir) if out_dir is not None else sweep_dir / "report"
    if out_dir.exists():
        raise ReportError(f"report folder {out_dir} already exists; choose a new --out")
    if not sweep_dir.is_dir():
        raise ReportError(f"{sweep_dir} is not a folder")
    sweep = _load(sweep_dir)
    man = sweep.manifest
    paper = load_paper_numbers()
    cells = _cells(sweep)
    minutes = float(man.get("minutes", 0.0))
    file_refine, file_repeats = sweep_refine_settings(sweep_dir)
    refine = file_refine if refine is None else refine
    refine_repeats = file_repeats if refine_repeats is None else refine_repeats

    # groups: runs, morphologies, landscapes, per-trial analysis
    groups, missing = build_groups(sweep, sweep_dir, landscape_limit, landscape_periods,
                                   landscape_repeats, engine, log, refine,
                                   refine_repeats)  # fmt: skip
    for gname, info in man.get("groups", {}).items():
        if gname not in sweep.runs:
            missing.append(
                f"group {gname} has no run folder yet (manifest status: "
                f"{info.get('status', 'pending')})"
            )
    by_name = {g.name: g for g in groups}
    cell_rows = [cell_summary(by_name.get(c["group"]), c) for c in cells]

    out_dir.mkdir(parents=True)
    ctx = ReportContext(sweep, groups, cells, cell_rows, minutes, paper, missing, out_dir, gallery)
    doc, found = Doc(), {}
    for write_section in SECTIONS:
        section = write_section(ctx)
        doc.blocks += section.blocks
        found |= section.summary

    glance = {}
    for r in found["paper_comparison"]:
        glance[r["status"]] = glance.get(r["status"], 0) + 1
    kind = "Sweep" if (sweep_dir / "sweep.json").is_file() else "Run"
    title = f"{kind} report: {man.get('name', sweep_dir.name)}"
    answer = answer_lines(groups)
    intro = [
        *(f"**{line}**" for line in answer),
        f"Folder `{sweep_dir}`; generated {time.strftime('%Y-%m-%d %H:%M:%S')} by "
        f"`mjx_atron.analysis.report` in {time.perf_counter() - t_start:.0f} s.",
        "Ground truth: each robot's controller landscape; its optimal set defines convergence. "
        f"Controller changes lasting {MAX_BLIP} periods or less are censored (as in the paper).",
        CONVERGENCE_TEXT,
    ]
    (out_dir / "report.md").write_text(render_markdown(doc, title, intro))
    (out_dir / "report.html").write_text(render_html(doc, title, intro, out_dir, glance))
    _write_summary_csv(out_dir / "summary.csv", cell_rows)
    summary = _summary(sweep_dir, man, groups, cell_rows, found, missing, doc.figures)
    summary["answer"] = answer
    (out_dir / "summary.json").write_text(json.dumps(json_ready(summary), indent=1) + "\n")
    log(f"report written to {out_dir} ({time.perf_counter() - t_start:.0f} s)")
    return out_dir


def _write_summary_csv(path: Path, cell_rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for row in cell_rows:
            w.writerow({k: ("" if v is None else v) for k, v in json_ready(row).items()})


def _landscape_summary(g: Group) -> dict | None:
    """A group's landscape in summary.json (None where it has none)."""
    if g.land is None:
        return None
    return {
        "robot": g.robot,
        "physics": g.physics,
        "method": g.land.method,
        "origin": g.land.origin,
        "controllers_evaluated": len(g.land.controllers),
        "controller_space": g.land.space,
        "best": g.land.best[0],
        "best_velocity": g.land.best[1],
        "optimal": g.land.optimal_letters,
        "files": [str(p) for p in g.land.files],
        "refined": (refinement_summary(g.land.refinement, g.k)
                    if g.land.refinement is not None else None),  # fmt: skip
    }


def _summary(sweep_dir: Path, man: dict, groups: list[Group], cell_rows: list[dict],
             found: dict, missing: list[str], figures: list[str]) -> dict:  # fmt: skip
    """summary.json: the sweep, the definitions, landscapes, cells, trials and what the sections
    found (Table 1, Fig. 4, the paper's claims and the comparison, the ALPHA x EPSILON answers,
    the faults and reward path where the sweep has them).
    """
    return {
        "format": FORMAT,
        "sweep": {
            "name": man.get("name"),
            "path": str(sweep_dir),
            "minutes": float(man.get("minutes", 0.0)),
            "n_periods": man.get("n_periods"),
            "period_s": float(man.get("period_s", PERIOD_S)),
            "status": man.get("status"),
            "wall_s": man.get("wall_s"),
        },
        "definitions": {
            "max_blip": MAX_BLIP,
            "initial_phase_periods": INIT_PERIODS,
            "hold_periods": HOLD_PERIODS,
            "converged": (
                f"first entry into the optimal set held {HOLD_PERIODS} periods (the paper's); "
                "fallbacks after it allowed and counted"
            ),
            "converged_at_end": "in the optimal set from the convergence period to the end",
            "convergence_time_s": (
                "(convergence period + 1) * period_s, from the trial's start "
                "(convergence_at_end_time_s likewise)"
            ),
            "random_trials": "no convergence: not learners",
            "optimal_set": f"landscape controllers within {TOLERANCE:.0%} of the best",
        },
        "landscapes": {g.name: _landscape_summary(g) for g in groups},
        "landscape_notes": {g.name: g.land_note for g in groups if g.land_note},
        "landscape_check": {g.name: g.check for g in groups},
        "window_min": {g.name: list(g.window) for g in groups},
        "cells": cell_rows,
        "trials": [
            {k: v for k, v in t.items() if k != "transitions"}
            | {"transitions": [list(x) for x in t["transitions"]]}
            for g in groups
            for t in g.trials
        ],
        "transitions": found["transitions"],
        "fig4": found["fig4"],
        "claims": found["claims"],
        "paper_comparison": found["paper_comparison"],
        "alpha_epsilon": found["alpha_epsilon"],
        **{k: found[k] for k in ("faults", "reward_path") if k in found},  # (sections 11, 12)
        "missing": missing,
        "figures": figures,
    }
