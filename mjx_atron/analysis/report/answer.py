"""The report's answer in a few sentences: per group, learning against random and where the
learners ended on the ground truth (the top of the report, summary.json, and `report`'s last lines).
"""

from __future__ import annotations

import numpy as np

from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING, Group
from mjx_atron.analysis.report.numbers import fmt_p
from mjx_atron.analysis.stats import welch_greater

SIGNIFICANT = 0.05  # one-sided P below which learning is said to beat random


def answer_lines(groups: list[Group]) -> list[str]:
    """Up to two sentences a group: its learning trials' window velocity against its random
    trials' (one-sided Welch), and its landscape's best controller with how many learning trials
    ended in the optimal set (converged at the end) and how many converged by the paper's rule.
    Groups with neither say nothing; a group not yet complete says so after its name.
    """
    lines = []
    for g in groups:
        name = g.label + (f" [{g.unfinished}]" if g.unfinished else "")
        a, b = g.window
        learned = [t for t in g.trials if t["strategy"] in LEARNING]
        rnd = [t for t in g.trials if t["strategy"] == "random"]
        vl = np.array([t["velocity"] for t in learned], float)
        vr = np.array([t["velocity"] for t in rnd], float)
        vl, vr = vl[np.isfinite(vl)], vr[np.isfinite(vr)]
        if vl.size and vr.size:
            text = (
                f"{name}: its {vl.size} learning trials moved at {vl.mean():.4f} m/s over "
                f"minutes {a:.1f}-{b:.1f}, its {vr.size} random ones at {vr.mean():.4f} m/s"
            )
            if vl.size >= 2 and vr.size >= 2:
                p = welch_greater(vl, vr)
                verdict = ("learning beats random" if p < SIGNIFICANT
                           else "not yet told apart from random")  # fmt: skip
                text += f" (one-sided Welch P = {fmt_p(p)}): {verdict}."
            else:
                text += " (too few trials for a test)."
            lines.append(text)
        if g.land is not None and learned:
            best, v_best = g.land.best
            ended = sum(bool(t["final_in_optimal"]) for t in learned)
            opt = ", ".join(g.land.optimal_letters)
            lines.append(
                f"{name}: its best fixed controller is {best} at {v_best:.4f} m/s; {ended} of "
                f"{len(learned)} learning trials ended in the optimal set ({opt}), "
                f"{sum(bool(t['converged']) for t in learned)} converged to it by the paper's "
                f"rule (a first entry held {HOLD_PERIODS} periods)."
            )
    return lines
