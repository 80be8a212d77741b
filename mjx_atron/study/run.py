"""`mjx-atron run`: one robot's trials as a one-cell sweep, through the group driver, into one
run folder, with progress and a summary.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mjx_atron.batch import cluster
from mjx_atron.study.driver import group_job, run_group
from mjx_atron.study.progress import Bar, describe_velocity, window_text
from mjx_atron.study.results import command_line, load_run
from mjx_atron.study.spec import RunRequest, extra_config


def execute_run(request: RunRequest, progress: bool = True):
    """Run the request and write its run folder; returns the loaded Run. In a cluster, process
    0 alone shows progress (of its own part) and prints the summary.
    """
    sweep = request.as_sweep()
    (cell,) = sweep.cells
    meta = {
        "config": {
            "minutes": request.minutes,
            "strategy": request.strategy,
            "alpha": request.alpha,
            "epsilon": request.epsilon,
            "seed": request.seed,
            "q_init": list(request.q_init) if request.q_init else None,
            **extra_config(cell),
            "command": command_line(),
        }
    }
    job = group_job(sweep, [[cell]], [Path(request.out)], meta, request.resume, request.lanes)
    morph = job.morphs[0]
    leader = cluster.is_leader()
    progress = progress and leader
    if progress:
        print(
            f"compiling {morph.name} ({morph.n_modules} modules, {request.trials} trials, "
            f"{request.physics} physics, engine {job.config.engine}) ...",
            file=sys.stderr,
        )
    bar = Bar(sweep.n_periods * request.trials, progress, f"{morph.name} x{request.trials}",
              "trial-period")  # fmt: skip
    try:
        (res,) = run_group(job, bar)
    finally:
        bar.close()
    if leader:
        print(
            f"{morph.name}, {request.strategy}, {request.trials} trials x {request.minutes:g} min: "
            f"mean velocity over {window_text(sweep.n_periods, sweep.period_s)} "
            f"{describe_velocity(res.velocity)}\n"
            f"wall time {res.wall_s:.1f} s "
            + (
                f"(compile {res.compile_s:.1f} s), {res.steps_per_s:,.0f} physics steps/s, "
                if res.physics_steps
                else "(every period was run by an earlier call), "
            )
            + f"{res.n_diverged} diverged trials, "
            f"results in {res.out}"
        )
    return load_run(res.out)
