"""Many robots, learned against random: per-robot ratios and tests, shape features, trends."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from mjx_atron.analysis.stats import window_mean_velocity

MIN_ROBOTS = 10  # the section appears for a sweep with at least this many robots (random + learner)
FDR = 0.05  # Benjamini-Hochberg false discovery rate for "significantly better than random"
FEATURES = {
    "modules": "modules",
    "active_share": "share of modules that learn",
    "branching": "modules joined to three or more others",
    "limbs": "modules joined to one other (ends of limbs)",
    "vertical_share": "share of modules whose joint axis is vertical (lattice z)",
    "floor_modules": "modules in the lowest lattice layer (where the robot stands at rest)",
    "self_collision_pairs": "hemisphere pairs that can collide (0 where self-collision is off)",
}
DEFINITIONS = {
    "level": "a trial's mean velocity over the report's final window",
    "ratio": "per robot and learning strategy, the mean level of its learning trials over the "
             "mean level of its random trials",
    "test": "per robot and learning strategy, the one-sided Mann-Whitney U test of learning "
            "levels above random levels; significant where the Benjamini-Hochberg adjusted P "
            f"(over every robot of the strategy) is below {FDR:g}",
    "features": "; ".join(f"{k}: {v}" for k, v in FEATURES.items()),
    "dependence": "Spearman's rank correlation of the ratio with each feature over the robots, "
                  "with its P value",
}  # fmt: skip


def shape_features(morph, self_collision_pairs: int) -> dict[str, float]:
    """The features of FEATURES of one morphology."""
    degree = np.zeros(morph.n_modules, int)
    for i, j in morph.connections:
        degree[i] += 1
        degree[j] += 1
    z = np.array([m.lattice[2] for m in morph.modules])
    return {
        "modules": morph.n_modules,
        "active_share": float(np.mean(morph.active)),
        "branching": int((degree >= 3).sum()),
        "limbs": int((degree == 1).sum()),
        "vertical_share": float(np.mean([m.axis.endswith("z") for m in morph.modules])),
        "floor_modules": int((z == z.min()).sum()),
        "self_collision_pairs": int(self_collision_pairs),
    }


def robot_rows(groups, window_min: tuple[float, float], pairs_of) -> list[dict]:
    """A row per (robot group, learning strategy) with random trials beside it: levels, ratio,
    one-sided P and the robot's features; pairs_of(group) -> its self-collision pairs.
    """
    out = []
    for g in groups:
        level = window_mean_velocity(g.run.reward, g.period_s, *window_min)
        by = {}
        for i, t in enumerate(g.run.trials):
            if not t.get("faults") and not t.get("carry_from"):
                by.setdefault(t["strategy"], []).append(i)
        if "random" not in by:
            continue
        random = level[by["random"]]
        random = random[np.isfinite(random)]
        features = shape_features(g.morph, pairs_of(g))
        for strategy in sorted(set(by) - {"random"}):
            learned = level[by[strategy]]
            learned = learned[np.isfinite(learned)]
            if learned.size < 2 or random.size < 2:
                continue
            base = float(random.mean())
            p = float(stats.mannwhitneyu(learned, random, alternative="greater").pvalue)
            out.append({"group": g.name, "robot": g.robot, "physics": g.physics,
                        "strategy": strategy, "trials": int(learned.size),
                        "random_trials": int(random.size), "learned": float(learned.mean()),
                        "random": base,
                        "ratio": float(learned.mean()) / base if base > 0 else math.nan,
                        "p": p, "best_trial": int(by[strategy][int(np.nanargmax(
                            level[by[strategy]]))]), **features})  # fmt: skip
    for strategy in {r["strategy"] for r in out}:
        mine = [r for r in out if r["strategy"] == strategy]
        adjusted = stats.false_discovery_control([r["p"] for r in mine], method="bh")
        for r, a in zip(mine, adjusted, strict=True):
            r["p_adjusted"] = float(a)
            r["significant"] = bool(a < FDR)
    return out


def dependence(rows: list[dict]) -> dict[str, dict]:
    """Spearman's rho (and P) of the ratio with each feature, over the rows of one strategy."""
    ratio = np.array([r["ratio"] for r in rows], float)
    out = {}
    for f in FEATURES:
        x = np.array([r[f] for r in rows], float)
        ok = np.isfinite(x) & np.isfinite(ratio)
        if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(ratio[ok]) == 0:
            out[f] = {"rho": math.nan, "p": math.nan, "n": int(ok.sum())}
            continue
        rho, p = stats.spearmanr(x[ok], ratio[ok])
        out[f] = {"rho": float(rho), "p": float(p), "n": int(ok.sum())}
    return out
