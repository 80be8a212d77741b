"""The paper's claims, one row each: its number, ours, the test and a verdict under each preset.

Each claim names the rows of the comparison (``comparison.Comparison``, by their "claim" key)
that test it, or says why this package does not (NOT_MEASURED). The checks the comparison did
not have before the claims table (the 4-active quadrupedal's convergence, fallbacks and optima,
Table 1's two strategies alike, the gaits of the two strategies, a trend with size) are made
here (MEASURES) and join the comparison's rows. A claim's verdict under a preset combines its
rows: differs if one differs, then differs (qualitative), not comparable, inconclusive, and
agrees only where every row agrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report import comparison as cmp
from mjx_atron.analysis.report.comparison import Comparison, make_row
from mjx_atron.analysis.report.document import (
    AGREES,
    DIFFERS,
    DIFFERS_QUALITATIVE,
    INCONCLUSIVE,
    NOT_COMPARABLE,
    NOT_MEASURED,
)
from mjx_atron.analysis.report.groups import HOLD_PERIODS, LEARNING, MAX_BLIP, transition_table
from mjx_atron.analysis.report.numbers import fmt_p
from mjx_atron.study.ground_truth import TOLERANCE

SIGNIFICANT = 0.05
PERMUTATIONS = 2000  # label shuffles of the test that two strategies end on the same controllers
# a claim's rows combine to the first of these statuses that one of them has
VERDICT_ORDER = (DIFFERS, DIFFERS_QUALITATIVE, NOT_COMPARABLE, INCONCLUSIVE, AGREES)

QUAD4_CONVERGED = "quad4_converged"
QUAD4_FALLBACKS = "quad4_fallbacks"
QUAD4_OPTIMA = "quad4_optima"
TABLE1_ALIKE = "table1_alike"
SAME_GAITS = "same_gaits"
GAIT_TYPES = "gait_types"
HAND_DESIGNED = "hand_designed"
SIZE_TREND = "size_trend"
SCALING = "scaling"
PHYSICAL = "physical"


@dataclass(frozen=True)
class Claim:
    key: str  # the comparison rows' "claim"
    text: str  # the claim, in short
    where: str  # where the paper makes it
    paper: str  # the paper's number
    test: str  # how the rows test it
    why_not: str = ""  # where this package does not test it: why


CLAIMS = (
    Claim(QUAD4_CONVERGED, "4-active quadrupedal: every trial converges", "Sec. 3.2",
          "20 of 20", "Fisher exact of the converged count against 20/20"),
    Claim(cmp.QUAD4_FASTER, "4-active quadrupedal: accelerated learning converges faster than "
          "normal", "Sec. 3.2, Fig. 3", "1146 s against 1898 s, P = 0.0023",
          "one-sample t of each strategy's times against the paper's; Welch t of the two"),
    Claim(QUAD4_FALLBACKS, "4-active quadrupedal: short fallbacks to nonoptimal controllers in a "
          "few trials", "Sec. 3.2, Fig. 2c", "4 of 20 trials",
          f"Fisher exact of the converged trials that left the set for more than {MAX_BLIP} "
          "periods after their first held entry, against 4/20"),
    Claim(QUAD4_OPTIMA, "4-active quadrupedal: four optima, on the robot's symmetry axes",
          "Sec. 3.2, Fig. 2b", "4", f"the landscape's optimal set (within {TOLERANCE:.0%} of the "
          "best) counted (qualitative)"),
    Claim(cmp.QUAD4_VELOCITY, "4-active quadrupedal: accelerated learning reaches a higher "
          "velocity", "Sec. 3.2, Fig. 3", "yes",
          "one-sided Welch t of the window velocities"),
    Claim(cmp.TABLE1, "a typical trial makes 4-5 transitions, about 90% of them by one module "
          "(a localized search)", "Sec. 3.2, Table 1", "4.4 (1.17) / 4.0 (0.94); 1-step 87% / "
          "90%", "Welch t from the paper's mean and sd; binomial test of each step size's share"),
    Claim(TABLE1_ALIKE, "no significant difference in the type of controller transitions "
          "between normal and accelerated", "Table 1", "no difference",
          "Fisher exact of 1-step against larger transitions, normal against accelerated"),
    Claim(cmp.BEATS_RANDOM, "both learning strategies beat random on every robot",
          "Sec. 3.2, Fig. 4", "yes, significantly",
          "one-sided Welch t of each strategy's window velocities against random's, per robot"),
    Claim(SAME_GAITS, "each robot always tends to learn the same, symmetrically equivalent "
          "gaits", "Sec. 3.2", "yes", "-",
          why_not="it needs each robot's symmetry group (mirror and rotated controllers counted "
          "as one gait), which this package does not derive; the controllers each robot's trials "
          "ended on are in section 3's figures"),
    Claim(GAIT_TYPES, "normal and accelerated learning find the same types of gaits",
          "Sec. 3.2", "no difference",
          f"permutation test ({PERMUTATIONS} shuffles) of the final controllers of each robot's "
          "two strategies, Bonferroni over robots; controllers, not gait types (mirror and "
          "rotated twins count apart), so a difference is inconclusive"),
    Claim(HAND_DESIGNED, "the learned controllers are in most cases those one would design by "
          "hand", "Sec. 3.2", "in most cases", "-",
          why_not="the paper names no hand-designed gaits, and this package has none to compare "
          "with"),
    Claim(cmp.SNAKE_GAIT, "the snake has no good controller with these actions", "Sec. 3.2",
          "no good gait", "its best landscape velocity against the other robots' (qualitative)"),
    Claim(cmp.NONSNAKE_CONVERGED, "the six other robots converge within 60 minutes to "
          "best-known gaits", "Sec. 3.2", "115 of 120 (96%)",
          "Fisher exact of the converged count (first entry into the optimal set held "
          f"{HOLD_PERIODS} periods) against 115/120"),
    Claim(cmp.NONSNAKE_TIME, "their mean convergence time is under 15 minutes", "Sec. 3.2",
          "< 900 s", "mean and 95% CI of the converged trials' times against the bound"),
    Claim(SIZE_TREND, "no trend that smaller or larger robots are faster", "Sec. 3.2",
          "no trend", "Spearman rank correlation of each robot's module count and its learning "
          "trials' mean window velocity, the two-wheeler (the exception named) left out"),
    Claim(cmp.WHEELED_FASTER, "wheeled locomotion is faster than legged", "Sec. 3.2", "yes",
          "one-sided Welch t of the two-wheeler's learned velocity against the fastest legged "
          "robot's"),
    Claim(cmp.QUAD8_TIME, "the 8-active quadrupedal converges in 12 minutes on average in "
          "simulation", "Sec. 4.2", "720 s",
          "one-sample t of the converged trials' times (both strategies) against 720 s"),
    Claim(SCALING, "the strategy scales up to a 60-module robot, with learning divergence "
          "increasingly significant", "Sec. 5", "60 modules (no results shown)", "-",
          why_not="the sweep has no robot over 12 modules and the paper shows no numbers to "
          "compare; a sweep of millipede-N robots (up to 60 modules) would measure it"),
    Claim(PHYSICAL, "physical ATRON robots converge as the simulated ones do", "Sec. 4, "
          "Table 2", "two-wheeler 3 of 5 in the first minute; quadrupedal 5 of 5, < 15 min",
          "-", why_not="this package simulates; it has no physical robots"),
)  # fmt: skip


# -- the checks the comparison did not make -------------------------------------------------------


def _quad4_rows(c: Comparison, physics: str):
    """(group, its main learning rows) of the 4-active quadrupedal, or (None, why not)."""
    g = c.quad4_group(physics)
    if g is None:
        return None, c.lacks_quad4(physics)
    if g.land is None:
        return None, "no landscape"
    rows = [r for s in LEARNING for r in c.main_rows(g, s)]
    return (g, rows) if rows else (None, "no learning trials")


def quad4_converged(c: Comparison, physics: str, by_robot: dict) -> None:
    """How many of the 4-active quadrupedal's learning trials converged (paper: all 20)."""
    ref = c.paper["quad4_converged"]
    label = "4-active quadrupedal: trials converged (both strategies)"
    paper = f"{ref['value']}/{ref['of']}"
    g, rows = _quad4_rows(c, physics)
    if g is None:
        c.rows.append(make_row(label, physics, paper, "-", "-", "-", NOT_COMPARABLE, rows))
        return
    k, n = c.conv(g, rows).size, len(rows)
    p = float(stats.fisher_exact([[k, n - k], [ref["value"], ref["of"] - ref["value"]]])[1])
    c.rows.append(make_row(
        label, physics, paper,
        f"{k}/{n} (first entry held {HOLD_PERIODS} periods; {c.at_end(g, rows)} in the set at "
        "the end)",
        f"{100 * (k / n - ref['value'] / ref['of']):+.0f} points",
        f"Fisher exact vs {paper}: P = {fmt_p(p)}",
        c.limit(AGREES if p >= SIGNIFICANT else DIFFERS), c.length_note,
    ))  # fmt: skip


