"""Robots of growing size (millipede-N): settling read from the trials themselves, and trends."""

from __future__ import annotations

import math
import re

import numpy as np
from scipy import stats

from mjx_atron.analysis.report.numbers import mean_ci, median_ci, wilson_ci

SIZE_RE = re.compile(r"millipede-(\d+)")
SETTLE_PERIODS = 10  # the moving mean a trial's settling is read from
SETTLE_BAND = 0.15  # every later moving mean within this share of the trial's final level
MIN_SIZES = 3  # the section appears for a sweep with at least this many millipede sizes
DEFINITIONS = {
    "level": "a trial's final level: its mean velocity over the report's final window (W "
             "periods)",
    "settled": f"the first period q from which every moving mean over {SETTLE_PERIODS} periods "
               f"(q..q+{SETTLE_PERIODS - 1} and all later ones) lies within "
               f"{SETTLE_BAND:.0%} of the trial's level, with q at most n - 2W (the velocity held "
               "for at least two final windows); no landscape exists for 3^M controllers, so "
               "settling is read from the trial's own velocity; settling time = q x period",
    "changes": "modules that change action from one period to the next, per period, averaged "
               "over the final window (late in the trial: how much the learners still move)",
    "ratio": "a learning strategy's mean level over the random strategy's, the same size and "
             "physics (95% CI: bootstrap of the learning trials' mean, over random's mean)",
    "trend": "least-squares line of each per-size figure against the module count, its slope "
             "with the 95% CI of the fit (scipy.stats.linregress, t distribution); the paper's "
             "claim is that convergence slows as robots grow",
}  # fmt: skip


def size_of(robot: str) -> int | None:
    """N of millipede-N (its modules: 5 N), None for another robot."""
    m = SIZE_RE.fullmatch(robot)
    return int(m.group(1)) if m else None


def settle_period(v: np.ndarray, level: float, window: int) -> int | None:
    """The first q of DEFINITIONS["settled"] in one trial's velocity v, None if it never settles."""
    n = SETTLE_PERIODS
    if not math.isfinite(level) or level <= 0 or v.size < n:
        return None
    moving = np.convolve(v, np.ones(n) / n, mode="valid")  # moving[q]: mean of v[q:q+n]
    outside = np.abs(moving - level) > SETTLE_BAND * level
    if outside[-1]:
        return None
    bad = np.flatnonzero(outside)
    q = 0 if bad.size == 0 else int(bad[-1]) + 1
    return q if q <= v.size - 2 * window else None


def action_changes(action: np.ndarray, window: np.ndarray) -> np.ndarray:
    """(trials,) modules changing action per period, mean over the periods of `window`."""
    changed = (action[:, 1:] != action[:, :-1]).sum(-1)  # (trials, periods - 1)
    late = window[1:]
    return changed[:, late].mean(-1) if late.any() else np.full(action.shape[0], np.nan)


def strategy_rows(g, window: np.ndarray) -> dict[str, dict]:
    """One millipede group's figures per strategy (DEFINITIONS); window: (periods,) bool."""
    v = np.asarray(g.run.reward, float) / g.period_s
    changes = action_changes(np.asarray(g.run.action), window)
    w = int(window.sum())
    out = {}
    for strategy in sorted({t["strategy"] for t in g.run.trials}):
        rows = [i for i, t in enumerate(g.run.trials) if t["strategy"] == strategy
                and not t.get("faults") and not t.get("carry_from")]  # fmt: skip
        level = np.nanmean(v[rows][:, window], axis=1)
        times = []
        for i, lv in zip(rows, level, strict=True):
            q = settle_period(v[i], float(lv), w)
            times.append(None if q is None else q * g.period_s)
        done = [t for t in times if t is not None]
        out[strategy] = {"trials": len(rows), "level": level,
                         "mean_level": float(np.nanmean(level)), "settled": len(done),
                         "settled_ci": list(wilson_ci(len(done), len(rows))),
                         "settle_median_s": float(np.median(done)) if done else float("nan"),
                         "settle_median_ci": list(median_ci(done)),
                         "changes": float(np.nanmean(changes[rows])),
                         "changes_ci": list(mean_ci(changes[rows])),
                         "trace": np.nanmean(v[rows], axis=0)}  # fmt: skip
    return out


def ratio_ci(learned: np.ndarray, random_mean: float) -> tuple[float, float, float]:
    """(ratio, lo, hi): mean learned level over random's mean level, bootstrap CI of the first."""
    if not math.isfinite(random_mean) or random_mean <= 0:
        return float("nan"), float("nan"), float("nan")
    lo, hi = mean_ci(learned)
    return float(np.nanmean(learned)) / random_mean, lo / random_mean, hi / random_mean


def trend(x, y) -> dict:
    """Slope of y against x (least squares) with its 95% CI; NaN with fewer than 3 finite points."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0:
        return {"n": int(ok.sum()), "slope": float("nan"), "ci": [float("nan")] * 2,
                "intercept": float("nan")}  # fmt: skip
    fit = stats.linregress(x[ok], y[ok])
    half = stats.t.ppf(0.975, ok.sum() - 2) * fit.stderr
    return {"n": int(ok.sum()), "slope": float(fit.slope), "intercept": float(fit.intercept),
            "ci": [float(fit.slope - half), float(fit.slope + half)]}  # fmt: skip
