"""Several robots of one physics preset run packed in one world per trial, each into its own
run folder (core/packed.py has the world).
"""

from __future__ import annotations

import time
from pathlib import Path

import jax

from mjx_atron.batch.runner import BatchRunner, choose_lanes, pad_lanes, plan_chunks, run_blocks
from mjx_atron.core.packed import PackedRobot, PackedTrial
from mjx_atron.sim.model import build_robot
from mjx_atron.study.group import (
    finish_group,
    group_meta,
    group_result,
    module_rows,
    resume_check,
    usage_record,
)
from mjx_atron.study.results import (
    MANIFEST,
    RunFolderError,
    RunWriter,
    create_run_folder,
    environment,
    run_complete,
    write_errors,
)
from mjx_atron.study.spec import pack_order, spec_params, trial_keys


class PackWriter:
    """run_blocks' writer for a pack: each member's records go to its own run folder (a
    RunWriter each); the world's checkpoint goes to member 0's, the member with the most trials
    (so it has every block), written last, so that it never runs ahead of another member.
    """

    def __init__(self, writers):
        self.writers = writers
        self.lanes = writers[0].lanes
        self.n_blocks = writers[0].n_blocks

    def _of(self, block: int):
        return [(r, w) for r, w in enumerate(self.writers) if block < w.n_blocks]

    def periods_done(self, block: int) -> int:
        return min(w.periods_done(block) for _, w in self._of(block))

    def checkpoint_path(self, block: int):
        return self.writers[0].checkpoint_path(block)

    def block_trials(self, block: int) -> tuple[int, int]:
        """(0, real trials of all members in the block): run_blocks counts trials with it."""
        return 0, sum(b - a for _, w in self._of(block) for a, b in [w.block_trials(block)])

    def add_chunk(self, block: int, start: int, records, checkpoint) -> None:
        for r, w in reversed(self._of(block)):
            if w.periods_done(block) <= start:  # a member past it already: killed mid-write
                w.add_chunk(block, start, records[r], checkpoint if r == 0 else {})


def pack_inputs(morphs, specs) -> tuple[jax.Array, tuple]:
    """A pack's trial keys, (worlds, members), and its members' parameters, one stack each:
    world w holds trial w of every member (a member with fewer trials: its last one again).
    """
    n_worlds = len(specs[0])  # (the members come most trials first)
    keys, params = [], []
    for s, morph in zip(specs, morphs, strict=True):
        k, p = pad_lanes(trial_keys(s), spec_params(s, morph), n_worlds)
        keys.append(k)
        params.append(p)
    return jax.numpy.stack(keys, axis=1), tuple(params)


