"""Carried trials (a self-reconfiguration) against robot B learning from scratch: adaptation."""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis.report.fault_recovery import (
    RECOVERY_PERIODS,
    RECOVERY_SHARE,
    ci_summary,
    recovery_period,
    time_summary,
)

EARLY_PERIODS = 60  # the first periods after the switch (7 min at 7 s) compared pair by pair
DEFINITIONS = {
    "pairing": "trial i of a carried cell (robot B continuing the learners of robot A's trial i "
               "after the switch, re-placed at rest) against trial i of B's cell with the same "
               "physics, strategy, ALPHA, EPSILON, initial Q and learner options learning from "
               "scratch (the same random stream)",
    "level": "B's learned level: the mean velocity of the scratch trials in the report's final "
             "window",
    "adaptation": f"the first period q whose moving mean over q..q+{RECOVERY_PERIODS - 1} reaches "
                  f"{RECOVERY_SHARE:g} x the level; adaptation time = q x period, counted from "
                  "the switch for a carried trial and from the start for a scratch one; no such "
                  "q by the trial's end: not adapted",
    "early": f"per pair, the carried trial's mean velocity over the first {EARLY_PERIODS} "
             "periods after the switch minus its scratch pair's over its first "
             f"{EARLY_PERIODS}; mean over pairs with its bootstrap 95% CI",
    "convergence": "the paper's rule (the report's convergence columns) on B's best-known set, "
                   "where B has a landscape: the time from the switch (carried) or the start",
}  # fmt: skip


def _key(t: dict) -> tuple:
    q = t.get("q_init")
    return (t["strategy"], round(float(t["alpha"]), 9), round(float(t["epsilon"]), 9),
            tuple(q) if q else None, t.get("initial_phase", ""), t.get("reward_unit", ""),
            int(t["index"]))  # fmt: skip


def pairs(carried: list[dict], scratch: list[dict]) -> dict[tuple, list[tuple[int, int]]]:
    """(carry_from, strategy) -> [(carried trial row, its scratch pair's row)]: pairs found."""
    free = {_key(t): i for i, t in enumerate(scratch)
            if not t.get("faults") and not t.get("carry_from")}  # fmt: skip
    out: dict[tuple, list[tuple[int, int]]] = {}
    for i, t in enumerate(carried):
        if t.get("carry_from") and _key(t) in free:
            out.setdefault((t["carry_from"], t["strategy"]), []).append((i, free[_key(t)]))
    return out


def _convergence(trials: list[dict], rows: list[int]) -> dict:
    picked = [trials[r] for r in rows]
    times = [t["convergence_time_s"] if t["converged"] else None for t in picked]
    return time_summary(times, "reached")


def adaptation_rows(carried, scratch, window: np.ndarray) -> list[dict]:
    """One row per (carry_from, strategy) of a carried group against B's scratch group (each a
    report Group): early velocity, adaptation and convergence (DEFINITIONS). window: (periods,)
    bool, the scratch trials' final window.
    """
    v_c = np.asarray(carried.run.reward, float) / carried.period_s
    v_s = np.asarray(scratch.run.reward, float) / scratch.period_s
    out = []
    for (carry_from, strategy), rows in sorted(pairs(carried.run.trials,
                                                     scratch.run.trials).items()):
        c, s = v_c[[a for a, _ in rows]], v_s[[b for _, b in rows]]
        level = float(np.nanmean(s[:, window]))
        early = min(EARLY_PERIODS, c.shape[1], s.shape[1])
        times = {"carried": [], "scratch": []}
        for i in range(len(rows)):
            for name, trace in (("carried", c[i]), ("scratch", s[i])):
                q = recovery_period(trace, level, 0)
                times[name].append(None if q is None else q * carried.period_s)
        row = {"carry_from": carry_from, "strategy": strategy, "pairs": len(rows),
               "level": level,
               "early": {"carried": ci_summary(c[:, :early].mean(1)),
                         "scratch": ci_summary(s[:, :early].mean(1)),
                         "difference": ci_summary(c[:, :early].mean(1) - s[:, :early].mean(1))},
               "adaptation": {k: time_summary(t, "reached") for k, t in times.items()},
               "trace_carried": c.mean(0), "trace_scratch": s.mean(0)}  # fmt: skip
        if carried.land is not None and scratch.land is not None and strategy != "random":
            row["convergence"] = {"carried": _convergence(carried.trials, [a for a, _ in rows]),
                                  "scratch": _convergence(scratch.trials, [b for _, b in rows])}
        out.append(row)
    return out