def quad4_fallbacks(c: Comparison, physics: str, by_robot: dict) -> None:
    """How many converged 4-active quadrupedal trials fell back out of the set (paper: 4 of 20)."""
    ref = c.paper["quad4_fallbacks"]
    label = "4-active quadrupedal: converged trials with fallbacks"
    paper = f"{ref['value']} of {ref['of']}"
    g, rows = _quad4_rows(c, physics)
    conv = [r for r in rows if g.trials[r]["converged"]] if g is not None else []
    if not conv:
        why = rows if g is None else "no converged trials"
        c.rows.append(make_row(label, physics, paper, "-", "-", "-", NOT_COMPARABLE, why))
        return
    f = sum(1 for r in conv if g.trials[r]["fallbacks"])
    total = sum(g.trials[r]["fallbacks"] for r in conv)
    p = float(stats.fisher_exact([[f, len(conv) - f], [ref["value"], ref["of"] - ref["value"]]])[1])
    note = (f"a fallback: out of the optimal set for more than {MAX_BLIP} periods after the first "
            f"entry held {HOLD_PERIODS} periods")  # fmt: skip
    c.rows.append(make_row(
        label, physics, paper, f"{f} of {len(conv)} ({total} fallback{'' if total == 1 else 's'} "
        "in all)",
        f"{100 * (f / len(conv) - ref['value'] / ref['of']):+.0f} points",
        f"Fisher exact vs {paper}: P = {fmt_p(p)}",
        c.limit(AGREES if p >= SIGNIFICANT else DIFFERS),
        "; ".join(x for x in (note, c.length_note) if x),
    ))  # fmt: skip


