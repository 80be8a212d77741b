"""One group (a robot and physics preset, all its trials) run into its run folder: the
batched program, resume, the run.json record, budgets, the summary.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import jax
import numpy as np

from mjx_atron.batch.runner import BatchRunner, choose_lanes, plan_chunks, run_blocks
from mjx_atron.core.trial import Trial
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import Morphology
from mjx_atron.sim.physics import BudgetError
from mjx_atron.sim.presets import UNRECORDED_MOTOR_KV
from mjx_atron.study.progress import Bar, summary_velocity
from mjx_atron.study.reconfiguration import carried_learners
from mjx_atron.study.results import (
    RunFolderError,
    RunWriter,
    create_run_folder,
    environment,
    load_run,
    unstarted_run_folder,
    write_errors,
)
from mjx_atron.study.spec import spec_params, trial_keys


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
    carry_root: Path | None = None,
) -> GroupResult:
    """Run every trial of one robot and physics as one batched program into run folder `out`,
    or continue it from its last complete chunk with resume=True. size_to_memory=False keeps
    `lanes` as given (a part of a multi-process run, whose lanes were agreed beforehand).
    carry_root: the folder of the run folders that carried trials continue (reconfiguration.py).

    specs: TrialSpec per trial (their parameters may differ: one compiled program serves all).
    """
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
        too_wide = size_to_memory and not resume and jax.default_backend() != "cpu"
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

        compiling = lambda: bar.ticking(f"{morph.name}: compiling")  # noqa: E731
        carry = carried_learners(specs, morph.names, carry_root, config.period_s)
        prog = run_budgeted(runner, keys, params, n_periods, writer, on_chunk, out, resume,
                            compiling, carry)  # fmt: skip
        wall = time.perf_counter() - start
        return finish_group(
            writer, morph.name, config, bar, wall, prog.compile_s,
            BatchRunner.steps_per_s(prog), prog.physics_steps, already,
            **usage_record(runner),
        )  # fmt: skip


def run_budgeted(runner, keys, params, n_periods, writer, on_chunk, out, resume, compiling=None,
                 carry=None):  # fmt: skip
    """runner.run_blocks into `writer`; a step past the engine's budget (engine.BudgetError) in
    a folder this call started and wrote nothing to removes the folder, so that the same
    command with a larger budget can simply be run again.
    """
    try:
        return run_blocks(runner, keys, params, n_periods, writer, on_chunk,
                          compiling=compiling, carry=carry)  # fmt: skip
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
        engine=config.engine,
        motor_kv=robot.preset.motor_kv,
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


def group_result(folder: Path, period_s: float) -> GroupResult:
    """The GroupResult of a complete group folder, read back."""
    run = load_run(folder)
    velocity, window_min = summary_velocity(run.reward, period_s)
    t = run.meta.get("timing", {})
    steps_per_s = t.get("steps_per_s")
    return GroupResult(folder, t.get("wall_s", 0.0), t.get("compile_s") or 0.0,
                       float("nan") if steps_per_s is None else steps_per_s,
                       t.get("physics_steps", 0), velocity, window_min,
                       len(run.diverged_trials))  # fmt: skip


# what a run folder from before a config key was recorded ran: the jax engine, the servo gain
# both presets had then (a resume of such a folder on a changed preset is refused)
UNRECORDED = {"engine": "jax", "motor_kv": UNRECORDED_MOTOR_KV}


def resume_check(out: Path, meta: dict) -> dict | None:
    """The recorded run.json of a run to continue (None: nothing there yet, start afresh);
    raises RunFolderError when the folder holds something else than this request.
    """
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
    if pack and was and was.get("solve") == "blocks":
        raise RunFolderError(f"{out} was run packed with the block-wise factorization, which "
                             "this version no longer has; it cannot be resumed")  # fmt: skip
    if json.loads(json.dumps(pack)) != was:
        if was:
            members = ", ".join(was["members"])
            raise RunFolderError(f"{out} was run packed in one world with {members} (sweep "
                                 "--pack); resume the sweep with --pack")  # fmt: skip
        raise RunFolderError(f"{out} was run alone, not packed; resume it without --pack")
    for key, value in meta["config"].items():
        if key == "command":
            continue
        was = recorded["config"].get(key, UNRECORDED.get(key))
        if json.loads(json.dumps(was)) != json.loads(json.dumps(value)):
            hint = ""
            if key == "engine":
                hint = f" (--engine {was})"
            raise RunFolderError(
                f"{out} was started with {key}={was!r}, not {value!r}; "
                f"resume with the same settings{hint}"
            )
    return recorded
