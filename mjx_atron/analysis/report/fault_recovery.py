"""Faults against the same trials without them: velocity before, during, after; recovery time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjx_atron.analysis.report.numbers import mean_ci, median_ci, wilson_ci
from mjx_atron.core.faults import parse_fault

RECOVERY_PERIODS = 10  # N: the moving mean a recovery is read from, in periods
RECOVERY_SHARE = 0.95  # the moving mean must reach this share of the pre-fault velocity
PHASE_PERIODS = 60  # at most this many periods before the window and after it (7 min at 7 s)
PHASES = ("before", "during", "after")
DEFINITIONS = {
    "pairing": "trial i of a fault cell against trial i of the cell with the same robot, physics, "
               "strategy, ALPHA, EPSILON, initial Q and reward path and no faults (the same "
               "random stream until the fault starts)",
    "window": "periods p0 <= p < p1: p0 the first period starting at or after the first fault's "
              "START, p1 the first starting at or after the last fault's START + DURATION "
              "(reset: an instant, p1 = p0), times from the first learning period",
    "phases": f"before: the {PHASE_PERIODS} periods before p0 (fewer where the trial starts "
              f"later); during: the window; after: the {PHASE_PERIODS} periods from p1 (fewer "
              "at the trial's end); velocity = reward / period, m/s",
    "difference": "per pair, the fault trial's mean velocity in a phase minus its paired "
                  "trial's, then the mean over pairs with its bootstrap 95% CI",
    "recovery": f"the first period q >= p1 whose moving mean over q..q+{RECOVERY_PERIODS - 1} "
                f"reaches {RECOVERY_SHARE:g} x the trial's own mean velocity in the before "
                "phase; recovery time = (q - p1) x period, in s; no such q by the trial's end: "
                "not recovered (a trial that stood still before the fault recovers at once). "
                "The same rule on the paired fault-free trial gives the rule's floor (how soon "
                "an undisturbed trial 'recovers')",
}  # fmt: skip


@dataclass
class Window:
    """A fault schedule's window in periods: [p0, p1)."""

    text: str
    p0: int
    p1: int


def fault_window(faults, period_s: float) -> Window:
    """The periods [p0, p1) that a schedule's faults cover (DEFINITIONS["window"])."""
    parsed = [parse_fault(f) for f in faults]
    start = min(f.start_s for f in parsed)
    end = max(f.start_s + f.duration_s for f in parsed)
    p0 = math.ceil(start / period_s - 1e-9)
    p1 = max(p0, math.ceil(end / period_s - 1e-9))
    return Window(" ".join(faults), p0, p1)


def _key(t: dict) -> tuple:
    q = t.get("q_init")
    return (t["strategy"], round(float(t["alpha"]), 9), round(float(t["epsilon"]), 9),
            tuple(q) if q else None, float(t.get("reward_delay", 0.0) or 0.0),
            float(t.get("reward_noise", 0.0) or 0.0), int(t["index"]))  # fmt: skip


def pairs(trials: list[dict]) -> dict[tuple, list[tuple[int, int]]]:
    """(schedule, strategy) -> [(fault trial row, its fault-free pair's row)], pairs found only."""
    free = {_key(t): i for i, t in enumerate(trials) if not t.get("faults")}
    out: dict[tuple, list[tuple[int, int]]] = {}
    for i, t in enumerate(trials):
        if t.get("faults") and _key(t) in free:
            out.setdefault((tuple(t["faults"]), t["strategy"]), []).append((i, free[_key(t)]))
    return out


def _phase(v: np.ndarray, w: Window, phase: str) -> np.ndarray:
    n = v.shape[-1]
    lo, hi = {"before": (max(0, w.p0 - PHASE_PERIODS), w.p0), "during": (w.p0, w.p1),
              "after": (w.p1, min(n, w.p1 + PHASE_PERIODS))}[phase]  # fmt: skip
    lo, hi = min(lo, n), min(hi, n)
    return v[..., lo:hi].mean(-1) if hi > lo else np.full(v.shape[:-1], np.nan)


def recovery_period(v: np.ndarray, level: float, p1: int) -> int | None:
    """The first q >= p1 whose moving mean over N periods reaches RECOVERY_SHARE x level."""
    n = RECOVERY_PERIODS
    if not math.isfinite(level) or p1 + n > v.size:
        return None
    moving = np.convolve(v[p1:], np.ones(n) / n, mode="valid")
    hit = np.flatnonzero(moving >= RECOVERY_SHARE * level - 1e-12)
    return int(p1 + hit[0]) if hit.size else None


def ci_summary(values) -> dict:
    """n, mean and bootstrap 95% CI of the finite values."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    lo, hi = mean_ci(x)
    return {"n": int(x.size), "mean": float(x.mean()) if x.size else float("nan"),
            "ci_lo": lo, "ci_hi": hi}  # fmt: skip


def time_summary(times: list, done_key: str = "recovered") -> dict:
    """Of per-trial times (None: never): how many have one (under done_key) with the share's
    Wilson CI, and their median with its bootstrap CI.
    """
    done = [t for t in times if t is not None]
    lo, hi = wilson_ci(len(done), len(times))
    mlo, mhi = median_ci(done)
    return {done_key: len(done), "n": len(times), "share_ci": [lo, hi],
            "median_s": float(np.median(done)) if done else float("nan"),
            "median_ci": [mlo, mhi]}  # fmt: skip


def fault_rows(reward: np.ndarray, trials: list[dict], period_s: float) -> list[dict]:
    """One row per (fault schedule, strategy) of a group: its phases against the paired trials
    and its recovery times (DEFINITIONS); reward is the run's (trials, periods) reward.
    """
    v = np.asarray(reward, float) / period_s
    out = []
    for (faults, strategy), rows in sorted(pairs(trials).items()):
        w = fault_window(faults, period_s)
        f = v[[a for a, _ in rows]]
        p = v[[b for _, b in rows]]
        row = {"faults": w.text, "strategy": strategy, "pairs": len(rows), "p0": w.p0, "p1": w.p1,
               "window_s": [w.p0 * period_s, w.p1 * period_s]}  # fmt: skip
        for ph in PHASES:
            vf, vp = _phase(f, w, ph), _phase(p, w, ph)
            row[ph] = {"fault": ci_summary(vf), "paired": ci_summary(vp),
                      "difference": ci_summary(vf - vp)}
        before = _phase(f, w, "before")
        times = {"fault": [], "paired": []}
        for i in range(len(rows)):
            for name, trace in (("fault", f[i]), ("paired", p[i])):
                q = recovery_period(trace, float(before[i]), w.p1)
                times[name].append(None if q is None else (q - w.p1) * period_s)
        row["recovery"] = {k: time_summary(t) for k, t in times.items()}
        row["trace_fault"] = f.mean(0)
        row["trace_paired"] = p.mean(0)
        out.append(row)
    return out