def execute_pack(
    outs,
    morphs,
    physics: str,
    config,
    specs,
    n_periods: int,
    chunk_periods: int,
    metas,
    bar,
    resume: bool = False,
    lanes: int = 0,
) -> list:
    """Run the trials of several robots (one physics) packed into one world per trial, each
    robot's into its own run folder (as `run.execute_group` would write it), or continue them
    with resume=True. outs, morphs, specs (TrialSpec lists) and metas: one per robot, in the
    world's order (`pack_order`). Returns a GroupResult per robot.
    """  # fmt: skip
    counts = [len(s) for s in specs]
    if pack_order(counts) != list(range(len(counts))):
        raise ValueError("a pack's members must come most trials first (pack_order)")
    robots = [build_robot(m, physics) for m in morphs]
    packed = PackedRobot.build(robots)
    trial = PackedTrial(packed, config)
    _, chunk = plan_chunks(n_periods, chunk_periods)
    names = [Path(o).name for o in outs]
    metas = [
        group_meta(m, morph, robot, config, n_periods, chunk, n, trial)
        | {"pack": {"members": names, "index": r}}
        for r, (m, morph, robot, n) in enumerate(zip(metas, morphs, robots, counts, strict=True))
    ]
    done = [run_complete(o) for o in outs]
    if any(done):  # killed while finishing (members finish last to first): finish the rest
        results = []
        for o, m, d, morph in zip(outs, metas, done, morphs, strict=True):
            if not d:
                rec = resume_check(Path(o), m)
                shape = (m["config"]["n_trials"], n_periods, morph.n_modules)
                w = RunWriter(Path(o), m | {"environment": environment()}, [], [], shape,
                              lanes=rec["lanes"], resume=True)  # fmt: skip
                if any(w.periods_done(b) < n_periods for b in range(w.n_blocks)):
                    raise RunFolderError(
                        f"{o}: its pack is part complete, part not; cannot resume it"
                    )
                finish_group(w, morph.name, config, bar, 0.0, 0.0, float("nan"), 0, 0)
            results.append(group_result(Path(o), config.period_s))
            bar.update(len(results[-1].velocity) * n_periods, f"{Path(o).name}: complete, kept")
        return results
    n_worlds = counts[0]
    recorded = [resume_check(Path(o), m) if resume else None for o, m in
                zip(outs, metas, strict=True)]  # fmt: skip
    started = [r for r in recorded if r is not None]
    # Killed while its members' folders were being started (before any chunk, so before any
    # manifest.json): the others start now, in the lanes the started ones recorded.
    if (
        started
        and len(started) != len(outs)
        and (
            any((Path(o) / MANIFEST).is_file() for o in outs)
            or len({r["lanes"] for r in started}) > 1
        )
    ):
        raise RunFolderError(f"{outs[0]}: only some members of its pack were started; cannot "
                             "resume the pack")  # fmt: skip
    if started:
        lanes = started[0]["lanes"]
    else:
        for o in outs:
            create_run_folder(Path(o), allow_empty=resume)
        lanes = choose_lanes(n_worlds, 1, jax.default_backend(), lanes)
    keys, params = pack_inputs(morphs, specs)
    env = environment()
    with write_errors(Path(outs[0])):
        writers = [
            RunWriter(
                Path(o),
                m | {"environment": env},
                [x.as_dict() for x in s],
                module_rows(morph),
                (len(s), n_periods, morph.n_modules),
                lanes=lanes,
                resume=bool(started),
            )  # fmt: skip
            for o, m, s, morph in zip(outs, metas, specs, morphs, strict=True)
        ]
        writer = PackWriter(writers)
        already = sum(w.trial_periods_done() for w in writers)
        if already:
            bar.update(already, "pack: resumed")
        runner = BatchRunner(trial, chunk, lanes)
        if not started and jax.default_backend() != "cpu":
            fit = runner.memory_lanes(keys, params)
            if fit < lanes:
                bar.note(f"pack: {lanes} lanes do not fit the device's memory; using {fit}")
                runner = BatchRunner(trial, chunk, fit)
                for w in writers:
                    w.set_lanes(fit)
                writer = PackWriter(writers)
        start = time.perf_counter()

        def on_chunk(n_real, periods, prog):
            bar.update(n_real * periods, f"pack of {len(outs)}: "
                       f"{BatchRunner.steps_per_s(prog):,.0f} trial-steps/s")  # fmt: skip

        compiling = lambda: bar.ticking(f"pack of {len(outs)}: compiling")  # noqa: E731
        prog = run_blocks(runner, keys, params, n_periods, writer, on_chunk, compiling=compiling)
        wall = time.perf_counter() - start
        rate = BatchRunner.steps_per_s(prog)
        results = [None] * len(outs)
        pack = {"members": names, "worlds": n_worlds,
                "world_steps_per_s": rate * n_worlds / sum(counts) if prog.physics_steps
                else None}  # fmt: skip
        for r in reversed(range(len(outs))):  # member 0, holding the checkpoints, last
            share = prog.physics_steps * counts[r] // sum(counts)  # its trials' part
            results[r] = finish_group(writers[r], morphs[r].name, config, bar, wall,
                                      prog.compile_s, rate, share, already, pack=pack,
                                      **usage_record(runner))  # fmt: skip
        return results
