"""Reward delay and noise cells against the no-delay, no-noise cell; the noise gaits blur at."""

from __future__ import annotations

import math

import numpy as np

from mjx_atron.analysis.report.numbers import mean_ci, median_ci, wilson_ci

Z = 2.0  # told apart: the best two gaits' Q difference is Z sd of its noise or more
DEFINITIONS = {
    "baseline": "the cell of the same robot, physics, strategy, ALPHA, EPSILON and initial Q with "
                "reward delay 0 and noise 0 (no faults)",
    "converged": "the paper's rule (first entry into the landscape's optimal set held 10 "
                 "periods); share with its Wilson 95% CI, median time of the converged trials "
                 "with the bootstrap 95% CI of the median",
    "velocity": "the trials' mean velocity over the summary window, bootstrap 95% CI; "
                "difference: per trial index against the baseline's same index, then the mean",
    "gap": "the landscape's best velocity minus the fastest controller outside its optimal set "
           "(the second-best gait), times the period: metres a period",
    "noise_limit": f"the tracker noise sd at which a module's two Q values for the best two "
                   f"gaits differ by {Z:g} sd of their noise: Q is a moving average with weight "
                   "ALPHA, whose sd is sd_noise x sqrt(ALPHA / (2 - ALPHA)), and a difference of "
                   "two has sqrt(2) times that, so noise_limit = gap / (Z x sqrt(2 ALPHA / "
                   "(2 - ALPHA)))",
    "noise_lost": "measured: the smallest noise level of the sweep (at the baseline's delay) "
                  "whose converged share's Wilson CI lies wholly below the baseline's",
}  # fmt: skip


def noise_limit(gap_m: float, alpha: float) -> float:
    """DEFINITIONS["noise_limit"]: the noise sd (m a period) the best two gaits blur at."""
    return gap_m / (Z * math.sqrt(2 * alpha / (2 - alpha)))


def gait_gap(land, period_s: float) -> float:
    """DEFINITIONS["gap"] in metres a period (NaN without a landscape or a second gait)."""
    if land is None:
        return float("nan")
    rest = np.asarray(land.mean_velocity)[~np.asarray(land.optimal, bool)]
    return float((land.best[1] - rest.max()) * period_s) if rest.size else float("nan")


def _key(t: dict) -> tuple:
    q = t.get("q_init")
    return (t["strategy"], round(float(t["alpha"]), 9), round(float(t["epsilon"]), 9),
            tuple(q) if q else None)  # fmt: skip


def _level(recs: list[dict], base: dict[int, dict] | None) -> dict:
    v = np.array([r["velocity"] for r in recs], float)
    conv = [r for r in recs if r["converged"] is not None]
    done = [r["convergence_time_s"] for r in conv if r["converged"]]
    lo, hi = mean_ci(v)
    slo, shi = wilson_ci(len(done), len(conv))
    mlo, mhi = median_ci(done)
    out = {"n": len(recs), "velocity": float(np.nanmean(v)) if v.size else float("nan"),
           "velocity_ci": [lo, hi], "converged": len(done), "learners": len(conv),
           "converged_ci": [slo, shi],
           "median_time_s": float(np.median(done)) if done else float("nan"),
           "median_time_ci": [mlo, mhi], "difference": float("nan"),
           "difference_ci": [math.nan] * 2}  # fmt: skip
    if base is not None:
        d = np.array([r["velocity"] - base[r["index"]]["velocity"]
                      for r in recs if r["index"] in base], float)  # fmt: skip
        if d.size:
            out["difference"], out["difference_ci"] = float(np.nanmean(d)), list(mean_ci(d))
    return out


def reward_path_rows(g) -> list[dict]:
    """One row per (setting, reward delay, noise) of a group that has reward-path cells, the
    baseline first in each setting; with the setting's gap, noise_limit and noise_lost.
    """
    cells: dict[tuple, dict[tuple, list[dict]]] = {}
    for rec, t in zip(g.trials, g.run.trials, strict=True):
        if t.get("faults"):
            continue
        level = (float(t.get("reward_delay", 0.0) or 0.0), float(t.get("reward_noise", 0.0) or 0.0))
        cells.setdefault(_key(rec), {}).setdefault(level, []).append(rec)
    out = []
    gap = gait_gap(g.land, g.period_s)
    for key, levels in sorted(cells.items(), key=lambda kv: str(kv[0])):
        if set(levels) == {(0.0, 0.0)}:
            continue
        base_recs = levels.get((0.0, 0.0))
        base = {r["index"]: r for r in base_recs} if base_recs else None
        rows = []
        for (delay, noise), recs in sorted(levels.items()):
            rows.append({"strategy": key[0], "alpha": key[1], "epsilon": key[2], "delay_s": delay,
                         "noise_m": noise, **_level(recs, base)})  # fmt: skip
        b = next((r for r in rows if r["delay_s"] == 0 and r["noise_m"] == 0), None)
        lost = None
        if b is not None and b["learners"]:
            for r in rows:
                if r["delay_s"] == 0 and r["noise_m"] > 0 and r["learners"]:
                    if r["converged_ci"][1] < b["converged_ci"][0]:
                        lost = r["noise_m"]
                        break
        for r in rows:
            r["baseline_median_time_s"] = b["median_time_s"] if b is not None else float("nan")
            r |= {"gap_m": gap, "noise_limit_m": noise_limit(gap, key[1]), "noise_lost_m": lost,
                  "baseline": b is not None}  # fmt: skip
        out += rows
    return out
