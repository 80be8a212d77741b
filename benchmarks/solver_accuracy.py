"""Accuracy of solver iterations and time step against a fine reference (native MuJoCo, float64).

    python benchmarks/solver_accuracy.py [--out FILE.json]

For fixed gaits, the velocity over periods 2-3 with each (time step, Newton iterations,
line-search iterations), relative to 1 ms steps with 50 iterations.
"""

import argparse
import dataclasses
import json

import numpy as np

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim import model
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim

GAITS = [("two-wheeler", "SLR"), ("quadrupedal", "RRLRSSSS"), ("walker", "SLSRLLSSRLRS")]
VARIANTS = [
    (0.001, 50, 50),
    (0.002, 50, 50),
    (0.005, 50, 50),
    (0.005, 6, 6),
    (0.005, 3, 4),
    (0.005, 2, 3),
    (0.005, 1, 2),
    (0.01, 6, 6),
    (0.01, 1, 2),
]


def velocity(robot_name, letters, dt, it, ls):
    preset = dataclasses.replace(
        model.PRESETS["realistic"], timestep=dt, iterations=it, ls_iterations=ls
    )
    morph = get_robot(robot_name)
    robot = model.Robot(morph, preset, model.build_mjcf(morph, preset))
    config = TrialConfig()
    sim = NativeSim(robot, config).settle()
    action = np.array(["SRL".index(c) for c in letters])
    c0, v = sim.data.subtree_com[0].copy(), []
    for _ in range(3):
        sim.run(action, config.period_steps(robot))
        c1 = sim.data.subtree_com[0].copy()
        v.append(np.linalg.norm(c1 - c0) / config.period_s)
        c0 = c1
    return float(np.mean(v[1:]))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out")
    args = p.parse_args()
    rows = []
    for robot_name, letters in GAITS:
        ref = None
        for dt, it, ls in VARIANTS:
            v = velocity(robot_name, letters, dt, it, ls)
            ref = v if ref is None else ref
            rows.append(
                {
                    "robot": robot_name,
                    "controller": letters,
                    "timestep": dt,
                    "iterations": it,
                    "ls_iterations": ls,
                    "velocity": v,
                    "error": v / ref - 1,
                }
            )
            print(
                f"{robot_name:<12} {letters:<13} dt {dt * 1000:4.0f} ms  iter {it:>2}/{ls:<2} "
                f"v {v:.4f} m/s  {100 * (v / ref - 1):+6.1f}%",
                flush=True,
            )
    if args.out:
        json.dump(rows, open(args.out, "w"), indent=2)


if __name__ == "__main__":
    main()
