"""The comparison with the paper: each figure it gives for its simulations beside the sweep's.

The paper's numbers, each with its source, are in ``paper_numbers.json`` beside this file. Each
row of the comparison gets a status (``document.AGREES``, ``DIFFERS``, ...) from a test. Every
convergence number is by the paper's rule (the trial records' ``converged``: the first entry
into the optimal set held HOLD_PERIODS periods, fallbacks allowed), as the paper measured it;
the rows say how many trials were still in the set at the end beside it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report.document import (
    AGREES,
    DIFFERS,
    DIFFERS_QUALITATIVE,
    INCONCLUSIVE,
    NOT_COMPARABLE,
)
from mjx_atron.analysis.report.groups import (
    HOLD_PERIODS,
    LEARNING,
    Group,
    ground_truth_doubt,
    main_cells,
    transition_table,
)
from mjx_atron.analysis.report.numbers import fmt_num, fmt_p, fmt_pct, mean_ci, mean_sd, wilson_ci

PAPER_NUMBERS = Path(__file__).with_name("paper_numbers.json")  # (beside this file)
LEGGED = ("bipedal", "tripedal", "quadrupedal", "crawler", "walker")

# the paper's claims, by the key each row of the comparison carries as "claim" (claims.py says
# each one's words, source and how its rows make one verdict)
QUAD4_FASTER = "quad4_faster"
QUAD4_VELOCITY = "quad4_velocity"
TABLE1 = "table1"
BEATS_RANDOM = "beats_random"
NONSNAKE_CONVERGED = "nonsnake_converged"
NONSNAKE_TIME = "nonsnake_time"
SNAKE_GAIT = "snake_gait"
WHEELED_FASTER = "wheeled_faster"
QUAD8_TIME = "quad8_time"


def snake_gait_status(snake_best: float, others_best: list[float]) -> tuple[str, float, float]:
    """The paper's "the snake has no good gait", as a rule: its best controller is slower than
    every other robot's best and under half their median (a claim without a number: qualitative).
    Returns (status, the others' median best, their slowest best).
    """
    med = float(np.median(others_best))
    slowest = float(min(others_best))
    agrees = snake_best < slowest and snake_best < 0.5 * med
    return (AGREES if agrees else DIFFERS_QUALITATIVE), med, slowest


def load_paper_numbers(path: Path = PAPER_NUMBERS) -> dict:
    return json.loads(Path(path).read_text())["numbers"]


def make_row(result, physics, paper, ours, diff, test, status, note=""):
    return {
        "result": result,
        "physics": physics,
        "paper": paper,
        "ours": ours,
        "difference": diff,
        "test": test,
        "status": status,
        "note": note,
    }


def _greater(a, b) -> tuple[float, str]:
    """One-sided Welch P that a's mean exceeds b's, and the claim's status: agrees when it does
    significantly, differs when b's exceeds a's significantly, else inconclusive.
    """
    p, p_rev = an.welch_greater(a, b), an.welch_greater(b, a)
    return p, AGREES if p < 0.05 else DIFFERS if p_rev < 0.05 else INCONCLUSIVE


def _status_one_sample(x, value) -> tuple[str, str, float]:
    """(status, test text, P) of a one-sample t test of x's mean against value."""
    x = np.asarray(x, float)
    if x.size < 2:
        return NOT_COMPARABLE, "fewer than 2 values", float("nan")
    if np.ptp(x) == 0:
        p = 1.0 if x[0] == value else 0.0
    else:
        p = float(stats.ttest_1samp(x, value).pvalue)
    lo, hi = mean_ci(x)
    return (
        AGREES if p >= 0.05 else DIFFERS,
        f"one-sample t vs {value:g}: P = {fmt_p(p)}; 95% CI {lo:.4g}-{hi:.4g}",
        p,
    )


class Comparison:
    """Builds the rows of the paper comparison from the analysed groups."""

    def __init__(self, groups: list[Group], cells: list[dict], minutes: float, paper: dict,
                 more=()):  # fmt: skip
        """more: (claim, step) pairs run after this class's own for each preset, each
        step(comparison, physics, by_robot) appending rows (claims.MEASURES).
        """
        self.more = tuple(more)
        self.groups = groups
        self.cells = cells
        self.minutes = minutes
        self.paper = paper
        self.rows: list[dict] = []
        self.too_short = minutes < paper["trial_minutes"]["value"]
        self.short_note = (
            f"the sweep's trials last {minutes:g} min; the paper's "
            f"{paper['trial_minutes']['value']} min (our numbers shown for information)"
        )
        # the (robot, physics) groups the sweep plans, and those it has not started yet
        self.planned = {(c["robot"], c["physics"]) for c in cells}
        self.not_run = self.planned - {(g.robot, g.physics) for g in groups}
        running = [g for g in groups if g.run.meta.get("status") != "complete"]
        if running:  # an unfinished sweep: its trials so far are shorter than the paper's
            so_far = min(g.n_periods * g.period_s / 60.0 for g in running)
            self.too_short = True
            self.short_note = (
                f"the sweep is unfinished: {len(running)} group(s) have run {so_far:.3g} of "
                f"{minutes:g} min so far (our numbers shown for information)"
            )

    def not_run_yet(self, physics: str, robots) -> bool:
        return any((r, physics) in self.not_run for r in robots)

    def lacks(self, physics: str, robots: list[str], what: str) -> str:
        """Why a row has no numbers: the sweep lacks `what`, or it has not run it yet."""
        if self.not_run_yet(physics, robots):
            verb = "has" if len(robots) == 1 else "have"
            return f"{what} {verb} not run yet (the sweep is unfinished)"
        return f"the sweep lacks {what}"

    def lacks_quad4(self, physics: str) -> str:
        return self.lacks(physics, ["quadrupedal-4active"], "the 4-active quadrupedal")

    def quad4_group(self, physics: str) -> Group | None:
        """The 4-active quadrupedal's group under `physics`: the paper's Sec. 3.2 and Table 1."""
        return self.group(physics, lambda g: g.robot.startswith("quadrupedal") and g.k == 4)

    def presets(self) -> list[str]:
        return sorted({g.physics for g in self.groups}) or ["-"]

    def main_rows(self, g: Group, strategy: str) -> list[int]:
        cells = [c for c in self.cells if c["group"] == g.name]
        return g.rows(strategy, set(main_cells(cells, strategy)))

    def group(self, physics, pred) -> Group | None:
        hits = [g for g in self.groups if g.physics == physics and pred(g)]
        return hits[0] if hits else None

    def conv(self, g: Group, rows) -> np.ndarray:
        """The convergence times (s) of the trials converged by the paper's rule."""
        return np.array(
            [g.trials[r]["convergence_time_s"] for r in rows if g.trials[r]["converged"]]
        )

    def at_end(self, g: Group, rows) -> int:
        """How many of the trials were in the optimal set at the end (the stricter rule)."""
        return sum(bool(g.trials[r]["converged_at_end"]) for r in rows)

    @property
    def length_note(self) -> str:
        """The note of a row whose trials are shorter than the paper's ('' where they are not)."""
        return self.short_note if self.too_short else ""

    def limit(self, status: str) -> str:
        return NOT_COMPARABLE if self.too_short else status

    def build(self) -> list[dict]:
        """The rows, preset by preset, each with the "claim" it tests."""
        for physics in self.presets():
            by_robot = {g.robot: g for g in self.groups if g.physics == physics}
            own = [
                (QUAD4_FASTER, lambda p, _: self.quad4(p)),
                (QUAD4_VELOCITY, lambda p, _: self.quad4_velocity(p)),
                (TABLE1, lambda p, _: self.table1(p)),
                (BEATS_RANDOM, self.learning_beats_random),
                (NONSNAKE_CONVERGED, self.nonsnake_convergence),  # (and NONSNAKE_TIME: it says)
                (SNAKE_GAIT, self.snake_gait),
                (WHEELED_FASTER, self.wheeled_faster),
                (QUAD8_TIME, self.quadrupedal_convergence),
            ]
            more = [(claim, lambda p, b, step=step: step(self, p, b)) for claim, step in self.more]
            for claim, step in own + more:
                n = len(self.rows)
                step(physics, by_robot)
                for r in self.rows[n:]:
                    r.setdefault("claim", claim)
        return self.rows

    def quad4(self, physics):
        """The 4-active quadrupedal's convergence times, and accelerated's against normal's
        (Sec. 3.2).
        """
        pn = self.paper
        g = self.quad4_group(physics)
        names = {
            "accelerated": "quad4_convergence_accelerated_s",
            "normal": "quad4_convergence_normal_s",
        }
        conv = {}
        for strategy, key in names.items():
            value = pn[key]["value"]
            label = f"4-active quadrupedal, {strategy}: time to converge (s)"
            if g is None or not self.main_rows(g, strategy) or g.land is None:
                why = (
                    self.lacks_quad4(physics)
                    if g is None
                    else (f"no {strategy} trials" if g.land is not None else "no landscape")
                )
                self.rows.append(
                    make_row(label, physics, f"{value}", "-", "-", "-", NOT_COMPARABLE, why)
                )
                continue
            rows = self.main_rows(g, strategy)
            c = self.conv(g, rows)
            conv[strategy] = c
            m, s = mean_sd(c)
            status, test, _ = _status_one_sample(c, value)
            note = self.length_note
            q = {tuple(g.trials[r]["q_init"] or ()) for r in rows}
            if q != {(0.1, 0.0, 0.0)}:
                note = (
                    note + "; " if note else ""
                ) + "initial Q is not [0.1, 0, 0] as in the paper"
            self.rows.append(
                make_row(
                    label,
                    physics,
                    f"{value} (n {pn[key]['n']})",
                    f"{fmt_num(m, 0)} (sd {fmt_num(s, 0)}), {c.size}/{len(rows)} converged "
                    f"(first entry held {HOLD_PERIODS} periods; {self.at_end(g, rows)} in the set "
                    "at the end)",
                    f"{m - value:+.0f} s" if c.size else "-",
                    test,
                    self.limit(status),
                    note,
                )
            )
        p_paper = pn["quad4_convergence_welch_p"]["value"]
        label = "4-active quadrupedal: accelerated converges faster than normal (Welch P)"
        a, b = conv.get("accelerated"), conv.get("normal")
        if a is None or b is None or a.size < 2 or b.size < 2:
            why = (
                self.lacks_quad4(physics)
                if g is None
                else "needs 2+ converged trials of both strategies"
            )
            self.rows.append(
                make_row(label, physics, f"P = {p_paper}", "-", "-", "-", NOT_COMPARABLE, why)
            )
            return
        _, _, p = an.welch(a, b)
        faster = a.mean() < b.mean()
        status = AGREES if (p < 0.05 and faster) else DIFFERS if p < 0.05 else INCONCLUSIVE
        self.rows.append(
            make_row(
                label,
                physics,
                f"P = {p_paper} (accelerated faster)",
                f"P = {fmt_p(p)} (accelerated {'faster' if faster else 'slower'}: "
                f"{a.mean():.0f} vs {b.mean():.0f} s)",
                f"{a.mean() - b.mean():.0f} s",
                "Welch t, two-sided",
                self.limit(status),
                self.length_note,
            )
        )

    def quad4_velocity(self, physics):
        """The paper's 'accelerated learning on average reaches a higher velocity' (Sec. 3.2)."""
        label = "4-active quadrupedal: accelerated reaches a higher velocity than normal"
        g = self.quad4_group(physics)
        v = {}
        if g is not None:
            for s in LEARNING:
                v[s] = np.array([g.trials[r]["velocity"] for r in self.main_rows(g, s)])
        if g is None or min(x.size for x in v.values()) < 2:
            why = self.lacks_quad4(physics) if g is None else "needs 2+ trials of both strategies"
            self.rows.append(make_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, why))
            return
        a, b = v["accelerated"], v["normal"]
        p, status = _greater(a, b)
        w0, w1 = g.window
        self.rows.append(
            make_row(
                label,
                physics,
                "yes",
                f"accelerated {a.mean():.4f} vs normal {b.mean():.4f} m/s over minutes "
                f"{w0:.3g}-{w1:.3g}, P = {fmt_p(p)}",
                f"{a.mean() - b.mean():+.4f} m/s",
                "Welch t, one-sided (accelerated > normal)",
                self.limit(status),
                self.length_note,
            )
        )

    def table1(self, physics):
        """Table 1 of the 4-active quadrupedal: transitions per trial and their 1-4-step shares."""
        pn = self.paper
        g = self.quad4_group(physics)
        for strategy in LEARNING:
            ref = pn[f"table1_transitions_{strategy}"]
            shares = pn[f"table1_share_{strategy}"]
            label = f"Table 1, {strategy}: transitions per trial"
            tr = transition_table(g, self.main_rows(g, strategy)) if g is not None else None
            if tr is None or tr["n_counted"] == 0:
                why = self.lacks_quad4(physics) if g is None else "no converged trials"
                paper_text = f"{ref['mean']} ({ref['sd']}); " + ", ".join(
                    f"{k}-step {fmt_pct(shares[str(k)])}" for k in (1, 2, 3, 4)
                )
                self.rows.append(
                    make_row(
                        f"Table 1, {strategy}: transitions per trial and 1-4-step shares",
                        physics,
                        paper_text,
                        "-",
                        "-",
                        "-",
                        NOT_COMPARABLE,
                        why,
                    )
                )
                continue
            x = np.asarray(tr["per_trial"], float)
            m, s = mean_sd(x)
            if x.size >= 2 and math.isfinite(s) and s > 0:
                p = float(
                    stats.ttest_ind_from_stats(
                        m, s, x.size, ref["mean"], ref["sd"], ref["n"], equal_var=False
                    ).pvalue
                )
                status = AGREES if p >= 0.05 else DIFFERS
                test = f"Welch t from the paper's mean/sd (n {ref['n']}): P = {fmt_p(p)}"
            else:
                status, test, _ = _status_one_sample(x, ref["mean"])
            note = self.length_note
            self.rows.append(
                make_row(
                    label,
                    physics,
                    f"{ref['mean']} ({ref['sd']})",
                    f"{fmt_num(m, 2)} ({fmt_num(s, 2)}), {x.size} trials",
                    fmt_num(m - ref["mean"], 2),
                    test,
                    self.limit(status),
                    note,
                )
            )
            self.rows += [self._table1_share_row(physics, strategy, tr, k, shares[str(k)], note)
                          for k in (1, 2, 3, 4)]  # fmt: skip

    def _table1_share_row(self, physics, strategy: str, tr: dict, k: int, pv: float,
                          note: str) -> dict:  # fmt: skip
        """The share of k-step transitions against the paper's share pv (binomial test)."""
        n = tr["n_transitions"]
        cnt = tr["size_counts"].get(k, 0)
        share = cnt / n if n else float("nan")
        label = f"Table 1, {strategy}: {k}-step share"
        if n == 0:
            return make_row(label, physics, fmt_pct(pv), "-", "-", "-", NOT_COMPARABLE,
                        "no transitions")  # fmt: skip
        p = float(stats.binomtest(cnt, n, pv).pvalue)
        lo, hi = wilson_ci(cnt, n)
        if pv == 0.0 and cnt:  # the paper's share is none: one such transition refutes it
            test = f"paper saw none; {cnt} seen here"
        else:
            test = f"binomial test vs {pv:g}: P = {fmt_p(p)}"
        return make_row(
            label,
            physics,
            fmt_pct(pv),
            f"{fmt_pct(share)} ({cnt}/{n}; Wilson 95% {fmt_pct(lo)}-{fmt_pct(hi)})",
            f"{100 * (share - pv):+.0f} points",
            test,
            self.limit(AGREES if p >= 0.05 else DIFFERS),
            note,
        )

    def learned_velocity(self, g: Group) -> np.ndarray:
        """The window velocities of a group's learning trials, normal then accelerated."""
        rows = [r for s in LEARNING for r in self.main_rows(g, s)]
        return np.array([g.trials[r]["velocity"] for r in rows])

    def learning_beats_random(self, physics, by_robot: dict):
        """Each of the seven robots: its learning trials reach a higher velocity than its random
        ones (Fig. 4); one row for the robots the sweep lacks.
        """
        robots = self.paper["seven_robots"]["value"]
        absent = [r for r in robots if r not in by_robot]
        if absent:
            self.rows.append(
                make_row(
                    f"{', '.join(absent)}: learning beats random",
                    physics,
                    "yes",
                    "-",
                    "-",
                    "-",
                    NOT_COMPARABLE,
                    self.lacks(
                        physics, absent, "this robot" if len(absent) == 1 else "these robots"
                    ),
                )
            )
        for robot in robots:
            g = by_robot.get(robot)
            if g is not None:
                self.rows.append(self._beats_random_row(physics, robot, g))

    def _beats_random_row(self, physics, robot: str, g: Group) -> dict:
        label = f"{robot}: learning beats random (window velocity, one-sided Welch)"
        rnd = self.main_rows(g, "random")
        if not rnd:
            return make_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE,
                            "no random trials")  # fmt: skip
        vr = np.array([g.trials[r]["velocity"] for r in rnd])
        parts, statuses, diffs = [], [], []
        for s in LEARNING:
            rows = self.main_rows(g, s)
            if not rows:
                continue
            vl = np.array([g.trials[r]["velocity"] for r in rows])
            if vl.size < 2 or vr.size < 2:
                statuses.append(NOT_COMPARABLE)
                parts.append(f"{s} {vl.mean():.4f} vs random {vr.mean():.4f} m/s (n < 2)")
                continue
            p, status = _greater(vl, vr)
            statuses.append(status)
            parts.append(f"{s} {vl.mean():.4f} vs random {vr.mean():.4f} m/s, P = {fmt_p(p)}")
            diffs.append(f"{s} {vl.mean() - vr.mean():+.4f}")
        if not statuses:
            return make_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE,
                            "no learning trials")  # fmt: skip
        status = (
            DIFFERS
            if DIFFERS in statuses
            else NOT_COMPARABLE
            if NOT_COMPARABLE in statuses
            else INCONCLUSIVE
            if INCONCLUSIVE in statuses
            else AGREES
        )
        return make_row(
            label,
            physics,
            "yes (both strategies, Fig. 4)",
            "; ".join(parts),
            "; ".join(diffs) + " m/s",
            "Welch t, one-sided (learned > random)",
            self.limit(status),
            self.length_note,
        )

    def nonsnake_convergence(self, physics, by_robot: dict):
        """The six non-snake robots' learning trials: 115 of 120 converged, and their mean
        convergence time is under 15 min (Sec. 3.3).
        """
        others = [r for r in self.paper["seven_robots"]["value"] if r != "snake-4"]
        present = [r for r in others if r in by_robot and by_robot[r].land is not None]
        n_trials, converged, at_end = 0, [], 0
        for r in present:
            g = by_robot[r]
            for s in LEARNING:
                rows = self.main_rows(g, s)
                n_trials += len(rows)
                converged += self.conv(g, rows).tolist()
                at_end += self.at_end(g, rows)
        partial = len(present) < len(others)
        why = ""
        if partial:
            why = f"the sweep has {len(present)} of the {len(others)} non-snake robots"
            if self.not_run_yet(physics, [r for r in others if r not in present]):
                why = (f"{len(present)} of the {len(others)} non-snake robots have run (the sweep "
                       "is unfinished)")  # fmt: skip
        # only the rows that count convergence to the landscapes' optimal sets carry the doubt
        doubt = ground_truth_doubt([by_robot[r] for r in present])
        note = "; ".join(x for x in (why, self.length_note, doubt) if x)
        self.rows.append(self._nonsnake_converged_row(physics, len(converged), n_trials, at_end,
                                                      partial, why, note))  # fmt: skip
        self.rows.append(self._nonsnake_mean_row(physics, converged, partial, why, note)
                         | {"claim": NONSNAKE_TIME})  # fmt: skip

    def _nonsnake_converged_row(self, physics, k: int, n: int, at_end: int, partial: bool,
                                why: str, note: str) -> dict:  # fmt: skip
        """The k of n trials that converged (the paper's rule) against the paper's 115 of 120
        (Fisher exact); at_end of them were still in the set at the end.
        """
        ref = self.paper["nonsnake_converged"]
        label = "six non-snake robots: trials converged within 60 min"
        if n == 0:
            return make_row(
                label,
                physics,
                f"{ref['value']}/{ref['of']} (96%)",
                "-",
                "-",
                "-",
                NOT_COMPARABLE,
                why or "no learning trials",
            )
        lo, hi = wilson_ci(k, n)
        p = float(stats.fisher_exact([[k, n - k], [ref["value"], ref["of"] - ref["value"]]])[1])
        status = NOT_COMPARABLE if partial else self.limit(AGREES if p >= 0.05 else DIFFERS)
        return make_row(
            label,
            physics,
            f"{ref['value']}/{ref['of']} ({fmt_pct(ref['value'] / ref['of'])})",
            f"{k}/{n} ({fmt_pct(k / n)}; Wilson 95% {fmt_pct(lo)}-{fmt_pct(hi)}); first entry "
            f"held {HOLD_PERIODS} periods; in the set at the end {at_end}/{n}",
            f"{100 * (k / n - ref['value'] / ref['of']):+.0f} points",
            f"Fisher exact vs {ref['value']}/{ref['of']}: P = {fmt_p(p)}",
            status,
            note,
        )

    def _nonsnake_mean_row(self, physics, converged: list[float], partial: bool, why: str,
                           note: str) -> dict:  # fmt: skip
        """The mean convergence time of the converged trials against the paper's 15 min bound."""
        ref = self.paper["nonsnake_mean_convergence_below_s"]["value"]
        label = "six non-snake robots: mean convergence time under 15 min"
        c = np.asarray(converged, float)
        if c.size < 2:
            return make_row(
                label,
                physics,
                f"< {ref} s",
                "-",
                "-",
                "-",
                NOT_COMPARABLE,
                why or "fewer than 2 converged trials",
            )
        m, s = mean_sd(c)
        lo, hi = mean_ci(c)
        st = AGREES if m < ref else DIFFERS if lo > ref else INCONCLUSIVE
        return make_row(
            label,
            physics,
            f"< {ref} s",
            f"{m:.0f} s (sd {fmt_num(s, 0)}; 95% CI {lo:.0f}-{hi:.0f})",
            f"{m - ref:+.0f} s vs the bound",
            "mean vs the bound (CI wholly above: differs)",
            NOT_COMPARABLE if partial else self.limit(st),
            note,
        )

    def snake_gait(self, physics, by_robot: dict):
        """The snake has no good gait (qualitative: its best landscape velocity against the
        other robots').
        """
        label = "snake-4 has no good gait (best landscape velocity, qualitative)"
        best = {r: g.land.best[1] for r, g in by_robot.items() if g.land is not None}
        if "snake-4" not in best or len(best) < 2:
            why = (
                self.lacks(physics, ["snake-4"], "the snake-4")
                if "snake-4" not in best
                else "no other robot"
            )
            self.rows.append(
                make_row(label, physics, "no good gait", "-", "-", "-", NOT_COMPARABLE, why)
            )
            return
        sn = best.pop("snake-4")
        st, med, slowest = snake_gait_status(sn, list(best.values()))
        self.rows.append(
            make_row(
                label,
                physics,
                "no good gait",
                f"best {sn:.4f} m/s; other robots' best: median {med:.4f}, "
                f"slowest {slowest:.4f}",
                f"{sn / med:.0%} of the median",
                "slowest robot and < 50% of the median",
                st,
                "qualitative: no test",
            )
        )

    def wheeled_faster(self, physics, by_robot: dict):
        """The wheeled robot (two-wheeler) is faster than the legged ones: its learned velocity
        against the fastest legged robot's.
        """
        label = "wheeled (two-wheeler) faster than legged robots (learned window velocity)"
        legged = [r for r in LEGGED if r in by_robot]
        g2 = by_robot.get("two-wheeler")
        if g2 is None or not legged:
            why = (
                self.lacks(physics, ["two-wheeler"], "the two-wheeler")
                if g2 is None
                else self.lacks(physics, LEGGED, "the legged robots")
            )
            self.rows.append(make_row(label, physics, "yes", "-", "-", "-", NOT_COMPARABLE, why))
            return
        vw = self.learned_velocity(g2)
        vl = {r: self.learned_velocity(by_robot[r]) for r in legged}
        vl = {r: v for r, v in vl.items() if v.size}
        if vw.size < 2 or not vl or min(v.size for v in vl.values()) < 2:
            self.rows.append(
                make_row(
                    label,
                    physics,
                    "yes",
                    "-",
                    "-",
                    "-",
                    NOT_COMPARABLE,
                    "fewer than 2 learning trials",
                )
            )
            return
        fastest = max(vl, key=lambda r: vl[r].mean())
        p, st = _greater(vw, vl[fastest])
        coverage = (
            f"{len(legged)} of {len(LEGGED)} legged robots in the sweep"
            if len(legged) < len(LEGGED)
            else ""
        )
        self.rows.append(
            make_row(
                label,
                physics,
                "yes",
                f"two-wheeler {vw.mean():.4f} vs fastest legged ({fastest}) "
                f"{vl[fastest].mean():.4f} m/s, P = {fmt_p(p)}",
                f"{vw.mean() - vl[fastest].mean():+.4f} m/s",
                "Welch t, one-sided (two-wheeler > fastest legged)",
                self.limit(st),
                "; ".join(x for x in (coverage, self.length_note) if x),
            )
        )

    def quadrupedal_convergence(self, physics, by_robot: dict):
        """The 8-active quadrupedal converges in 12 min on average in simulation (Sec. 4.2)."""
        ref = self.paper["quadrupedal_sim_convergence_s"]["value"]
        label = "quadrupedal (8 active): mean simulated convergence time (s)"
        g = by_robot.get("quadrupedal")
        rows = [r for s in LEARNING for r in self.main_rows(g, s)] if g is not None else []
        if g is None or g.land is None or not rows:
            why = (
                self.lacks(physics, ["quadrupedal"], "the 8-active quadrupedal")
                if g is None
                else "no learning trials"
            )
            self.rows.append(make_row(label, physics, f"{ref}", "-", "-", "-", NOT_COMPARABLE, why))
            return
        c = self.conv(g, rows)
        m, s = mean_sd(c)
        status, test, _ = _status_one_sample(c, ref)
        self.rows.append(
            make_row(
                label,
                physics,
                f"{ref} (strategy not stated)",
                f"{fmt_num(m, 0)} (sd {fmt_num(s, 0)}), {c.size}/{len(rows)} converged (first "
                f"entry held {HOLD_PERIODS} periods; {self.at_end(g, rows)} in the set at the "
                "end), both strategies",
                f"{m - ref:+.0f} s" if c.size else "-",
                test,
                self.limit(status),
                "; ".join(x for x in (self.length_note, ground_truth_doubt([g])) if x),
            )
        )
