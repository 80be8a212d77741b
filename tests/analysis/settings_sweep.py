"""A small synthetic ALPHA x EPSILON sweep, already analysed (per-trial records and cell rows, no
physics and no run folders), with its right answers planted: the region, a disagreeing robot,
the CI test at its edge, wide CIs, and a robot without a landscape.

Three robots x 2 learning strategies x 3 ALPHA x 3 EPSILON x 14 trials. A robot's trials move at
GOOD_SHARE of its best-known gait in the settings GOOD plants for it, BAD_SHARE elsewhere, every
good setting with the same trials (so the good settings tie for the best).
"""

import numpy as np

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.groups import Group, cell_summary
from mjx_atron.study.ground_truth import GroundTruth

ALPHAS = (0.01, 0.1, 1.0)
EPSILONS = (0.0, 0.2, 0.4)
TRIALS = 14
PHYSICS = "realistic"
BEST_V = 0.03  # every landscape's best velocity (m/s)
GOOD_SHARE, BAD_SHARE = 0.95, 0.5
SPREAD = np.linspace(-0.01, 0.01, TRIALS)  # every cell's trials around its share
ROBOTS = ("two-wheeler", "snake-4", "walker")
GOOD = {
    "normal": {
        "two-wheeler": {(0.1, 0.2), (1.0, 0.2)},
        "snake-4": {(0.1, 0.2), (1.0, 0.2), (1.0, 0.4)},
        "walker": {(0.1, 0.2), (1.0, 0.2), (0.01, 0.0)},
    },
    "accelerated": {
        "two-wheeler": {(1.0, 0.2), (1.0, 0.4)},
        "snake-4": {(1.0, 0.2), (1.0, 0.4), (0.1, 0.4)},
        "walker": {(0.01, 0.0)},  # the disagreeing robot
    },
}
REGION = {"normal": [(0.1, 0.2), (1.0, 0.2)], "accelerated": []}
COMMON = {"normal": REGION["normal"], "accelerated": [(1.0, 0.2), (1.0, 0.4)]}
DISAGREES = {"normal": [], "accelerated": ["walker"]}
# the CI test at its edge (snake-4, normal): a share below the best whose CI reaches it (good),
# and the same share with a CI that does not (not good)
NEAR_REACHES, NEAR_SHORT, NEAR_SHARE = (0.01, 0.2), (0.01, 0.4), 0.93
# wide CIs (two-wheeler, normal): (c) half the trials at 0.1 of the best gait and half at 0.9;
# (a) half the trials converged; (b) converged times of 2 and 30 minutes
WIDE_VELOCITY, WIDE_CONVERGED, WIDE_TIME = (0.01, 0.4), (0.01, 0.0), (1.0, 0.2)
CONVERGE_S = 600.0  # the converged trials' time, give or take 10 s
NO_LANDSCAPE = "bipedal"  # a robot whose landscape could not be made (normal only)
NO_LANDSCAPE_NOTE = "could not be computed: planted for the test"


def landscape(robot: str) -> GroundTruth:
    return GroundTruth(robot=robot, physics=PHYSICS, controllers=["SLR", "RRS"],
                       mean_velocity=np.array([BEST_V, 0.01]), std_velocity=np.zeros(2),
                       optimal=np.array([True, False]), enumerated=False, space=27,
                       tolerance=0.1, periods=3, repeats=2, wall_s=0.0)  # fmt: skip


def _shares(robot, strategy, setting) -> np.ndarray:
    """The trials' velocity shares of one cell."""
    if (robot, strategy) == ("two-wheeler", "normal") and setting == WIDE_VELOCITY:
        return np.resize([0.1, 0.9], TRIALS)
    if (robot, strategy) == ("snake-4", "normal") and setting == NEAR_REACHES:
        return NEAR_SHARE + 10 * SPREAD
    if (robot, strategy) == ("snake-4", "normal") and setting == NEAR_SHORT:
        return NEAR_SHARE + SPREAD
    good = setting in GOOD.get(strategy, {}).get(robot, ())
    return (GOOD_SHARE if good else BAD_SHARE) + SPREAD


def _times(robot, strategy, setting) -> list:
    """The trials' convergence times (s), None where a trial does not converge."""
    good = setting in GOOD.get(strategy, {}).get(robot, ())
    if (robot, strategy) == ("two-wheeler", "normal"):
        if setting == WIDE_CONVERGED:
            return [CONVERGE_S + 10 * (i % 3) if i % 2 else None for i in range(TRIALS)]
        if setting == WIDE_TIME:
            return list(np.resize([120.0, 1800.0], TRIALS))
    return [CONVERGE_S + 10 * (i % 3) if good else None for i in range(TRIALS)]


def make_context(out_dir) -> ReportContext:
    """The analysed sweep as section 8 is given it (its figures go into out_dir)."""
    groups, cells, rows = [], [], []
    plan = [(r, s) for r in ROBOTS for s in GOOD] + [(NO_LANDSCAPE, "normal")]
    for robot in dict.fromkeys(r for r, _ in plan):
        land = None if robot == NO_LANDSCAPE else landscape(robot)
        g = Group(name=f"{robot}__{PHYSICS}", run=None, robot=robot, physics=PHYSICS,
                  morph=None, n_periods=514, period_s=7.0, window=(50.0, 60.0), land=land,
                  land_note=NO_LANDSCAPE_NOTE if land is None else "")  # fmt: skip
        for strategy in [s for r, s in plan if r == robot]:
            for a in ALPHAS:
                for e in EPSILONS:
                    cell = {"cell": len(cells), "group": g.name, "robot": robot,
                            "physics": PHYSICS, "strategy": strategy, "alpha": a, "epsilon": e,
                            "q_init": "", "trials": TRIALS}  # fmt: skip
                    cells.append(cell)
                    shares = _shares(robot, strategy, (a, e))
                    times = _times(robot, strategy, (a, e))
                    for i in range(TRIALS):
                        g.trials.append(_trial(g, cell, i, shares[i] * BEST_V, times[i]))
        groups.append(g)
        rows += [cell_summary(g, c) for c in cells if c["group"] == g.name]
    return ReportContext(sweep=None, groups=groups, cells=cells, cell_rows=rows, minutes=60.0,
                         paper={}, missing=[], out_dir=out_dir)  # fmt: skip


def _trial(g: Group, cell: dict, index: int, velocity: float, time_s) -> dict:
    learner = g.land is not None
    conv = time_s is not None and learner
    return {
        "group": g.name, "robot": g.robot, "physics": g.physics, "cell": cell["cell"],
        "strategy": cell["strategy"], "alpha": cell["alpha"], "epsilon": cell["epsilon"],
        "q_init": None, "index": index, "seed": index, "start_period": 3,
        "velocity": float(velocity), "converged": conv if learner else None,
        "convergence_time_s": float(time_s) if conv else float("nan"),
        "converged_at_end": conv if learner else None,
        "convergence_at_end_time_s": float(time_s) if conv else float("nan"),
        "fallbacks": 0 if learner else None, "final_in_optimal": conv if learner else None,
        "final_share_of_best": 1.0 if conv else 0.3,
    }  # fmt: skip
