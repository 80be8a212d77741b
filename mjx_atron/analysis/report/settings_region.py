"""The ALPHA x EPSILON settings that serve every robot (the morphology-independent region) and
section 8's written answers, computed from any sweep's per-cell velocity shares and their CIs.

A robot's velocity share in a setting is its trials' window velocity over its landscape's best
velocity (summary.csv's velocity_share, with the bootstrap 95% CI of the mean). For one physics
preset and learning strategy, over the settings every robot ran:

- a robot's best setting is the one of its highest share; a setting is *good* for the robot when
  the best's share is not above the setting's CI (share_ci_hi >= the best's share; the share
  itself where a cell has no CI);
- the morphology-independent region is the settings good for every robot;
- without one, the *common* settings are those good for the most robots (at least two), and the
  robots that disagree are those for which some common setting is not good;
- distances on the grid are in grid steps: the larger of the ALPHA-index and EPSILON-index
  differences to the nearest setting of the region (of the common settings without one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PAPER_SETTING = (0.1, 0.2)  # the paper's ALPHA and EPSILON
MIN_ROBOTS = 2  # robots (with landscapes) a region needs
MIN_SETTINGS = 2  # settings they all ran a region needs
STRATEGIES = ("normal", "accelerated")

Setting = tuple[float, float]


@dataclass
class RobotCells:
    """One robot's cells of one physics preset and learning strategy, by (ALPHA, EPSILON)."""

    robot: str
    physics: str
    strategy: str
    cells: dict  # Setting -> its summary.csv row


def close(x: float, y: float) -> bool:
    return abs(x - y) < 1e-9


def is_paper_setting(s: Setting) -> bool:
    return close(s[0], PAPER_SETTING[0]) and close(s[1], PAPER_SETTING[1])


def _num(row: dict, key: str) -> float:
    v = row.get(key)
    return float(v) if v is not None and math.isfinite(float(v)) else float("nan")


def best_and_good(cells: dict, settings) -> tuple[Setting | None, set]:
    """The setting of the highest velocity share among `settings` (the first of a tie, in their
    order), and the settings within their CI of it (the module's test); (None, set()) where no
    setting has a share.
    """
    finite = [s for s in settings if math.isfinite(_num(cells[s], "velocity_share"))]
    if not finite:
        return None, set()
    best = max(finite, key=lambda s: _num(cells[s], "velocity_share"))
    top = _num(cells[best], "velocity_share")
    good = set()
    for s in finite:
        hi = _num(cells[s], "velocity_share_ci_hi")
        if (hi if math.isfinite(hi) else _num(cells[s], "velocity_share")) >= top:
            good.add(s)
    return best, good


def grid_steps(a: Setting, b: Setting, alphas: list, epsilons: list) -> int:
    """Grid steps between two settings: the larger of their index differences."""
    return max(abs(alphas.index(a[0]) - alphas.index(b[0])),
               abs(epsilons.index(a[1]) - epsilons.index(b[1])))  # fmt: skip


def _centre(settings, alphas, epsilons) -> tuple[float, float]:
    return (float(np.mean([alphas.index(s[0]) for s in settings])),
            float(np.mean([epsilons.index(s[1]) for s in settings])))  # fmt: skip


def _span(values) -> list[float] | None:
    v = [x for x in values if math.isfinite(x)]
    return [min(v), max(v)] if v else None