def quad4_optima(c: Comparison, physics: str, by_robot: dict) -> None:
    """The 4-active quadrupedal's optimal set against the paper's four optima (qualitative)."""
    ref = c.paper["quad4_optima"]["value"]
    label = "4-active quadrupedal: optimal controllers (qualitative)"
    g = c.quad4_group(physics)
    if g is None or g.land is None:
        why = c.lacks_quad4(physics) if g is None else "no landscape"
        c.rows.append(make_row(label, physics, f"{ref}", "-", "-", "-", NOT_COMPARABLE, why))
        return
    opt = g.land.optimal_letters
    c.rows.append(make_row(
        label, physics, f"{ref} (one per symmetry axis)",
        f"{len(opt)}: " + ", ".join(opt[:8]) + (" ..." if len(opt) > 8 else ""),
        f"{len(opt) - ref:+d}", f"the optimal set (within {TOLERANCE:.0%} of the best) counted",
        AGREES if len(opt) == ref else DIFFERS_QUALITATIVE, "qualitative: no test",
    ))  # fmt: skip


def table1_alike(c: Comparison, physics: str, by_robot: dict) -> None:
    """Table 1's 'no significant difference in the type of controller transitions': the share of
    1-step transitions of normal against accelerated (Fisher exact).
    """
    label = "Table 1: normal and accelerated make the same sizes of transitions"
    g = c.quad4_group(physics)
    tr = {s: transition_table(g, c.main_rows(g, s)) for s in LEARNING} if g is not None else {}
    if g is None or any(t is None or t["n_transitions"] == 0 for t in tr.values()):
        why = c.lacks_quad4(physics) if g is None else "no transitions of one strategy"
        c.rows.append(make_row(label, physics, "no difference", "-", "-", "-", NOT_COMPARABLE, why))
        return
    one = {s: tr[s]["size_counts"].get(1, 0) for s in LEARNING}
    n = {s: tr[s]["n_transitions"] for s in LEARNING}
    p = float(stats.fisher_exact([[one[s], n[s] - one[s]] for s in LEARNING])[1])
    c.rows.append(make_row(
        label, physics, "no significant difference",
        ", ".join(f"{s} {one[s]}/{n[s]} 1-step" for s in LEARNING),
        f"{100 * (one['accelerated'] / n['accelerated'] - one['normal'] / n['normal']):+.0f} "
        "points (accelerated - normal)",
        f"Fisher exact, 1-step against larger: P = {fmt_p(p)}",
        c.limit(AGREES if p >= SIGNIFICANT else DIFFERS), c.length_note,
    ))  # fmt: skip


