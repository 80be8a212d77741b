"""Do the engines agree? Landscape velocities of C MuJoCo against MJX's jax and warp engines.

`native` runs every controller of a robot in C MuJoCo (float64, `reference.NativeSim`, the
engine's own action rules) from the same headings, settle and periods as `mjx-atron landscape`
(its seed 1 and the first period dropped), and writes a landscape.csv of the same form.
`compare` reads two or more landscape.csv files and prints, per pair of engines, how far the
controllers' mean velocities lie apart in units of their noise: the standard error of a mean
over `repeats` runs from random headings (a run's periods are not independent samples, so the
runs are the units), and whether the best controller and the optimal sets agree.
`sweeps` reads the summary.csv of two `mjx-atron report`s of the same sweep file run on two
engines and prints, per cell, both velocity means with their 95% CIs, Welch's z of the
difference, and the converged counts with Fisher's exact two-sided P (both reports must read the
same landscapes, e.g. one folder's landscapes/ copied into the other, for the counts to compare).

    python benchmarks/engine_equivalence.py native two-wheeler --repeats 8 --out tw-native.csv
    python benchmarks/engine_equivalence.py native quadrupedal --disable y1,y2,y3,y4 ...
    python benchmarks/engine_equivalence.py compare --repeats 8 native=tw-native.csv \
        jax=land-tw-jax/landscape.csv warp=land-tw-warp/landscape.csv
    python benchmarks/engine_equivalence.py sweeps jax=rep-jax/summary.csv \
        warp=rep-warp/summary.csv --physics ussr2008 --out paper-ussr2008.csv
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import multiprocessing
import sys

import numpy as np
from scipy import stats

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim
from mjx_atron.study.landscape import _digits, letters


def _robot(name: str, disable: str, physics: str):
    morph = get_robot(name)
    if disable:
        morph = morph.with_disabled([n for n in disable.split(",") if n])
    return morph, build_robot(morph, physics)


def _run(job):
    """Velocities (periods,) of one controller from one heading, as landscape.Evaluator runs it."""
    name, disable, physics, periods, action, yaw = job
    _, robot = _robot(name, disable, physics)
    config = TrialConfig()
    sim = NativeSim(robot, config).facing(yaw).settle()
    out = []
    for _ in range(periods):
        start = sim.data.subtree_com[0].copy()
        sim.run(action, config.period_steps(robot))
        out.append(np.linalg.norm(sim.data.subtree_com[0] - start) / config.period_s)
    return out


def native(args) -> None:
    morph, _ = _robot(args.robot, args.disable, args.physics)
    active = np.flatnonzero(morph.active)
    k = len(active)
    codes = np.arange(3**k)
    digits = _digits(codes, k)
    yaw = np.random.default_rng(args.seed + 1).uniform(0, 2 * math.pi, len(codes) * args.repeats)
    jobs = []
    for c, r in itertools.product(range(len(codes)), range(args.repeats)):
        action = np.zeros(morph.n_modules, int)
        action[active] = digits[c]
        jobs.append((args.robot, args.disable, args.physics, args.periods, action,
                     float(np.float32(yaw[c * args.repeats + r]))))  # fmt: skip
    with multiprocessing.Pool(args.processes) as pool:
        v = np.asarray(pool.map(_run, jobs, chunksize=4))
    v = v[:, 1:].reshape(len(codes), args.repeats * (args.periods - 1))
    mean, std = v.mean(axis=1), v.std(axis=1)
    optimal = mean >= mean.max() * 0.9
    names = letters(digits)
    with open(args.out, "w") as f:
        f.write("controller,mean_velocity,std_velocity,optimal\n")
        for i in np.argsort(-mean, kind="stable"):
            f.write(f"{names[i]},{mean[i]:.6g},{std[i]:.6g},{int(optimal[i])}\n")
    print(f"wrote {args.out}: {len(codes)} controllers x {args.repeats} repeats")


def _read(path: str) -> dict[str, tuple[float, float, bool]]:
    rows = {}
    with open(path) as f:
        next(f)
        for line in f:
            c, m, s, o = line.strip().split(",")
            rows[c] = (float(m), float(s), o == "1")
    return rows


def compare(args) -> None:
    tables = {}
    for spec in args.files:
        label, _, path = spec.partition("=")
        tables[label] = _read(path)
    labels = list(tables)
    controllers = sorted(set.intersection(*(set(t) for t in tables.values())))
    print(f"{len(controllers)} controllers; noise: standard error of a mean over {args.repeats} "
          f"runs (sd / sqrt(runs)), at least {args.se_floor:g} m/s\n")  # fmt: skip
    print("| engines | mean abs z | share abs z < 2 | max abs z | max abs difference (m/s) | corr "
          "| best | optimal sets (shared / union) |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for a, b in itertools.combinations(labels, 2):
        ta, tb = tables[a], tables[b]
        ma = np.array([ta[c][0] for c in controllers])
        mb = np.array([tb[c][0] for c in controllers])
        se = np.sqrt(np.array([ta[c][1] ** 2 + tb[c][1] ** 2 for c in controllers]) / args.repeats)
        # a robot that never moves (all HomeStop) has a standard error of ~1e-7 m/s: the floor
        # keeps float rounding from reading as a difference of hundreds of standard errors
        z = (ma - mb) / np.maximum(se, args.se_floor)
        oa = {c for c in controllers if ta[c][2]}
        ob = {c for c in controllers if tb[c][2]}
        best = (controllers[int(ma.argmax())], controllers[int(mb.argmax())])
        print(f"| {a} vs {b} | {np.abs(z).mean():.2f} | {np.mean(np.abs(z) < 2):.0%} | "
              f"{np.abs(z).max():.1f} | {np.abs(ma - mb).max():.4f} | "
              f"{np.corrcoef(ma, mb)[0, 1]:.3f} | "
              f"{best[0]} / {best[1]} | {len(oa & ob)} / {len(oa | ob)} |")  # fmt: skip
    for label in labels:
        t = tables[label]
        s = np.array([t[c][1] for c in controllers])
        m = np.array([t[c][0] for c in controllers])
        print(f"\n{label}: best {max(t, key=lambda c: t[c][0])} {m.max():.4f} m/s; median sd of "
              f"a controller's runs {np.median(s):.4f} m/s, median standard error "
              f"{np.median(s) / math.sqrt(args.repeats):.4f}")  # fmt: skip


def _summary(path: str, physics: str) -> dict[tuple, dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {(r["robot"], r["physics"], r["strategy"]): r for r in rows
            if not physics or r["physics"] == physics}  # fmt: skip


def _velocity(r: dict) -> str:
    return f"{float(r['velocity_mean']):.4f} ({float(r['velocity_ci_lo']):.4f}-" \
           f"{float(r['velocity_ci_hi']):.4f})"  # fmt: skip


def _converged(r: dict, learner: bool):
    return int(float(r["n_converged"])) if learner else None


def sweeps(args) -> None:
    (la, pa), (lb, pb) = (spec.partition("=")[::2] for spec in args.files)
    ta, tb = _summary(pa, args.physics), _summary(pb, args.physics)
    cells = [k for k in ta if k in tb]
    out = [["robot", "physics", "strategy", f"trials_{la}", f"trials_{lb}", f"velocity_{la}",
            f"ci_lo_{la}", f"ci_hi_{la}", f"velocity_{lb}", f"ci_lo_{lb}", f"ci_hi_{lb}",
            "welch_z", f"converged_{la}", f"converged_{lb}", "fisher_p"]]  # fmt: skip
    print(f"| robot | physics | strategy | trials | {la} velocity (95% CI) "
          f"| {lb} velocity (95% CI) | z | converged {la} / {lb} | Fisher P |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    zs = []
    for key in cells:
        a, b = ta[key], tb[key]
        na, nb = int(a["n_trials"]), int(b["n_trials"])
        se = math.hypot(float(a["velocity_sd"]) / math.sqrt(na),
                        float(b["velocity_sd"]) / math.sqrt(nb))  # fmt: skip
        z = (float(a["velocity_mean"]) - float(b["velocity_mean"])) / se if se > 0 else 0.0
        zs.append(z)
        # a cell of random trials, or one without a landscape, has no convergence figures
        learner = key[2] != "random" and "" not in (a.get("n_converged", ""),
                                                    b.get("n_converged", ""))  # fmt: skip
        ca, cb = _converged(a, learner), _converged(b, learner)
        fp = float(stats.fisher_exact([[ca, na - ca], [cb, nb - cb]])[1]) if learner else None
        conv = f"{ca}/{na} / {cb}/{nb}" if learner else "-"
        print(f"| {' | '.join(key)} | {na} / {nb} | {_velocity(a)} | {_velocity(b)} | {z:+.2f} "
              f"| {conv} | {'-' if fp is None else f'{fp:.2f}'} |")  # fmt: skip
        out.append([
            *key, na, nb, a["velocity_mean"], a["velocity_ci_lo"], a["velocity_ci_hi"],
            b["velocity_mean"], b["velocity_ci_lo"], b["velocity_ci_hi"], f"{z:.3f}",
            "" if ca is None else ca, "" if cb is None else cb,
            "" if fp is None else f"{fp:.4f}"])  # fmt: skip
    zs = np.abs(np.array(zs))
    print(f"\n{len(cells)} cells: share abs z < 2 {np.mean(zs < 2):.0%}, max abs z {zs.max():.2f}")
    if args.out:
        with open(args.out, "w", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows(out)
        print(f"wrote {args.out}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    n = sub.add_parser("native")
    n.add_argument("robot")
    n.add_argument("--disable", default="")
    n.add_argument("--physics", default="realistic")
    n.add_argument("--repeats", type=int, default=8)
    n.add_argument("--periods", type=int, default=3)
    n.add_argument("--seed", type=int, default=1)
    n.add_argument("--processes", type=int, default=multiprocessing.cpu_count())
    n.add_argument("--out", required=True)
    c = sub.add_parser("compare")
    c.add_argument("files", nargs="+", help="LABEL=landscape.csv")
    c.add_argument("--repeats", type=int, default=8)
    c.add_argument("--se-floor", type=float, default=1e-4,
                   help="the smallest standard error a difference is measured in (m/s)")
    w = sub.add_parser("sweeps")
    w.add_argument("files", nargs=2, help="LABEL=summary.csv (of mjx-atron report)")
    w.add_argument("--physics", default="", help="only this preset's cells")
    w.add_argument("--out", default="", help="also write the table as CSV")
    args = p.parse_args(argv)
    {"native": native, "compare": compare, "sweeps": sweeps}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
