"""Two sweep folders of the same sweep file, cell by cell: the late velocity of each, Welch's z.

For every group complete in both folders (optionally of one physics preset) and every strategy in
it, the mean velocity of each trial over the minutes FROM-TO (default 50-60), their means in
both folders, the ratio and Welch's z of the difference. No landscapes are needed (unlike
engine_equivalence.py sweeps, which compares two reports' convergence too): it reads the run
folders alone, so it serves folders run with different physics or code as well as engines.

    python benchmarks/compare_folders.py kv10=runs/paper-a kv50=runs/paper-b --physics ussr2008
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from mjx_atron.study.results import load_run


def late_velocity(run, start_min: float, end_min: float) -> np.ndarray:
    """Per trial, m/s over the periods that end within (start_min, end_min]."""
    t = run.time_s if run.time_s.ndim == 1 else run.time_s[0]
    window = (t > start_min * 60) & (t <= end_min * 60)
    if not window.any():
        raise SystemExit(f"{run.path}: no period ends within minutes {start_min}-{end_min}")
    return run.reward[:, window].mean(axis=1) / run.period_s


def rows(a: Path, b: Path, physics: str, start_min: float, end_min: float):
    groups_a = json.loads((a / "sweep.json").read_text())["groups"]
    groups_b = json.loads((b / "sweep.json").read_text())["groups"]
    for g in groups_a:
        if g not in groups_b or (physics and not g.endswith(f"__{physics}")):
            continue
        if not all(f["status"] == "complete" for f in (groups_a[g], groups_b[g])):
            continue  # (only complete groups: their trials have every period)
        ra, rb = load_run(a / "groups" / g), load_run(b / "groups" / g)
        va, vb = late_velocity(ra, start_min, end_min), late_velocity(rb, start_min, end_min)
        sa = np.array([str(t.get("strategy")) for t in ra.trials])
        sb = np.array([str(t.get("strategy")) for t in rb.trials])
        for s in dict.fromkeys(sa):
            x, y = va[sa == s], vb[sb == s]
            se = math.sqrt(x.var(ddof=1) / len(x) + y.var(ddof=1) / len(y))
            yield {"group": g, "strategy": s, "trials_a": len(x), "trials_b": len(y),
                   "velocity_a": x.mean(), "velocity_b": y.mean(),
                   "ratio": y.mean() / x.mean(), "z": (y.mean() - x.mean()) / se}  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", help="NAME=FOLDER, the first sweep folder")
    p.add_argument("b", help="NAME=FOLDER, the second")
    p.add_argument("--physics", default="", help="only this preset's groups")
    p.add_argument("--minutes", default="50-60", help="the window, FROM-TO")
    p.add_argument("--out", type=Path, help="also write the table as CSV")
    args = p.parse_args(argv)
    (na, fa), (nb, fb) = (x.split("=", 1) for x in (args.a, args.b))
    start, end = (float(m) for m in args.minutes.split("-"))
    table = list(rows(Path(fa), Path(fb), args.physics, start, end))
    print(f"| group | strategy | trials | {na} m/s | {nb} m/s | {nb} / {na} | z |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in table:
        print(f"| {r['group']} | {r['strategy']} | {r['trials_a']} | {r['velocity_a']:.4f} | "
              f"{r['velocity_b']:.4f} | {r['ratio']:.2f} | {r['z']:.1f} |")  # fmt: skip
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(table[0]))
            w.writeheader()
            for r in table:
                w.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
