"""The sweep's (robot, physics) groups analysed: ground truth, trials, cells, landscape check.

Convergence is by the two rules of ``mjx_atron.analysis.stats``, on the censored preferred
controller (blips of MAX_BLIP periods or less absorbed) against the landscape's optimal set:
``converged`` / ``convergence_*`` the paper's (the first entry held HOLD_PERIODS periods,
fallbacks allowed and counted), ``converged_at_end`` / ``convergence_at_end_*`` the stricter
(in the set from then to the end). Only learning trials have either: a random trial's preferred
controller is never what it runs, so its convergence fields are None (NaN in a cell's row).
Trials without an explicit initial Q skip the initial phase (one period per action) before
controllers are read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mjx_atron.analysis import stats as an
from mjx_atron.analysis.report.numbers import mean_ci, mean_sd, median_ci, wilson_ci
from mjx_atron.core.learner import INIT_PERIODS
from mjx_atron.sim.morphology import MorphologyError, parse_morphology
from mjx_atron.sim.presets import DEFAULT_PRESET
from mjx_atron.study.ground_truth import TOLERANCE, GroundTruth, cached_or_computed
from mjx_atron.study.progress import summary_window

MAX_BLIP = 2  # controller changes lasting this many periods or less are censored
HOLD_PERIODS = an.HOLD_PERIODS  # a first entry held this long is the paper's convergence
# the landscape against the trials: a controller held this many periods in a row (70 s), over at
# least this many such periods, is compared with its landscape velocity
HELD_PERIODS = 10
HELD_MIN_PERIODS = 20
HELD_MIN_TRIALS = 2
STRATEGY_ORDER = ("random", "normal", "accelerated")
LEARNING = ("normal", "accelerated")
PAPER_ROBOTS = ("two-wheeler", "snake-4", "bipedal", "tripedal", "quadrupedal", "crawler", "walker")


def robot_order(robot: str):
    """Sort key: the paper's robots (and their variants) in the paper's order, then the rest."""
    base = next((b for b in PAPER_ROBOTS if robot == b or robot.startswith(b + "-")), None)
    if base is None:
        return (len(PAPER_ROBOTS), robot)
    return (PAPER_ROBOTS.index(base), robot)


def strategy_order(s: str):
    """Sort key: random, normal, accelerated, then the rest."""
    return STRATEGY_ORDER.index(s) if s in STRATEGY_ORDER else len(STRATEGY_ORDER)


@dataclass
class Group:
    """One (robot, physics) run of the sweep with its landscape and per-trial results."""

    name: str
    run: object
    robot: str
    physics: str
    morph: object
    n_periods: int
    period_s: float
    window: tuple[float, float]
    land: GroundTruth | None = None
    land_note: str = ""
    codes: np.ndarray | None = None  # (trials, periods) preferred controller codes
    trials: list = field(default_factory=list)  # per-trial dicts
    executed: np.ndarray | None = None  # (trials, periods) executed controller codes
    check: dict | None = None  # landscape_check, once the trials are analysed
    unfinished: str = ""  # e.g. "running, 112 of 514 periods" for a group not yet complete

    @property
    def label(self) -> str:
        """How the report names the group: robot (physics), and whether its learners were carried
        over from another robot (a self-reconfiguration's group).
        """
        carried = ", carried" if self.name.endswith("__carried") else ""
        return f"{self.robot} ({self.physics}{carried})"

    @property
    def active_idx(self) -> np.ndarray:
        return np.flatnonzero(self.morph.active)

    @property
    def active_names(self) -> list[str]:
        return self.morph.active_names

    @property
    def k(self) -> int:
        """The number of active modules."""
        return int(self.morph.active.sum())

    def rows(self, strategy=None, cells=None) -> list[int]:
        return [
            i
            for i, t in enumerate(self.trials)
            if (strategy is None or t["strategy"] == strategy)
            and (cells is None or t["cell"] in cells)
        ]


def analyse_trials(g: Group) -> None:
    """Each trial's window velocity, censored controller path, convergence and final controller."""
    run = g.run
    g.codes = an.controller_codes(run.q, g.active_idx) if g.n_periods else None
    if g.n_periods:
        g.executed = an.executed_codes(run.action, g.active_idx)
    opt = g.land.optimal_codes if g.land is not None else None
    lo, hi = g.window
    try:
        velocity = an.window_mean_velocity(run.reward, g.period_s, lo, hi)
    except ValueError:
        velocity = np.full(len(run.trials), np.nan)
    g.trials = []
    for i, t in enumerate(run.trials):
        start = 0 if t.get("q_init") else INIT_PERIODS
        row = g.codes[i, start:] if g.codes is not None else np.zeros(0, np.int64)
        rec = {
            "group": g.name,
            "robot": g.robot,
            "physics": g.physics,
            "cell": int(t.get("cell", 0)),
            "strategy": t["strategy"],
            "alpha": float(t["alpha"]),
            "epsilon": float(t["epsilon"]),
            "q_init": t.get("q_init"),
            "index": int(t["index"]),
            "seed": int(t["seed"]),
            "start_period": start,
            "velocity": float(velocity[i]),
            "final_controller": None,
            "final_in_optimal": None,
            "final_landscape_velocity": float("nan"),
            "final_share_of_best": float("nan"),
            "transitions": [],
            "n_transitions": 0,
            **_no_convergence(learner=t["strategy"] in LEARNING and opt is not None),
        }
        if row.size:
            censored = an.censor_blips(row, MAX_BLIP)
            tr = [(p + start, a, b, s) for p, a, b, s in an.transitions(row, g.k, MAX_BLIP)]
            final = int(censored[-1])
            rec["final_controller"] = an.code_to_letters(final, g.k)
            rec["transitions"] = tr
            rec["n_transitions"] = len(tr)
            rec["initial_controller"] = an.code_to_letters(int(censored[0]), g.k)
            if opt is not None:
                rec["final_landscape_velocity"] = float(g.land.velocity_of(final))
                rec["final_share_of_best"] = (
                    rec["final_landscape_velocity"] / g.land.best[1]
                    if g.land.best[1] > 0
                    else float("nan")
                )
                if t["strategy"] in LEARNING:  # (a random trial's preferred controller never ran)
                    rec["final_in_optimal"] = bool(np.isin(final, opt))
                    rec |= _convergence(row, opt, start, tr, g.period_s)
        g.trials.append(rec)
    g.check = landscape_check(g)


def _no_convergence(learner: bool) -> dict:
    """A trial's convergence fields before (or without) its analysis: not converged where it is a
    learner with a landscape, None (no figure) where it is not.
    """
    no = False if learner else None
    return {
        "converged": no,
        "convergence_period": -1 if learner else None,
        "convergence_time_s": float("nan"),
        "fallbacks": 0 if learner else None,
        "n_transitions_to_convergence": -1 if learner else None,
        "converged_at_end": no,
        "convergence_at_end_period": -1 if learner else None,
        "convergence_at_end_time_s": float("nan"),
    }


def _convergence(row, opt, start: int, tr: list, period_s: float) -> dict:
    """A learning trial's convergence by both rules (periods absolute: `row` starts at `start`)."""
    first, fallbacks = an.first_entry_convergence(row, opt, HOLD_PERIODS, MAX_BLIP)
    at_end = an.convergence_period(row, opt, MAX_BLIP)
    out = _no_convergence(learner=True)
    if first >= 0:
        out |= {
            "converged": True,
            "convergence_period": int(first + start),
            "convergence_time_s": an.convergence_time_s(first + start, period_s),
            "fallbacks": int(fallbacks),
            "n_transitions_to_convergence": sum(1 for x in tr if x[0] <= first + start),
        }
    if at_end >= 0:
        out |= {
            "converged_at_end": True,
            "convergence_at_end_period": int(at_end + start),
            "convergence_at_end_time_s": an.convergence_time_s(at_end + start, period_s),
        }
    return out


def main_cells(cells: list[dict], strategy: str) -> list[int]:
    """The cell(s) of one strategy that figures use: the paper's ALPHA 0.1 / EPSILON 0.2 if any."""
    mine = [c for c in cells if c["strategy"] == strategy]
    if not mine:
        return []
    paper = [
        c
        for c in mine
        if abs(c["alpha"] - 0.1) < 1e-9 and (strategy == "random" or abs(c["epsilon"] - 0.2) < 1e-9)
    ]
    return [(paper or mine)[0]["cell"]]


def typical_trials(g: Group, rows: list[int], count: int) -> list[int]:
    """Trials around the median convergence time (then the median velocity if too few converged)."""
    conv = sorted(
        (r for r in rows if g.trials[r]["converged"]),
        key=lambda r: (g.trials[r]["convergence_time_s"], r),
    )
    picks = []
    if conv:
        m = (len(conv) - 1) // 2
        order = [m]
        for d in range(1, len(conv)):
            order += [m + d, m - d]
        picks = [conv[i] for i in order if 0 <= i < len(conv)][:count]
    if len(picks) < count:
        rest = [r for r in rows if r not in picks]
        if rest:
            v = np.array([g.trials[r]["velocity"] for r in rest])
            med = np.nanmedian(v) if np.isfinite(v).any() else 0.0
            rest.sort(key=lambda r: (abs(np.nan_to_num(g.trials[r]["velocity"] - med, nan=1e9)), r))
            picks += rest[: count - len(picks)]
    return picks


def transition_table(g: Group, rows: list[int]) -> dict | None:
    """Table 1 of some trials: their transitions up to the paper's convergence (the first entry
    held HOLD_PERIODS periods); None without a landscape.
    """
    if g.land is None or not rows or g.codes is None:
        return None
    starts = {g.trials[r]["start_period"] for r in rows}
    if len(starts) != 1:
        return None
    start = starts.pop()
    if g.codes.shape[1] <= start:
        return None
    res = an.transitions_before_convergence(
        g.codes[rows], g.k, g.land.optimal_codes, MAX_BLIP, converged_only=True, start=start,
        rule=an.FIRST_ENTRY, hold=HOLD_PERIODS,
    )  # fmt: skip
    res["per_trial"] = res["per_trial"].tolist()
    return res


def cell_summary(g: Group | None, cell: dict) -> dict:
    """One cell's row of summary.csv: velocity (also as a share of the landscape's best),
    convergence (both rules) and transitions of its trials, with 95% CIs (CSV_FIELDS); the
    convergence and final-controller columns are NaN for a random cell.
    """
    base = {
        "cell": cell["cell"],
        "group": cell["group"],
        "robot": cell["robot"],
        "physics": cell["physics"],
        "strategy": cell["strategy"],
        "alpha": cell["alpha"],
        "epsilon": cell["epsilon"],
        "q_init": cell["q_init"],
        "n_trials": 0,
    }
    if g is None:
        return base | {"note": "group not run"}
    rows = g.rows(cells={cell["cell"]})
    trials = [g.trials[r] for r in rows]
    v = np.array([t["velocity"] for t in trials], float)
    # a trial whose physics diverged has no velocity: counted apart, not averaged in
    diverged = int((~np.isfinite(v)).sum())
    v = v[np.isfinite(v)]
    vm, vs = mean_sd(v)
    vlo, vhi = mean_ci(v)
    best = g.land.best[1] if g.land is not None else float("nan")
    per_best = 1.0 / best if best > 0 else float("nan")  # (no landscape, or a best <= 0: NaN)
    out = base | {
        "n_trials": len(rows),
        "n_diverged": diverged,
        "velocity_mean": vm,
        "velocity_sd": vs,
        "velocity_ci_lo": vlo,
        "velocity_ci_hi": vhi,
        "velocity_share": vm * per_best,
        "velocity_share_ci_lo": vlo * per_best,
        "velocity_share_ci_hi": vhi * per_best,
        "window_min": list(g.window),
    }
    if g.land is None or not rows or cell["strategy"] not in LEARNING:
        return out | {k: None if k.startswith("n_") else float("nan") for k in CONVERGENCE_COLUMNS}
    first = np.array([t["convergence_time_s"] for t in trials if t["converged"]])
    end = np.array([t["convergence_at_end_time_s"] for t in trials if t["converged_at_end"]])
    tr = transition_table(g, rows)
    cm, cs = mean_sd(first)
    em, es = mean_sd(end)
    clo, chi = mean_ci(first)
    share_lo, share_hi = wilson_ci(first.size, len(rows))
    med_lo, med_hi = median_ci(first)
    return out | {
        "n_converged": int(first.size),
        "converged_fraction": first.size / len(rows),
        "converged_ci_lo": share_lo,
        "converged_ci_hi": share_hi,
        "convergence_s_mean": cm,
        "convergence_s_sd": cs,
        "convergence_s_ci_lo": clo,
        "convergence_s_ci_hi": chi,
        "convergence_s_median": float(np.median(first)) if first.size else float("nan"),
        "convergence_s_median_ci_lo": med_lo,
        "convergence_s_median_ci_hi": med_hi,
        "n_with_fallbacks": sum(1 for t in trials if t["converged"] and t["fallbacks"]),
        "n_converged_at_end": int(end.size),
        "converged_at_end_fraction": end.size / len(rows),
        "convergence_at_end_s_mean": em,
        "convergence_at_end_s_sd": es,
        "transitions_mean": tr["mean"] if tr else float("nan"),
        "transitions_sd": tr["sd"] if tr else float("nan"),
        "final_optimal_fraction": float(np.mean([bool(t["final_in_optimal"]) for t in trials])),
        "final_share_median": float(np.median([t["final_share_of_best"] for t in trials])),
    }


# summary.csv's columns of convergence and final controllers, by the paper's rule first: what the
# report's text ("Convergence, two rules") defines; NaN (empty) for random cells
CONVERGENCE_COLUMNS = [
    "n_converged",  # learning trials with a first entry into the optimal set held HOLD_PERIODS
    "converged_fraction",
    "converged_ci_lo",  # Wilson 95% interval of converged_fraction
    "converged_ci_hi",
    "convergence_s_mean",  # of those trials: (the first entry's period + 1) * period_s
    "convergence_s_sd",
    "convergence_s_ci_lo",  # bootstrap 95% CI of the mean (numbers.mean_ci)
    "convergence_s_ci_hi",
    "convergence_s_median",  # of the converged trials
    "convergence_s_median_ci_lo",  # bootstrap 95% CI of the median (numbers.median_ci)
    "convergence_s_median_ci_hi",
    "n_with_fallbacks",  # converged trials that left the set (for more than MAX_BLIP) after
    "n_converged_at_end",  # the stricter rule: in the optimal set from then to the end
    "converged_at_end_fraction",
    "convergence_at_end_s_mean",  # (the period from which it stayed + 1) * period_s
    "convergence_at_end_s_sd",
    "transitions_mean",  # Table 1: transitions up to the paper's convergence, converged trials
    "transitions_sd",
    "final_optimal_fraction",  # the censored final controller in the optimal set (= at the end)
    "final_share_median",  # its landscape velocity as a share of the best
]
CSV_FIELDS = [
    "cell",
    "group",
    "robot",
    "physics",
    "strategy",
    "alpha",
    "epsilon",
    "q_init",
    "n_trials",
    "n_diverged",  # trials whose physics diverged: left out of the velocity columns
    "velocity_mean",
    "velocity_sd",
    "velocity_ci_lo",
    "velocity_ci_hi",
    "velocity_share",  # velocity_mean / the landscape's best velocity (NaN without a landscape)
    "velocity_share_ci_lo",  # the velocity's bootstrap CI likewise
    "velocity_share_ci_hi",
    *CONVERGENCE_COLUMNS,
]


def landscape_check(g: Group) -> dict | None:
    """The landscape against the trials: each controller the trials held HELD_PERIODS periods in
    a row, over at least HELD_MIN_PERIODS such periods of HELD_MIN_TRIALS trials, beside its
    landscape velocity.

    A controller disagrees when the two differ by more than TOLERANCE of the landscape's best;
    a disagreeing one would join (leave) the optimal set when its held velocity is (not) within
    TOLERANCE of that best.
    """
    if g.land is None or g.executed is None:
        return None
    h, land = an.held_velocity(g.executed, g.run.reward, g.period_s, HELD_PERIODS), g.land
    best = land.best[1]
    enough = (h["n_periods"] >= HELD_MIN_PERIODS) & (h["n_trials"] >= HELD_MIN_TRIALS)
    rows, unevaluated = [], 0
    for j in np.flatnonzero(enough):
        code = int(h["code"][j])
        lv = float(land.velocity_of(code))
        if not np.isfinite(lv):
            unevaluated += 1
            continue
        held = float(h["mean_velocity"][j])
        optimal = bool(np.isin(code, land.optimal_codes))
        within = bool(held >= (1.0 - TOLERANCE) * best)
        disagrees = bool(abs(held - lv) > TOLERANCE * best)
        rows.append(
            {
                "controller": an.code_to_letters(code, g.k),
                "n_periods": int(h["n_periods"][j]),
                "n_trials": int(h["n_trials"][j]),
                "held_velocity": held,
                "held_std": float(h["std_velocity"][j]),
                "landscape_velocity": lv,
                "disagrees": disagrees,
                "optimal": optimal,
                "would_join": disagrees and within and not optimal,
                "would_leave": disagrees and optimal and not within,
            }
        )
    rows.sort(key=lambda r: -abs(r["held_velocity"] - r["landscape_velocity"]))
    return {
        "held_periods": HELD_PERIODS,
        "min_periods": HELD_MIN_PERIODS,
        "min_trials": HELD_MIN_TRIALS,
        "controllers": rows,
        "too_few": int((~enough).sum()),
        "not_in_landscape": unevaluated,
    }


def ground_truth_doubt(groups: list[Group]) -> str:
    """A note naming the groups whose held controllers cross the optimal set's edge (section 2)."""
    hit = []
    for g in groups:
        check = g.check
        if check and any(r["would_join"] or r["would_leave"] for r in check["controllers"]):
            hit.append(g.robot)
    if not hit:
        return ""
    return (
        f"the trials of {', '.join(hit)} held controllers whose held and landscape velocities "
        "fall on opposite sides of the optimal set's edge (section 2)"
    )


def main_trials(g: Group, cells, strategies=STRATEGY_ORDER) -> dict:
    """The trials the figures use, per strategy: those of each strategy's main cell."""
    gc = [c for c in cells if c["group"] == g.name]
    out = {}
    for s in strategies:
        rows = g.rows(s, set(main_cells(gc, s)))
        if rows:
            out[s] = rows
    return out


def main_cells_note(g: Group, cells) -> str:
    """A note where a group has several cells of a strategy, saying which one figures use."""
    gc = [c for c in cells if c["group"] == g.name]
    multi = {s for s in STRATEGY_ORDER if sum(c["strategy"] == s for c in gc) > 1}
    if not multi:
        return ""
    return (
        f"{g.robot} ({g.physics}) has several cells of {', '.join(sorted(multi))}: figures use the "
        "cell with ALPHA 0.1 and EPSILON 0.2 (the paper's), or the first cell."
    )


def controller_path(g: Group, r: int) -> list[str]:
    """The censored preferred controllers a trial went through, first to last."""
    t = g.trials[r]
    if t["final_controller"] is None:
        return []
    states = [t["initial_controller"]] + [
        an.code_to_letters(b, g.k) for _, _, b, _ in t["transitions"]
    ]
    return states


def final_controllers(g: Group) -> list[str]:
    """The controllers the trials ended on (censored, after the initial phase), sorted: a sampled
    landscape must hold them.
    """
    extra = []
    if g.k and g.n_periods:
        codes = an.controller_codes(g.run.q, g.active_idx)
        for i, t in enumerate(g.run.trials):
            start = 0 if t.get("q_init") else INIT_PERIODS
            if codes.shape[1] > start:
                last = an.censor_blips(codes[i, start:], MAX_BLIP)[-1]
                extra.append(an.code_to_letters(int(last), g.k))
    return sorted(set(extra))


def build_groups(sweep, sweep_dir: Path, landscape_limit: int, landscape_periods: int,
                 landscape_repeats: int, engine: str, log, refine_top: int = 0,
                 refine_repeats: int = 10) -> tuple[list[Group], list[str]]:  # fmt: skip
    """The sweep's recorded groups, each with its ground truth (read from sweep_dir/landscapes or
    computed into it, with its second stage where refine_top asks for one) and its trials
    analysed, in the paper's robot order; and a line for each group left out or unfinished.
    """
    groups: list[Group] = []
    missing: list[str] = []
    for name, run in sweep.runs.items():
        cfg = dict(run.meta.get("config", {}), landscape_engine=engine)
        try:
            morph = parse_morphology(cfg["morphology"])
        except (KeyError, MorphologyError) as e:
            missing.append(f"group {name}: no readable morphology in run.json ({e}); left out")
            continue
        n_periods = int(run.reward.shape[1])
        if n_periods == 0:
            missing.append(f"group {name}: no periods recorded yet; left out")
            continue
        g = Group(
            name=name,
            run=run,
            robot=run.robot,
            physics=str(cfg.get("physics", DEFAULT_PRESET)),
            morph=morph,
            n_periods=n_periods,
            period_s=run.period_s,
            window=summary_window(n_periods, run.period_s),  # the CLI summary's window
        )
        if run.meta.get("status") != "complete":
            status, of = run.meta.get("status", "incomplete"), cfg.get("n_periods", "?")
            missing.append(f"group {name} is {status}: {n_periods} of {of} periods")
            g.unfinished = f"{status}, {n_periods} of {of} periods"
        g.land, g.land_note = cached_or_computed(
            sweep_dir, g.name, g.robot, g.physics, g.morph, cfg, final_controllers(g),
            landscape_limit, landscape_periods, landscape_repeats, log, refine_top, refine_repeats,
        )  # fmt: skip
        analyse_trials(g)
        groups.append(g)
    groups.sort(key=lambda g: (robot_order(g.robot), g.physics))
    return groups, missing
