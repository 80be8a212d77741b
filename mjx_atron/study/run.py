"""`mjx-atron run`: one robot's trials, from request to run folder, with progress and summary."""

from __future__ import annotations

import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjx_atron.core.defaults import PERIOD_S, REWARD, SETTLE_S
from mjx_atron.sim.morphology import Morphology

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
    period_s: float = PERIOD_S
    settle_s: float = SETTLE_S
    reward: str = REWARD
    q_init: tuple[float, float, float] | None = None
    chunk_periods: int = 16
    out: Path = Path("run")
    resume: bool = False
    lanes: int = 0  # trials per compiled block; 0: chosen for the device (runner.choose_lanes)
    engine: str = "jax"  # engine.ENGINES (the CLI resolves its default: engine.resolve)
    contacts: int = 0  # warp's contact budget a world (0: from the model)
    rows: int = 0  # warp's constraint-row budget a world (0: from the model)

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


def summary_velocity(reward: np.ndarray, period_s: float) -> tuple[np.ndarray, float]:
    """(mean velocity of every trial over the summary window, the window in minutes); NaN for
    a trial that diverged before the window.
    """
    first, window_min = summary_window(reward.shape[1], period_s)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: diverged trials
        return np.nanmean(reward[:, first:], axis=1) / period_s, window_min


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

    def __init__(self, total: int, enabled: bool, desc: str, unit: str = "period"):
        self.enabled = enabled
        self.bar = None
        self.unit = unit
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)
            except ImportError:
                pass
        self.total, self.done, self.desc = total, 0, desc

    def update(self, n: int, info: str) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            self.bar.set_postfix_str(info)
        elif self.enabled:
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s, {info}", file=sys.stderr)

    def note(self, message: str) -> None:
        """A line above the bar."""
        if self.bar is not None:
            self.bar.write(message, file=sys.stderr)
        elif self.enabled:
            print(message, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def module_rows(morph: Morphology) -> list[dict]:
    return [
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


@dataclass
class GroupResult:
    """What running one robot's batch gave: timings and the summary velocity per trial."""

    out: Path
    wall_s: float
    compile_s: float
    steps_per_s: float
    physics_steps: int
    velocity: np.ndarray  # (trials,) m/s over the summary window
    window_min: float
    n_diverged: int = 0

    def rates(self) -> dict:
        """compile_s and steps_per_s of the call, None if it ran no period (it only joined the
        chunks an earlier call wrote).
        """
        ran = self.physics_steps > 0
        return {"compile_s": self.compile_s if ran else None,
                "steps_per_s": self.steps_per_s if ran else None}  # fmt: skip


def execute_group(
    out: Path,
    morph: Morphology,
    physics: str,
    config,
    specs,
    n_periods: int,
    chunk_periods: int,
    meta: dict,
    bar: Bar,
    resume: bool = False,
    lanes: int = 0,
    size_to_memory: bool = True,
) -> GroupResult:
    """Run every trial of one robot and physics as one batched program into run folder `out`,
    or continue it from its last complete chunk with resume=True. size_to_memory=False keeps
    `lanes` as given (a part of a multi-process run, whose lanes were agreed beforehand).

    specs: TrialSpec per trial (their parameters may differ: one compiled program serves all).
    """
    import jax

    from mjx_atron.batch.runner import (
        BatchRunner,
        choose_lanes,
        plan_chunks,
        spec_params,
        trial_keys,
    )
    from mjx_atron.core.trial import Trial
    from mjx_atron.sim.model import build_robot
    from mjx_atron.study.results import RunWriter, create_run_folder, environment, write_errors

    robot = build_robot(morph, physics)
    trial = Trial(robot, config)
    _, chunk = plan_chunks(n_periods, chunk_periods)
    params = spec_params(specs, morph)
    keys = trial_keys(specs)
    meta = group_meta(meta, morph, robot, config, n_periods, chunk, len(specs), trial)
    trial_rows = [s.as_dict() for s in specs]
    recorded = resume_check(out, meta) if resume else None
    if recorded is None:
        create_run_folder(out, allow_empty=resume)
        lanes = choose_lanes(len(specs), jax.device_count(), jax.default_backend(), lanes)
    else:
        lanes = recorded["lanes"]  # the recorded block width: same programs, same numbers
    meta["environment"] = environment()
    resume = recorded is not None
    with write_errors(out):  # a failed write: one line, and what was written stays resumable
        writer = RunWriter(
            out,
            meta,
            trial_rows,
            module_rows(morph),
            (len(specs), n_periods, morph.n_modules),
            lanes=lanes,
            resume=resume,
        )
        already = writer.trial_periods_done()
        if already:
            bar.update(already, f"{morph.name}: resumed")
        runner = BatchRunner(trial, chunk, lanes)
        too_wide = size_to_memory and not resume and jax_backend() != "cpu"
        if too_wide:  # the block may be too wide for the device's memory
            fit = runner.memory_lanes(keys, params)
            if fit < lanes:
                bar.note(f"{morph.name}: {lanes} lanes do not fit the device's memory; using {fit}")
                runner = BatchRunner(trial, chunk, fit)
                writer.set_lanes(fit)
        start = time.perf_counter()

        def on_chunk(n_real, periods, prog):
            bar.update(
                n_real * periods, f"{morph.name}: {BatchRunner.steps_per_s(prog):,.0f} steps/s"
            )

        prog = run_budgeted(runner, keys, params, n_periods, writer, on_chunk, out, resume)
        wall = time.perf_counter() - start
        return finish_group(
            writer, morph.name, config, bar, wall, prog.compile_s,
            BatchRunner.steps_per_s(prog), prog.physics_steps, already,
            **usage_record(runner),
        )  # fmt: skip


def run_budgeted(runner, keys, params, n_periods, writer, on_chunk, out, resume):
    """runner.run_blocks into `writer`; a step past the engine's budget (engine.BudgetError) in
    a folder this call started and wrote nothing to removes the folder, so that the same
    command with a larger budget can simply be run again.
    """
    import shutil

    from mjx_atron.batch.runner import run_blocks
    from mjx_atron.sim.physics import BudgetError

    try:
        return run_blocks(runner, keys, params, n_periods, writer, on_chunk)
    except BudgetError as e:
        if resume or writer.trial_periods_done():
            raise BudgetError(f"{e}; the chunks written before are kept (the budget is part of "
                              "the run's settings: rerun with --force)") from None  # fmt: skip
        shutil.rmtree(out, ignore_errors=True)
        raise BudgetError(f"{e}; nothing was kept") from None


def usage_record(runner) -> dict:
    """run.json's record of what the engine's budgets were and what the steps used of them."""
    engine = runner.trial.engine
    if engine.budget is None:
        return {}
    contacts, rows = (int(v) for v in runner.peak_usage)
    return {"budget_use": {"peak_contacts_of_batch": contacts, "peak_rows_of_world": rows,
                           "worlds": runner.lanes}}  # fmt: skip


def group_meta(meta: dict, morph, robot, config, n_periods: int, chunk: int, n_trials: int,
               trial=None):  # fmt: skip
    """The run.json of one robot and physics: `meta` with the group's configuration added."""
    from mjx_atron.batch import small_cholesky

    meta = dict(meta)
    meta["config"] = dict(
        meta.get("config", {}),
        robot=morph.name,
        morphology=morph.to_dict(),
        physics=robot.preset.name,
        timestep=robot.preset.timestep,
        period_s=config.period_s,
        settle_s=config.settle_s,
        reward=config.reward,
        n_periods=n_periods,
        chunk_periods=chunk,
        n_trials=n_trials,
        factorization=small_cholesky.kernels(),  # float rounding differs: resume with the same
        engine=config.engine,
    )
    if trial is not None and trial.engine.budget is not None:
        meta["config"]["budget"] = trial.engine.budget.as_dict()
    return meta


def finish_group(
    writer,
    name: str,
    config,
    bar: Bar,
    wall: float,
    compile_s: float,
    steps_per_s: float,
    physics_steps: int,
    already: int,
    **extra,
) -> GroupResult:
    """Join a group's chunks into its complete run folder; its GroupResult."""  # fmt: skip
    arrays = writer.arrays()
    velocity, window_min = summary_velocity(arrays["reward"], config.period_s)
    diverged = np.flatnonzero(arrays["diverged"].any(axis=1))
    if len(diverged):
        bar.note(
            f"{name}: {len(diverged)} of {writer.n_trials} trials diverged (physics went "
            f"non-finite or exploded) and were frozen: trials {diverged[:10].tolist()}"
        )
    result = GroupResult(writer.path, wall, compile_s, steps_per_s, physics_steps, velocity,
                         window_min, len(diverged))  # fmt: skip
    writer.finish(
        arrays,
        diverged_trials=diverged.tolist(),
        timing={
            "wall_s": wall,
            **result.rates(),
            "physics_steps": physics_steps,
            "simulated_s_per_trial": writer.n_periods * config.period_s + config.settle_s,
            "resumed_from_trial_periods": already,
        }
        | extra,
    )
    return result


def run_group(*args, **kwargs) -> GroupResult:
    """execute_group in this process, or over every process of a jax.distributed cluster."""
    from mjx_atron.batch import cluster as distributed

    if distributed.process_count() > 1:
        return distributed.execute_group_parts(*args, **kwargs)
    return execute_group(*args, **kwargs)


def group_result(folder: Path, period_s: float) -> GroupResult:
    """The GroupResult of a complete group folder, read back."""
    from mjx_atron.study.results import load_run

    run = load_run(folder)
    velocity, window_min = summary_velocity(run.reward, period_s)
    t = run.meta.get("timing", {})
    steps_per_s = t.get("steps_per_s")
    return GroupResult(folder, t.get("wall_s", 0.0), t.get("compile_s") or 0.0,
                       float("nan") if steps_per_s is None else steps_per_s,
                       t.get("physics_steps", 0), velocity, window_min,
                       len(run.diverged_trials))  # fmt: skip


def jax_backend() -> str:
    import jax

    return jax.default_backend()


def resume_check(out: Path, meta: dict) -> dict | None:
    """The recorded run.json of a run to continue (None: nothing there yet, start afresh);
    raises RunFolderError when the folder holds something else than this request.
    """
    import json

    from mjx_atron.study.results import RunFolderError, unstarted_run_folder

    path = Path(out) / "run.json"
    if not path.is_file():
        if Path(out).exists() and not unstarted_run_folder(out):
            raise RunFolderError(f"{out} is not a run folder (no run.json); cannot --resume it")
        return None
    recorded = json.loads(path.read_text())
    if recorded.get("status") == "complete":
        raise RunFolderError(f"{out} is already complete; nothing to resume")
    if recorded.get("layout") == "parts":
        raise RunFolderError(
            f"{out} was started with {recorded.get('processes')} processes, not 1; resume it "
            "with the same --processes"
        )
    if recorded.get("layout") != "chunks":
        raise RunFolderError(f"{out} was written without chunk checkpoints; cannot resume it")
    pack, was = meta.get("pack"), recorded.get("pack")
    if pack and was and pack.get("members") == was.get("members") and pack != was:
        how = {None: "MJX's dense factorization", "blocks": "block-wise factorization"}
        raise RunFolderError(
            f"{out} was run packed with {how.get(was.get('solve'), was.get('solve'))}, not "
            f"{how.get(pack.get('solve'), pack.get('solve'))}; resume it the same way "
            f"(MJX_ATRON_BLOCK_SOLVE={1 if was.get('solve') == 'blocks' else 0})"
        )
    if json.loads(json.dumps(pack)) != was:
        if was:
            members = ", ".join(was["members"])
            raise RunFolderError(f"{out} was run packed in one world with {members} (sweep "
                                 "--pack); resume the sweep with --pack")  # fmt: skip
        raise RunFolderError(f"{out} was run alone, not packed; resume it without --pack")
    for key, value in meta["config"].items():
        if key == "command":
            continue
        was = recorded["config"].get(key, "jax" if key == "engine" else None)  # (before engines)
        if json.loads(json.dumps(was)) != json.loads(json.dumps(value)):
            hint = ""
            if key == "factorization":
                on = was == "small-kernels"
                hint = f" (MJX_ATRON_SMALL_CHOLESKY={int(on)})"
            if key == "engine":
                hint = f" (--engine {was})"
            raise RunFolderError(
                f"{out} was started with {key}={was!r}, not {value!r}; "
                f"resume with the same settings{hint}"
            )
    return recorded


def describe_velocity(v: np.ndarray) -> str:
    v = v[np.isfinite(v)]  # diverged trials have no velocity
    if len(v) == 0:
        return "no finite velocity (every trial diverged)"
    sd = v.std(ddof=1) if len(v) > 1 else 0.0
    return f"{v.mean():.4f} m/s (sd {sd:.4f}, min {v.min():.4f}, max {v.max():.4f})"


def execute_run(request: RunRequest, progress: bool = True):
    """Run the request and write its run folder; returns the loaded Run. In a cluster, process
    0 alone shows progress (of its own part) and prints the summary.
    """
    from mjx_atron.batch import cluster as distributed
    from mjx_atron.batch.runner import TrialSpec
    from mjx_atron.core.trial import TrialConfig
    from mjx_atron.study.results import command_line, load_run

    morph = request.morph
    config = TrialConfig(
        period_s=request.period_s, settle_s=request.settle_s, reward=request.reward,
        engine=request.engine, contacts=request.contacts, rows=request.rows,
    )  # fmt: skip
    epsilon = 1.0 if request.strategy == "random" else request.epsilon  # recorded as in effect
    specs = [
        TrialSpec(
            i,
            morph.name,
            request.strategy,
            request.alpha,
            epsilon,
            request.seed,
            request.q_init,
            0,
            request.physics,
        )
        for i in range(request.trials)
    ]
    meta = {
        "config": {
            "minutes": request.minutes,
            "strategy": request.strategy,
            "alpha": request.alpha,
            "epsilon": request.epsilon,
            "seed": request.seed,
            "q_init": list(request.q_init) if request.q_init else None,
            "command": command_line(),
        }
    }
    leader = distributed.is_leader()
    progress = progress and leader
    if progress:
        print(
            f"compiling {morph.name} ({morph.n_modules} modules, {request.trials} trials, "
            f"{request.physics} physics, engine {request.engine}) ...",
            file=sys.stderr,
        )
    bar = Bar(
        request.n_periods * request.trials, progress, f"{morph.name} x{request.trials}",
        "trial-period",
    )  # fmt: skip
    try:
        res = run_group(
            Path(request.out),
            morph,
            request.physics,
            config,
            specs,
            request.n_periods,
            request.chunk_periods,
            meta,
            bar,
            resume=request.resume,
            lanes=request.lanes,
        )
    finally:
        bar.close()
    if leader:
        print(
            f"{morph.name}, {request.strategy}, {request.trials} trials x {request.minutes:g} min: "
            f"mean velocity over the last {res.window_min:g} min "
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
