"""`mjx-atron run`: one robot's trials, from request to run folder, with progress and summary."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjx_atron.morphology import Morphology

SUMMARY_MINUTES = 10.0  # the summary's "last minutes" (the paper's Fig. 4 uses minutes 50-60)


@dataclass(frozen=True)
class RunRequest:
    morph: Morphology
    trials: int = 10
    minutes: float = 60.0
    strategy: str = "accelerated"
    alpha: float = 0.1
    epsilon: float = 0.2
    seed: int = 0
    physics: str = "realistic"
    period_s: float = 7.0
    settle_s: float = 2.0
    reward: str = "3d"
    q_init: tuple[float, float, float] | None = None
    chunk_periods: int = 16
    out: Path = Path("run")

    @property
    def n_periods(self) -> int:
        return int(math.floor(self.minutes * 60.0 / self.period_s + 1e-9))

    def validate(self) -> None:
        from mjx_atron.cli import UsageError

        if self.n_periods < 1:
            raise UsageError(
                f"--minutes {self.minutes:g} is shorter than one {self.period_s:g} s period"
            )
        if not 0.0 < self.alpha <= 1.0:
            raise UsageError(f"alpha must be in (0, 1], not {self.alpha}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise UsageError(f"epsilon must be in [0, 1], not {self.epsilon}")


def summary_window(n_periods: int, period_s: float) -> tuple[int, float]:
    """(first period of the summary window, its length in minutes): the last 10 minutes, or the
    second half of a run shorter than 20 minutes.
    """
    minutes = n_periods * period_s / 60.0
    window = SUMMARY_MINUTES if minutes >= 2 * SUMMARY_MINUTES else minutes / 2
    k = max(1, int(round(window * 60.0 / period_s)))
    return max(0, n_periods - k), k * period_s / 60.0


class Bar:
    """A one-line progress bar on stderr (tqdm when it is there)."""

    def __init__(self, total: int, enabled: bool, desc: str):
        self.enabled = enabled
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=desc, unit="period", file=sys.stderr)
            except ImportError:
                pass
        self.total, self.done, self.desc = total, 0, desc

    def update(self, n: int, info: str) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            self.bar.set_postfix_str(info)
        elif self.enabled:
            print(f"{self.desc}: {self.done}/{self.total} periods, {info}", file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def execute_run(request: RunRequest, progress: bool = True):
    """Run the request and write its run folder; returns the loaded Run."""
    import jax

    from mjx_atron.model import build_robot
    from mjx_atron.results import RunWriter, create_run_folder, environment, load_run
    from mjx_atron.runner import BatchRunner, TrialSpec, plan_chunks, stack_params, trial_key
    from mjx_atron.trial import Trial, TrialConfig, strategy_params

    morph = request.morph
    robot = build_robot(morph, request.physics)
    config = TrialConfig(
        period_s=request.period_s, settle_s=request.settle_s, reward=request.reward
    )
    trial = Trial(robot, config)
    n_periods = request.n_periods
    n_chunks, chunk = plan_chunks(n_periods, request.chunk_periods)
    epsilon = 1.0 if request.strategy == "random" else request.epsilon  # recorded as in effect
    specs = [
        TrialSpec(
            i, morph.name, request.strategy, request.alpha, epsilon, request.seed, request.q_init
        )
        for i in range(request.trials)
    ]
    params = stack_params(
        [
            strategy_params(s.strategy, s.alpha, s.epsilon, morph.n_modules, morph.active, s.q_init)
            for s in specs
        ]
    )
    keys = jax.vmap(lambda i: trial_key(request.seed, i))(np.arange(request.trials))

    out = create_run_folder(request.out)
    meta = {
        "config": {
            "robot": morph.name,
            "morphology": morph.to_dict(),
            "physics": request.physics,
            "timestep": robot.preset.timestep,
            "period_s": request.period_s,
            "settle_s": request.settle_s,
            "reward": request.reward,
            "minutes": request.minutes,
            "n_periods": n_periods,
            "chunk_periods": chunk,
            "n_trials": request.trials,
            "strategy": request.strategy,
            "alpha": request.alpha,
            "epsilon": request.epsilon,
            "seed": request.seed,
            "q_init": list(request.q_init) if request.q_init else None,
            "command": " ".join(sys.argv),
        },
        "environment": environment(),
    }
    modules = [
        {
            "index": i,
            "name": m.name,
            "x": m.lattice[0],
            "y": m.lattice[1],
            "z": m.lattice[2],
            "axis": m.axis,
            "disabled": int(m.disabled),
        }
        for i, m in enumerate(morph.modules)
    ]
    writer = RunWriter(
        out,
        meta,
        [s.as_dict() for s in specs],
        modules,
        (request.trials, n_periods, morph.n_modules),
    )
    bar = Bar(n_periods, progress, f"{morph.name} x{request.trials}")
    runner = BatchRunner(trial, chunk)
    start = time.perf_counter()
    if progress:
        print(
            f"compiling {morph.name} ({morph.n_modules} modules, {request.trials} trials, "
            f"{request.physics} physics) ...",
            file=sys.stderr,
        )

    def on_chunk(c, record, prog):
        writer.add(c * chunk, record)
        done = min(n_periods, prog.periods_done)
        recent = writer.arrays["reward"][:, max(0, done - chunk) : done]
        bar.update(
            min(chunk, n_periods - c * chunk),
            f"{BatchRunner.steps_per_s(prog):,.0f} steps/s, "
            f"v={recent.mean() / request.period_s:.4f} m/s",
        )

    try:
        prog = runner.run(keys, params, n_chunks, on_chunk)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    steps_per_s = BatchRunner.steps_per_s(prog)
    first, window_min = summary_window(n_periods, request.period_s)
    velocity = writer.arrays["reward"][:, first:].mean(axis=1) / request.period_s
    writer.finish(
        timing={
            "wall_s": wall,
            "compile_s": prog.compile_s,
            "physics_steps": prog.physics_steps,
            "steps_per_s": steps_per_s,
            "simulated_s_per_trial": n_periods * request.period_s + request.settle_s,
        }
    )
    sd = velocity.std(ddof=1) if len(velocity) > 1 else 0.0
    print(
        f"{morph.name}, {request.strategy}, {request.trials} trials x {request.minutes:g} min: "
        f"mean velocity over the last {window_min:g} min {velocity.mean():.4f} m/s "
        f"(sd {sd:.4f}, min {velocity.min():.4f}, max {velocity.max():.4f})\n"
        f"wall time {wall:.1f} s (compile {prog.compile_s:.1f} s), "
        f"{steps_per_s:,.0f} physics steps/s, results in {out}"
    )
    return load_run(out)
