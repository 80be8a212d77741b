"""Batched-engine throughput: physics steps/s, periods/s and trial-hours per wall-hour by batch.

    python benchmarks/throughput.py --robots two-wheeler,quadrupedal --batches 1,64,1024 \
        [--physics realistic] [--periods 2] [--out results.json]

Each (robot, batch) compiles the same program the runner uses (init, then a chunk of `periods`
learning periods), times one call after compilation, and reports the run time apart from the
compile time. Native MuJoCo on all host cores (mujoco.rollout) is issue 4's comparison.
"""

import argparse
import json
import platform
import time

import jax
import numpy as np

from mjx_atron.model import build_robot
from mjx_atron.morphology import get_robot
from mjx_atron.runner import BatchRunner, stack_params, trial_key
from mjx_atron.trial import Trial, TrialConfig, strategy_params


def measure(robot_name, physics, batch, periods):
    morph = get_robot(robot_name)
    trial = Trial(build_robot(morph, physics), TrialConfig())
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * batch)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(batch))
    runner = BatchRunner(trial, periods)
    progress = runner.run(keys, params, 2, lambda c, r, p: None)
    run_s = progress.chunk_times[-1]  # the second call: warm
    steps = batch * periods * trial.period_steps
    return {
        "robot": robot_name,
        "modules": morph.n_modules,
        "physics": physics,
        "timestep": trial.dt,
        "batch": batch,
        "periods": periods,
        "compile_s": progress.compile_s,
        "run_s": run_s,
        "first_call_s": progress.chunk_times[0],
        "physics_steps_per_s": steps / run_s,
        "periods_per_s": batch * periods / run_s,
        "trial_hours_per_wall_hour": batch * periods * trial.config.period_s / run_s,
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--robots", default="two-wheeler,quadrupedal,walker")
    p.add_argument("--batches", default="1,16,256")
    p.add_argument("--physics", default="realistic")
    p.add_argument("--periods", type=int, default=2)
    p.add_argument("--out")
    args = p.parse_args()
    device = jax.devices()[0]
    rows = []
    print(f"device {device.platform}:{device.device_kind}, host {platform.node()}")
    print(
        f"{'robot':<14}{'batch':>7}{'steps/s':>14}{'periods/s':>11}{'trial-h/h':>11}"
        f"{'compile s':>10}"
    )
    for robot_name in args.robots.split(","):
        for batch in [int(b) for b in args.batches.split(",")]:
            r = measure(robot_name, args.physics, batch, args.periods)
            rows.append(r)
            print(
                f"{robot_name:<14}{batch:>7}{r['physics_steps_per_s']:>14,.0f}"
                f"{r['periods_per_s']:>11,.1f}{r['trial_hours_per_wall_hour']:>11,.0f}"
                f"{r['compile_s']:>10.1f}",
                flush=True,
            )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(
                {
                    "device": f"{device.platform}:{device.device_kind}",
                    "date": time.strftime("%Y-%m-%d"),
                    "results": rows,
                },
                f,
                indent=2,
            )


if __name__ == "__main__":
    main()
