"""Physics steps/s against Newton solver iterations and line-search iterations (and shape).

    python benchmarks/solver_speed.py --robot quadrupedal --batch 4096 --variants 6:6,2:3,1:2

Each variant rebuilds the model with those iterations and times one learning period for the
whole batch after compilation, the same program as the runner's chunk of one period.
"""

import argparse
import dataclasses
import json
import time

import jax
import numpy as np

from mjx_atron.batch.runner import BatchRunner
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim import model
from mjx_atron.sim.morphology import get_robot


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="quadrupedal")
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--physics", default="realistic")
    p.add_argument("--variants", default="6:6,3:4,2:3,1:2")
    p.add_argument("--shape", default="dome")
    p.add_argument("--out")
    args = p.parse_args()
    morph = get_robot(args.robot)
    base = model.PRESETS[args.physics]
    rows = []
    dev = jax.devices()[0]
    print(f"device {dev.platform}:{dev.device_kind}, {args.robot}, batch {args.batch}")
    for v in args.variants.split(","):
        it, ls = (int(x) for x in v.split(":"))
        preset = dataclasses.replace(base, iterations=it, ls_iterations=ls)
        robot = model.Robot(morph, preset, model.build_mjcf(morph, preset, args.shape))
        trial = Trial(robot, TrialConfig())
        params = stack_params(
            [strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * args.batch
        )
        keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(args.batch))
        prog = BatchRunner(trial, 1).run(keys, params, 2, lambda c, r, p: None)
        sps = args.batch * trial.period_steps / prog.chunk_times[-1]
        rows.append(
            {
                "iterations": it,
                "ls_iterations": ls,
                "steps_per_s": sps,
                "compile_s": prog.compile_s,
                "shape": args.shape,
            }
        )
        print(
            f"iterations {it} ls {ls}: {sps:,.0f} steps/s (compile {prog.compile_s:.1f} s)",
            flush=True,
        )
    if args.out:
        json.dump(
            {
                "device": f"{dev.platform}:{dev.device_kind}",
                "robot": args.robot,
                "batch": args.batch,
                "date": time.strftime("%Y-%m-%d"),
                "rows": rows,
            },
            open(args.out, "w"),
            indent=2,
        )


if __name__ == "__main__":
    main()
