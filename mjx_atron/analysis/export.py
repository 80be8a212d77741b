"""`mjx-atron export`: a run or sweep folder as one tidy table, one row per trial and window of
periods, every parameter a column, as CSV (and Parquet, where pyarrow is installed), for pandas,
polars or R without this package.
"""

from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path

import numpy as np

from mjx_atron.analysis.stats import controller_codes
from mjx_atron.sim.morphology import parse_morphology
from mjx_atron.study.results import Run, SweepResults, load_run

COLUMNS = ["group", "robot", "physics", "strategy", "alpha", "epsilon", "q_init", "seed",
           "cell", "trial", "window", "start_min", "end_min", "periods", "velocity",
           "controller", "diverged"]  # fmt: skip


def rows_of_run(run: Run, group: str, window_min: float) -> list[dict]:
    """The rows of one run folder (a group): per trial, per window of window_min minutes, the
    mean velocity (m/s) over its periods, the preferred controller at its last period (one
    letter an active module: S HomeStop, R RightRotate, L LeftRotate), and whether the trial
    had diverged by then.
    """
    period_s = run.period_s
    per = max(1, int(round(window_min * 60.0 / period_s)))
    n_trials, n_periods = run.reward.shape
    active = parse_morphology(run.meta["config"]["morphology"]).active
    letters = controller_codes(run.q, active, letters=True)  # (trials, periods)
    velocity = run.reward / period_s
    out = []
    for t, spec in enumerate(run.trials):
        for w in range(math.ceil(n_periods / per)):
            a, b = w * per, min(n_periods, (w + 1) * per)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # a diverged trial's NaNs
                v = float(np.nanmean(velocity[t, a:b])) if b > a else float("nan")
            out.append({
                "group": group, "robot": spec["robot"], "physics": spec["physics"],
                "strategy": spec["strategy"], "alpha": spec["alpha"], "epsilon": spec["epsilon"],
                "q_init": spec["q_init"], "seed": spec["seed"], "cell": spec["cell"],
                "trial": spec["index"], "window": w, "start_min": a * period_s / 60.0,
                "end_min": b * period_s / 60.0, "periods": b - a, "velocity": v,
                "controller": str(letters[t, b - 1]), "diverged": bool(run.diverged[t, b - 1]),
            })  # fmt: skip
    return out


def tidy_rows(folder: Path, window_min: float = 1.0) -> list[dict]:
    """Every row of a run or sweep folder (rows_of_run of each group)."""
    loaded = load_run(folder)
    if isinstance(loaded, SweepResults):
        return [r for g, run in loaded.runs.items() for r in rows_of_run(run, g, window_min)]
    cfg = loaded.meta.get("config", {})
    return rows_of_run(loaded, f"{cfg.get('robot')}__{cfg.get('physics')}", window_min)


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


def write_parquet(rows: list[dict], path: Path) -> None:
    """Parquet through pyarrow (ImportError where it is not installed)."""
    import pyarrow as pa  # (an optional dependency: only this writer needs it)
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_pylist(rows), path)