def strategy_answer(robots: list[RobotCells]) -> dict:
    """One physics preset and strategy: each robot's best and good settings, the region, the
    common settings and who disagrees, the paper's setting against them, and EPSILON = 0; or
    "missing" (what the sweep lacks for an answer).
    """
    shared = set.intersection(*(
        {s for s, row in r.cells.items() if math.isfinite(_num(row, "velocity_share"))}
        for r in robots
    )) if robots else set()  # fmt: skip
    settings = sorted(shared)
    alphas = sorted({s[0] for s in settings})
    epsilons = sorted({s[1] for s in settings})
    names = [r.robot for r in robots]
    ran = set().union(*(r.cells for r in robots))
    out = {"robots": names, "settings": [list(s) for s in settings], "alphas": alphas,
           "epsilons": epsilons, "not_shared": [list(s) for s in sorted(ran - shared)]}  # fmt: skip
    if len(robots) < MIN_ROBOTS or len(settings) < MIN_SETTINGS:
        who = f" ({', '.join(names)})" if names else ""
        return out | {
            "missing": f"{_count(len(robots), 'robot')} with a landscape and an ALPHA x EPSILON "
            f"grid{who}, {_count(len(settings), 'setting')} that all of them ran; the region "
            f"needs at least {MIN_ROBOTS} robots sharing at least {MIN_SETTINGS} settings"
        }
    best, good = {}, {}
    for r in robots:
        best[r.robot], good[r.robot] = best_and_good(r.cells, settings)
    count = {s: sum(s in good[n] for n in names) for s in settings}
    region = [s for s in settings if count[s] == len(names)]
    top = max(count.values())
    common = region or ([s for s in settings if count[s] == top] if top >= 2 else [])
    by_name = {r.robot: r for r in robots}
    disagree = []
    for n in names:
        misses = [s for s in common if s not in good[n]]
        if region or (common and not misses):  # (with no common settings, every robot differs)
            continue
        cells = by_name[n].cells
        disagree.append({
            "robot": n,
            "best": list(best[n]),
            "best_share": _num(cells[best[n]], "velocity_share"),
            "misses": [list(s) for s in misses],
            "share_on_common": _span(_num(cells[s], "velocity_share") for s in common),
            "converged_on_common": _span(_num(cells[s], "converged_fraction") for s in common),
        })  # fmt: skip
    return out | {
        "best": {n: {"setting": list(best[n]), "share": _num(by_name[n].cells[best[n]],
                                                              "velocity_share")}
                 for n in names},
        "good": {n: [list(s) for s in settings if s in good[n]] for n in names},
        "region": [list(s) for s in region],
        "common": [list(s) for s in common],
        "common_robots": top if common else 0,
        "disagree": disagree,
        "paper": _paper(by_name, settings, region, common, alphas, epsilons),
        "epsilon_zero": _epsilon_zero(good, settings, region),
    }  # fmt: skip


def _paper(by_name, settings, region, common, alphas, epsilons) -> dict:
    """The paper's setting: on the grid or not, its distance to the region (to the common settings
    without one), and each robot's share (with CI) and converged fraction there.
    """
    paper = next((s for s in settings if is_paper_setting(s)), None)
    if paper is None:
        return {"on_grid": False}
    target, against = (region, "region") if region else (common, "common")
    out = {"on_grid": True, "in_region": paper in region, "against": against if target else None,
           "steps": None, "nearest": []}  # fmt: skip
    if target:
        d = {s: grid_steps(paper, s, alphas, epsilons) for s in target}
        out["steps"] = min(d.values())
        out["nearest"] = [list(s) for s in target if d[s] == out["steps"]]
    out["share"] = {
        n: [_num(r.cells[paper], k) for k in ("velocity_share", "velocity_share_ci_lo",
                                              "velocity_share_ci_hi")]
        for n, r in by_name.items()
    }  # fmt: skip
    out["converged"] = {n: _num(r.cells[paper], "converged_fraction") for n, r in by_name.items()}
    return out


def _epsilon_zero(good, settings, region) -> dict:
    """Where EPSILON = 0 is good: per robot, its ALPHAs with EPSILON 0 within the CI of its best."""
    zero = [s for s in settings if close(s[1], 0.0)]
    if not zero:
        return {"on_grid": False}
    return {
        "on_grid": True,
        "good_for": {n: [s[0] for s in zero if s in g] for n, g in good.items()
                     if any(s in g for s in zero)},
        "in_region": [s[0] for s in zero if s in region],
    }  # fmt: skip


