"""How long a sweep takes on this device: each batched program compiled and timed, then scaled."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import jax

from mjx_atron.batch.runner import BatchRunner, choose_lanes, plan_chunks, run_blocks
from mjx_atron.core.packed import PackedRobot, PackedTrial
from mjx_atron.core.trial import Trial
from mjx_atron.sim.model import build_robot
from mjx_atron.study.driver import GroupJob, group_job
from mjx_atron.study.pack import pack_inputs
from mjx_atron.study.spec import Sweep, spec_params, sweep_programs, trial_keys

# Chunks timed per round: the first carries the round's start (inputs put on the devices, the
# init program, whose dispatch is asynchronous, first-call costs); the second is a steady chunk.
TIMED_CHUNKS = 2


@dataclass(frozen=True)
class RoundTiming:
    """What one round (a block on each of some devices, run_blocks' unit) took (seconds)."""

    first_s: float  # from the compiled programs to the end of the round's first chunk
    chunk_s: float  # a steady chunk (the last one timed; the first when only one was)

    def seconds(self, chunks: int) -> float:
        """The round's wall time at `chunks` chunks: the first as timed, the others steady."""
        return self.first_s + (chunks - 1) * self.chunk_s


@dataclass(frozen=True)
class ProgramTiming:
    """What one program took on this device: its compile and each kind of round it runs."""

    compile_s: float  # building the robot and the inputs, and compiling init and chunk
    # (how many rounds, their timing): the full rounds (a block on every device) and a last
    # one of fewer blocks, timed on its own (on a CPU the devices share the cores, so a round
    # of fewer blocks is faster)
    rounds: tuple[tuple[int, RoundTiming], ...]


@dataclass(frozen=True)
class ProgramEstimate:
    """One batched program of a sweep: its shape as the real run would run it, its timing."""

    groups: list[str]  # one group, or the members of a pack
    trials: int  # the trials of all its groups
    lanes: int  # trials (worlds of a pack) per compiled block
    chunks: int  # chunks of periods per round
    chunk_periods: int
    period_s: float
    timing: ProgramTiming

    @property
    def name(self) -> str:
        return "+".join(self.groups)

    @property
    def s_per_simulated_minute(self) -> float:
        """Wall seconds (compile apart) to take every trial one simulated minute further."""
        chunk_s = sum(n * r.chunk_s for n, r in self.timing.rounds)
        return chunk_s * 60.0 / (self.chunk_periods * self.period_s)

    @property
    def total_s(self) -> float:
        return extrapolate(self.timing, self.chunks)


def extrapolate(timing: ProgramTiming, chunks: int) -> float:
    """A program's wall time: one compile, then every round as long as its timed kind at
    `chunks` chunks (RoundTiming.seconds).
    """
    return timing.compile_s + sum(n * r.seconds(chunks) for n, r in timing.rounds)


@dataclass(frozen=True)
class SweepEstimate:
    device: str
    programs: list[ProgramEstimate]
    measured_s: float  # what measuring took

    @property
    def total_s(self) -> float:
        return sum(p.total_s for p in self.programs)


class DiscardingWriter:
    """run_blocks' writer for a timed round: every block starts at period 0, nothing is kept."""

    def __init__(self, n_trials: int, lanes: int):
        self.n_trials, self.lanes = n_trials, lanes

    def periods_done(self, block: int) -> int:
        return 0

    def block_trials(self, block: int) -> tuple[int, int]:
        return block * self.lanes, min(self.n_trials, (block + 1) * self.lanes)

    def add_chunk(self, block: int, start: int, records, checkpoint) -> None:
        pass


def device_name() -> str:
    """The devices of this process, as `NVIDIA H100 80GB HBM3 (gpu) x1` or `cpu x2`."""
    d = jax.local_devices()[0]
    kind = d.device_kind if d.device_kind == d.platform else f"{d.device_kind} ({d.platform})"
    return f"{kind} x{len(jax.local_devices())}"


def job_program(job: GroupJob) -> tuple[Trial | PackedTrial, jax.Array, object, int]:
    """(trial, keys, params, lanes) of a job's program, built as execute_group and
    execute_pack build it: a pack's blocks are of worlds, one trial of every member each.
    """
    backend = jax.default_backend()
    if len(job.morphs) > 1:
        packed = PackedRobot.build([build_robot(m, job.physics) for m in job.morphs])
        keys, params = pack_inputs(job.morphs, job.specs)
        lanes = choose_lanes(len(job.specs[0]), 1, backend, job.lanes)
        return PackedTrial(packed, job.config), keys, params, lanes
    (specs,), (morph,) = job.specs, job.morphs
    trial = Trial(build_robot(morph, job.physics), job.config)
    lanes = choose_lanes(len(specs), jax.device_count(), backend, job.lanes)
    return trial, trial_keys(specs), spec_params(specs, morph), lanes


def rows(tree, trials: slice):
    """The trials' rows of every array of a pytree (keys, a block's parameters)."""
    return jax.tree.map(lambda x: x[trials], tree)


def time_round(runner: BatchRunner, keys, params, periods: int) -> tuple[float, RoundTiming]:
    """(compile s, timing) of one round of these trials (at most a block a device) run by
    run_blocks for `periods`, nothing kept; the compile is of devices not compiled for yet.
    """
    walls = []  # run_blocks' wall time (its compile included) at the end of each chunk
    compiled_before = runner.compile_s
    progress = run_blocks(runner, keys, params, periods,
                          DiscardingWriter(keys.shape[0], runner.lanes),
                          lambda n, done, p: walls.append(p.wall_s))  # fmt: skip
    compile_s = progress.compile_s - compiled_before
    return compile_s, RoundTiming(walls[0] - compile_s, progress.chunk_times[-1])


def time_job(job: GroupJob) -> ProgramEstimate:
    """Compile the job's program and run each kind of its rounds (one block per device, as
    run_blocks runs them: every device's, and a last one of fewer blocks) for up to
    TIMED_CHUNKS chunks; the rest is extrapolated. The run's writes to its folder are not
    timed (nothing is written).
    """
    start = time.perf_counter()
    trial, keys, params, lanes = job_program(job)
    _, chunk = plan_chunks(job.n_periods, job.chunk_periods)
    runner = BatchRunner(trial, chunk, lanes)
    if jax.default_backend() != "cpu":  # as the real run: a block too wide for memory narrows
        fit = runner.memory_lanes(keys, params)
        if fit < lanes:
            runner, lanes = BatchRunner(trial, chunk, fit), fit
    compile_s = time.perf_counter() - start  # building the trial and inputs, a memory sizing
    chunks = math.ceil(job.n_periods / chunk)
    periods = min(TIMED_CHUNKS, chunks) * chunk
    n_blocks, n_devices = -(-keys.shape[0] // lanes), len(runner.devices)
    full, rest = divmod(n_blocks, n_devices)
    # (rounds, first block, blocks a round): the full rounds, timed on the first blocks' trials,
    # and the last round, timed on its own trials
    kinds = [(full, 0, n_devices)] if full else []
    if rest:
        kinds.append((1, full * n_devices, rest))
    rounds = []
    for count, first_block, blocks in kinds:
        trials = slice(first_block * lanes, (first_block + blocks) * lanes)
        compiled, timing = time_round(runner, rows(keys, trials), rows(params, trials), periods)
        compile_s += compiled
        rounds.append((count, timing))
    groups = [Path(o).name for o in job.outs]
    return ProgramEstimate(groups, job.n_trials, lanes, chunks, chunk, job.config.period_s,
                           ProgramTiming(compile_s, tuple(rounds)))  # fmt: skip


def estimate_sweep(
    sweep: Sweep,
    lanes: int = 0,
    pack: int = 0,
    on_program: Callable[[ProgramEstimate], None] | None = None,
) -> SweepEstimate:
    """Time every batched program of the sweep on this device, as `execute_sweep(sweep, ...,
    lanes=lanes, pack=pack)` would run it (sweep.engine resolved), writing nothing;
    on_program(estimate) after each.
    """
    start = time.perf_counter()
    groups = sweep.groups()
    out = []
    for members in sweep_programs(sweep, pack):
        # the run folders are only the jobs' names here: nothing is written
        job = group_job(sweep, [groups[m] for m in members], [Path(m) for m in members], {},
                        lanes=lanes)  # fmt: skip
        out.append(time_job(job))
        if on_program is not None:
            on_program(out[-1])
    return SweepEstimate(device_name(), out, time.perf_counter() - start)