def gait_types(c: Comparison, physics: str, by_robot: dict) -> None:
    """Each of the seven robots: do its normal and accelerated trials end on the same
    controllers? (a permutation test per robot, Bonferroni over robots)
    """
    label = "normal and accelerated end on the same controllers (seven robots)"
    results = []
    for robot in c.paper["seven_robots"]["value"]:
        g = by_robot.get(robot)
        if g is None:
            continue
        ends = {s: [g.trials[r]["final_controller"] for r in c.main_rows(g, s)
                    if g.trials[r]["final_controller"]] for s in LEARNING}  # fmt: skip
        if min(len(v) for v in ends.values()) >= 2:
            results.append((robot, an.label_permutation_p(*ends.values(), n=PERMUTATIONS)))
    if not results:
        seven = c.paper["seven_robots"]["value"]
        why = (c.lacks(physics, seven, "the seven robots") if not set(seven) & set(by_robot)
               else "fewer than 2 learning trials of each strategy")  # fmt: skip
        c.rows.append(make_row(label, physics, "no difference", "-", "-", "-", NOT_COMPARABLE, why))
        return
    level = SIGNIFICANT / len(results)
    differ = [(r, p) for r, p in results if p < level]
    c.rows.append(make_row(
        label, physics, "no difference in the types of gaits",
        f"{len(results)} robots; differ at {SIGNIFICANT:g} / {len(results)}: "
        + (", ".join(f"{r} (P = {fmt_p(p)})" for r, p in differ) or "none")
        + f"; smallest P {fmt_p(min(p for _, p in results))}",
        f"{len(differ)} of {len(results)} robots",
        f"permutation test of the final controllers ({PERMUTATIONS} shuffles), Bonferroni",
        c.limit(INCONCLUSIVE if differ else AGREES),
        "; ".join(x for x in ("controllers, not gait types: mirror and rotated twins count "
                              "apart (no symmetry groups here)", c.length_note) if x),
    ))  # fmt: skip


def size_trend(c: Comparison, physics: str, by_robot: dict) -> None:
    """No trend of learned velocity with the number of modules, the two-wheeler left out."""
    label = "no trend of learned velocity with the number of modules (Spearman)"
    robots = [r for r in c.paper["seven_robots"]["value"] if r != "two-wheeler" and r in by_robot]
    v = {r: c.learned_velocity(by_robot[r]) for r in robots}
    robots = [r for r in robots if v[r].size]
    if len(robots) < 3:
        why = c.lacks(physics, c.paper["seven_robots"]["value"], "three or more of the robots")
        c.rows.append(make_row(label, physics, "no trend", "-", "-", "-", NOT_COMPARABLE, why))
        return
    size = [by_robot[r].morph.n_modules for r in robots]
    mean = [float(v[r].mean()) for r in robots]
    rho, p = stats.spearmanr(size, mean)
    if not np.isfinite(p):
        c.rows.append(make_row(label, physics, "no trend", "-", "-", "-", NOT_COMPARABLE,
                           "the robots' sizes or velocities do not vary"))  # fmt: skip
        return
    c.rows.append(make_row(
        label, physics, "no trend",
        f"rho {rho:+.2f} over {len(robots)} robots ("
        + ", ".join(f"{r} {s}: {m:.4f} m/s" for r, s, m in zip(robots, size, mean, strict=True))
        + ")",
        f"rho {rho:+.2f}", f"Spearman rank correlation: P = {fmt_p(float(p))}",
        c.limit(AGREES if p >= SIGNIFICANT else DIFFERS),
        "; ".join(x for x in (f"{len(robots)} robots: a weak test", c.length_note) if x),
    ))  # fmt: skip


MEASURES = (
    (QUAD4_CONVERGED, quad4_converged),
    (QUAD4_FALLBACKS, quad4_fallbacks),
    (QUAD4_OPTIMA, quad4_optima),
    (TABLE1_ALIKE, table1_alike),
    (GAIT_TYPES, gait_types),
    (SIZE_TREND, size_trend),
)


# -- the table ------------------------------------------------------------------------------------


def verdict(statuses: list[str]) -> str:
    """One claim's verdict from its rows' statuses (VERDICT_ORDER); '-' with no rows."""
    return next((s for s in VERDICT_ORDER if s in statuses), "-")


def _ours(rows: list[dict]) -> str:
    """One row's number, or how many of several agree and what the others found."""
    if not rows:
        return "-"
    if len(rows) == 1:
        return rows[0]["ours"]
    others = [r for r in rows if r["status"] != AGREES]
    text = f"{len(rows) - len(others)} of {len(rows)} checks agree"
    if others:
        text += ("; " + "; ".join(f"{r['result']}: {r['ours']} ({r['status']})" for r in others))
    return text


def claims_table(rows: list[dict], presets: list[str]) -> list[dict]:
    """One entry per claim: its words, where, the paper's number, the test, and per preset our
    number and the verdict (NOT_MEASURED, with the reason, where this package does not test it).
    """
    out = []
    for claim in CLAIMS:
        entry = {"claim": claim.key, "text": claim.text, "where": claim.where,
                 "paper": claim.paper, "test": claim.test, "why_not": claim.why_not,
                 "physics": {}}  # fmt: skip
        for physics in presets:
            mine = [r for r in rows if r.get("claim") == claim.key and r["physics"] == physics]
            if claim.why_not:
                entry["physics"][physics] = {"ours": "-", "verdict": NOT_MEASURED}
            else:
                entry["physics"][physics] = {"ours": _ours(mine),
                                             "verdict": verdict([r["status"] for r in mine])}
        out.append(entry)
    return out