def compare_regions(normal: list, accelerated: list, alphas: list, epsilons: list) -> dict:
    """Acceleration's effect on the region: both sizes, what they share, and a verdict (neither,
    appears, vanishes, same, widens: normal's inside accelerated's, narrows, moves: neither holds
    the other); with both, the shift of the region's centre in grid steps (ALPHA, EPSILON).
    """
    n, a = {tuple(s) for s in normal}, {tuple(s) for s in accelerated}
    if not n and not a:
        verdict = "neither"
    elif not n:
        verdict = "appears"
    elif not a:
        verdict = "vanishes"
    elif n == a:
        verdict = "same"
    elif n < a:
        verdict = "widens"
    elif a < n:
        verdict = "narrows"
    else:
        verdict = "moves"
    out = {"normal": len(n), "accelerated": len(a), "shared": len(n & a),
           "only_normal": [list(s) for s in sorted(n - a)],
           "only_accelerated": [list(s) for s in sorted(a - n)], "verdict": verdict,
           "centre_shift_steps": None}  # fmt: skip
    if n and a:
        (na, ne), (aa, ae) = _centre(n, alphas, epsilons), _centre(a, alphas, epsilons)
        out["centre_shift_steps"] = [aa - na, ae - ne]
    return out


def physics_answer(physics: str, robots: list[RobotCells], left_out: dict) -> dict:
    """One physics preset's answers: per learning strategy (strategy_answer), acceleration's
    effect where both strategies have one, the robots left out (name: why) and the text.
    """
    per = {}
    for s in STRATEGIES:
        mine = [r for r in robots if r.strategy == s]
        if mine:
            per[s] = strategy_answer(mine)
    out = {"physics": physics, "left_out": dict(left_out), "strategies": per, "acceleration": None}
    if all(s in per and "missing" not in per[s] for s in STRATEGIES):
        grid_a = sorted(set(per["normal"]["alphas"]) | set(per["accelerated"]["alphas"]))
        grid_e = sorted(set(per["normal"]["epsilons"]) | set(per["accelerated"]["epsilons"]))
        out["acceleration"] = compare_regions(per["normal"]["region"],
                                              per["accelerated"]["region"], grid_a, grid_e)
    out["text"] = answer_text(out)
    return out


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def setting_text(s) -> str:
    return f"({s[0]:g}, {s[1]:g})"


def _settings_text(ss, limit: int = 12) -> str:
    more = f" and {len(ss) - limit} more" if len(ss) > limit else ""
    return ", ".join(setting_text(s) for s in ss[:limit]) + more


def _span_text(span, pct: bool = False) -> str:
    if span is None:
        return "-"
    f = (lambda x: f"{100 * x:.0f}%") if pct else (lambda x: f"{x:.2f}")  # noqa: E731
    return f(span[0]) if close(span[0], span[1]) else f"{f(span[0])}-{f(span[1])}"


def answer_text(ans: dict) -> list[str]:
    """The written answers of one physics preset, a paragraph each."""
    p = ans["physics"]
    lines = []
    if ans["left_out"]:
        lines.append(f"Left out ({p}): " + "; ".join(f"{r}: {why}"
                                                     for r, why in ans["left_out"].items()) + ".")
    if not ans["strategies"]:
        lines.append(f"No robot of {p} ran a learning strategy over an ALPHA x EPSILON grid.")
    for s, a in ans["strategies"].items():
        if "missing" in a:
            lines.append(f"**{s} ({p}): too little for an answer**: {a['missing']}.")
            continue
        n, total = len(a["robots"]), len(a["settings"])
        if a["not_shared"]:
            lines.append(f"Not compared ({s}, {p}): {_settings_text(a['not_shared'])}, which some "
                         "robot did not run or has no velocity share for (no finite window "
                         "velocity).")
        if a["region"]:
            lines.append(
                f"**{s} ({p}): a morphology-independent region of {len(a['region'])} of "
                f"{total} settings** (ALPHA, EPSILON): {_settings_text(a['region'])}. In each, "
                f"every one of the {n} robots' velocity share is within its 95% CI of that "
                "robot's own best setting."
            )
        else:
            common = (
                f" The settings good for the most robots ({a['common_robots']} of {n}): "
                f"{_settings_text(a['common'])}." if a["common"]
                else " No setting is good for more than one robot."
            )
            lines.append(f"**{s} ({p}): no morphology-independent region**: none of the {total} "
                         f"settings is within its CI of the best for all {n} robots.{common}")
        if a["disagree"]:
            parts = []
            for d in a["disagree"]:
                why = f"its best {setting_text(d['best'])} reaches {d['best_share']:.2f} of its " \
                      "best-known gait"
                if d["misses"]:
                    why += (f"; it misses {len(d['misses'])} of the {len(a['common'])} common "
                            f"settings, where it reaches {_span_text(d['share_on_common'])} of "
                            f"it with {_span_text(d['converged_on_common'], pct=True)} of its "
                            "trials converged")
                parts.append(f"{d['robot']} ({why})")
            lines.append(f"Disagreeing ({s}, {p}): " + "; ".join(parts) + ".")
        lines.append(_paper_text(s, p, a["paper"]))
        lines.append(_epsilon_zero_text(s, p, a["epsilon_zero"]))
    if ans["acceleration"] is not None:
        lines.append(_acceleration_text(p, ans["acceleration"]))
    elif len(ans["strategies"]) < 2:
        lines.append(f"Acceleration ({p}): the sweep has one learning strategy here; nothing to "
                     "compare.")
    else:
        lines.append(f"Acceleration ({p}): not compared, a strategy has too little for an "
                     "answer.")
    return lines


def _paper_text(s: str, p: str, paper: dict) -> str:
    head = f"The paper's setting {setting_text(PAPER_SETTING)} ({s}, {p})"
    if not paper["on_grid"]:
        return f"{head} is not on this grid."
    if paper["in_region"]:
        where = "is inside the region"
    elif paper["steps"] is None:
        where = "has no region or common settings to be measured from"
    else:
        what = "the region" if paper["against"] == "region" else "the common settings"
        steps = paper["steps"]
        where = (f"is {steps} grid step{'s' if steps != 1 else ''} from {what} (nearest: "
                 f"{_settings_text(paper['nearest'])})" if steps else f"is among {what}")
    shares = ", ".join(f"{r} {v[0]:.2f} [{v[1]:.2f}-{v[2]:.2f}]"
                       for r, v in paper["share"].items())  # fmt: skip
    return f"{head} {where}; its velocity share there [95% CI]: {shares}."


def _epsilon_zero_text(s: str, p: str, z: dict) -> str:
    head = f"EPSILON = 0 ({s}, {p})"
    if not z["on_grid"]:
        return f"{head}: the grid has no EPSILON 0."
    if not z["good_for"]:
        return f"{head} is not within the CI of the best for any robot."
    who = "; ".join(f"{r} (ALPHA {', '.join(f'{x:g}' for x in al)})"
                    for r, al in z["good_for"].items())  # fmt: skip
    region = (f"; in the region at ALPHA {', '.join(f'{x:g}' for x in z['in_region'])}"
              if z["in_region"] else "; not in the region")
    return f"{head} is good enough (within its CI of the best) for {who}{region}."


def _acceleration_text(p: str, c: dict) -> str:
    n, a = c["normal"], c["accelerated"]
    head = f"Acceleration ({p})"
    text = {
        "neither": "neither strategy has a region, so acceleration neither moves nor widens one",
        "appears": f"normal has no region, accelerated has one of {a} settings",
        "vanishes": f"normal has a region of {n} settings, accelerated none",
        "same": f"the region is the same under both ({n} settings)",
        "widens": f"widens the region: {n} settings under normal, {a} under accelerated, all of "
                  "normal's among them",
        "narrows": f"narrows the region: {n} settings under normal, {a} under accelerated, all "
                   "of them among normal's",
        "moves": f"moves the region: {n} settings under normal, {a} under accelerated, "
                 f"{c['shared']} shared",
    }[c["verdict"]]
    shift = c["centre_shift_steps"]
    if shift is not None and c["verdict"] != "same":
        text += f"; its centre moves {shift[0]:+.1f} ALPHA and {shift[1]:+.1f} EPSILON grid steps"
    return f"{head}: {text}."
