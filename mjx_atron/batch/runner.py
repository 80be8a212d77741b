"""Run many trials of one robot as one batched program: vmap over trials, chunks of periods."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.batch import programs, stopping
from mjx_atron.core import learner
from mjx_atron.core.trial import PeriodRecord, Trial


def plan_chunks(n_periods: int, chunk_periods: int) -> tuple[int, int]:
    """(number of chunks, periods per chunk): equal chunks, at most chunk_periods, covering n."""
    n_chunks = max(1, math.ceil(n_periods / max(1, chunk_periods)))
    return n_chunks, math.ceil(n_periods / n_chunks)


CPU_LANES = 8  # trials per compiled block on a CPU: results were measured position-invariant
MAX_GPU_LANES = 4096  # the widest block on a GPU (benchmarks/README.md: where steps/s flatten)


def choose_lanes(n_trials: int, n_devices: int, platform: str, requested: int = 0) -> int:
    """Trials per compiled block (per device). Fixed on a CPU, so that a trial's result does not
    depend on how many trials share its run; on a GPU as wide as the trials need, up to
    MAX_GPU_LANES (a memory cap applies in `BatchRunner.memory_lanes`).
    """
    if requested:
        return requested
    if platform == "cpu":
        return CPU_LANES
    per_device = -(-n_trials // max(1, n_devices))
    return min(MAX_GPU_LANES, -(-per_device // 64) * 64)


MEMORY_FRACTION = 0.7  # of a device's memory for one block's program (XLA needs room too)


def program_bytes(compiled) -> int:
    """Device memory a compiled program needs: arguments, outputs and temporaries."""
    m = compiled.memory_analysis()
    if m is None:
        return 0
    return m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes


def lanes_that_fit(need_bytes: int, lanes: int, limit_bytes: int) -> int:
    """The widest block, at most `lanes`, of a program that needs need_bytes at `lanes` lanes
    within MEMORY_FRACTION of limit_bytes: a multiple of 8 where one fits, else what fits (>= 1).
    """
    fit = int(MEMORY_FRACTION * limit_bytes // (need_bytes / lanes))
    return lanes if fit >= lanes else max(1, fit // 8 * 8 or fit)


def state_to_arrays(state) -> dict[str, np.ndarray]:
    """A (batched) TrialState as named host arrays for a checkpoint file (keys as key data)."""
    out = {}
    for i, x in enumerate(jax.tree.leaves(state)):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            x = jax.random.key_data(x)
        out[f"leaf{i:04d}"] = np.asarray(x)
    return out


def state_from_arrays(template, arrays: list[dict[str, np.ndarray]]):
    """Join the checkpoints of several blocks (in order) into one state shaped like template."""
    leaves, treedef = jax.tree.flatten(template)
    joined = []
    for i, t in enumerate(leaves):
        a = np.concatenate([blk[f"leaf{i:04d}"] for blk in arrays])
        if jnp.issubdtype(t.dtype, jax.dtypes.prng_key):
            a = jax.random.wrap_key_data(a)
        joined.append(a)
    return jax.tree.unflatten(treedef, joined)


@dataclass
class Progress:
    periods_done: int = 0
    wall_s: float = 0.0
    compile_s: float = 0.0
    physics_steps: int = 0
    chunk_times: list[float] = field(default_factory=list)


class BatchRunner:
    """Compiles init and one chunk of periods for blocks of `lanes` trials and drives them, one
    block per device at a time (blocks dispatched to all devices at once, run concurrently).

    Every device runs the same one-device [lanes] program, so a trial's numbers do not depend on
    the number of devices. (A jax.sharding SPMD program over the devices was not bit-identical to
    the one-device program on CPU, and shard_map crashed XLA's CPU compiler: docs/design.md.)
    """

    def __init__(self, trial: Trial, chunk_periods: int, lanes: int = 0, devices=None):
        self.trial = trial
        self.chunk_periods = chunk_periods
        self.lanes = lanes
        self.devices = list(devices or jax.local_devices())
        platform = self.devices[0].platform
        self.exported = trial.engine.exportable and programs.exported_on(platform)
        self._compiled: dict[int, tuple] = {}
        self._carry = None
        self.compile_s = 0.0
        self.peak_usage = np.zeros(2, np.int64)  # of every chunk run so far (engine.usage)

    def put(self, tree, device: int):
        return jax.device_put(tree, self.devices[device])

    def programs(self, keys, params, device: int = 0):
        """(init, chunk, state shape) compiled for one block on `device` (ahead of time, timed).
        keys and params must already be on that device.
        """
        if device not in self._compiled:
            t = time.perf_counter()
            trial = self.trial.sized(keys.shape[0])
            chunk_periods = self.chunk_periods

            def chunk(state, params):
                return jax.lax.scan(lambda s, _: trial.step(s, params), state, None, chunk_periods)

            sharding = jax.sharding.SingleDeviceSharding(self.devices[device])
            on_device = lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding)  # noqa: E731
            identity = trial.fingerprint()
            options = trial.engine.compiler_options if self.devices[0].platform == "gpu" else {}
            init, state = programs.compiled("trial-init", identity, jax.vmap(trial.init),
                                            (keys, params), export=self.exported,
                                            compiler_options=options)  # fmt: skip
            state = jax.tree.map(on_device, state)
            chunk, _ = programs.compiled(
                "trial-chunk", f"{identity}|{self.chunk_periods}", jax.vmap(chunk),
                (state, params), donate_argnums=(0,), export=self.exported,
                compiler_options=options,
            )  # fmt: skip
            self._compiled[device] = (init, chunk, state)
            self.compile_s += time.perf_counter() - t
        return self._compiled[device]

    def carried(self, state, trained: learner.LearnerState, source):
        """A block's initial state with each trial's learner continuing from trained (a batch of
        another morphology's learners) module by module (learner.carry_over; source (lanes, M)).
        """
        if self._carry is None:
            def carry(s, t, src):
                return s.replace(learner=learner.carry_over(t, src, s.learner))

            self._carry = jax.jit(jax.vmap(carry))
        return self._carry(state, trained, source)

    def check_usage(self, records) -> None:
        """Keep the peak budget use of chunk records (PeriodRecords or tuples of them, as host
        arrays) and raise engine.BudgetError where a step went past the engine's budget.
        """
        for record in records if isinstance(records, tuple | list) else [records]:
            usage = np.asarray(record.usage).reshape(-1, 2).max(axis=0)
            self.peak_usage = np.maximum(self.peak_usage, usage)
            self.trial.engine.check(usage, int(np.shape(record.usage)[0]))

    def memory_lanes(self, keys, params, limit_bytes: int | None = None) -> int:
        """The widest block (at most self.lanes) whose compiled program fits MEMORY_FRACTION of
        the device's memory, from the memory analysis of the program compiled at self.lanes
        (memory is close to linear in the lanes). Devices without memory stats (CPU): lanes.
        """
        stats = self.devices[0].memory_stats() or {}
        limit = limit_bytes or stats.get("bytes_limit")
        if not limit:
            return self.lanes
        k, p = pad_lanes(keys[: self.lanes], jax.tree.map(lambda x: x[: self.lanes], params),
                         self.lanes)  # fmt: skip
        init, chunk, _ = self.programs(self.put(k, 0), self.put(p, 0), 0)
        return lanes_that_fit(max(program_bytes(init), program_bytes(chunk)), self.lanes, limit)

    def run(
        self,
        keys: jax.Array,
        params: learner.LearnerParams,
        n_chunks: int,
        on_chunk: Callable[[int, PeriodRecord, Progress], None],
    ) -> Progress:
        """Run n_chunks chunks of one batch (benchmarks; the run folder uses run_blocks)."""
        progress = Progress()
        n_trials = keys.shape[0]
        t0 = time.perf_counter()
        init, chunk, _ = self.programs(keys, params, 0)
        progress.compile_s = self.compile_s
        state = init(keys, params)
        steps_per_chunk = n_trials * self.chunk_periods * self.trial.period_steps
        for c in range(n_chunks):
            t = time.perf_counter()
            state, record = chunk(state, params)
            record = jax.device_get(record)
            progress.chunk_times.append(time.perf_counter() - t)
            self.check_usage(record)
            progress.periods_done += self.chunk_periods
            progress.physics_steps += steps_per_chunk
            progress.wall_s = time.perf_counter() - t0
            on_chunk(c, record, progress)
        return progress

    @staticmethod
    def steps_per_s(progress: Progress) -> float:
        """Physics steps per second of the compiled chunks (compilation excluded)."""
        run_s = sum(progress.chunk_times)
        return progress.physics_steps / run_s if run_s > 0 else float("nan")


def pad_lanes(keys: jax.Array, params, n_lanes: int):
    """Fill a block up to n_lanes with copies of its last trial (their results are dropped)."""
    n = keys.shape[0]
    if n == n_lanes:
        return keys, params
    idx = np.minimum(np.arange(n_lanes), n - 1)
    return keys[idx], jax.tree.map(lambda x: x[idx], params)


def pad_tree(tree, n_lanes: int):
    """A batch of arrays (leading axis: its trials) filled up to n_lanes as pad_lanes does."""
    n = jax.tree.leaves(tree)[0].shape[0]
    idx = np.minimum(np.arange(n_lanes), n - 1)
    return tree if n == n_lanes else jax.tree.map(lambda x: x[idx], tree)


def run_blocks(
    runner: BatchRunner,
    keys: jax.Array,
    params,
    n_periods: int,
    writer,
    on_chunk: Callable[[int, int, Progress], None],
    compiling: Callable[[], contextlib.AbstractContextManager] | None = None,
    carry: Callable[[int, int], tuple] | None = None,
) -> Progress:
    """Run every trial in blocks of runner.lanes, rounds of one block per device, continuing
    each block from the writer's checkpoint (resume). on_chunk(real trials, periods, progress);
    compiling(): a context the first compile of each device's programs runs in (a progress
    line that ticks, say); carry(first, end): the trained learners (a batched LearnerState)
    and module sources ((trials, M) int32) that trials first..end-1 continue from (a
    self-reconfiguration, BatchRunner.carried), or None where they start afresh.
    """
    lanes = runner.lanes
    n_trials = keys.shape[0]
    n_blocks = -(-n_trials // lanes)
    n_chunks, chunk = math.ceil(n_periods / runner.chunk_periods), runner.chunk_periods
    progress = Progress()
    t0 = time.perf_counter()
    pending = [b for b in range(n_blocks) if writer.periods_done(b) < n_periods]
    rounds: list[list[int]] = []
    for b in pending:  # blocks that stopped at the same period run together
        last = rounds[-1] if rounds else None
        same = last and writer.periods_done(last[0]) == writer.periods_done(b)
        if same and len(last) < len(runner.devices):
            last.append(b)
        else:
            rounds.append([b])
    with stopping.deferred():  # SIGTERM: finish the chunk in flight, then stop
        for r, blocks in enumerate(rounds):
            keys_on, params_on, states, programs = [], [], [], []
            start = writer.periods_done(blocks[0])
            for dev, b in enumerate(blocks):
                k, p = pad_lanes(
                    keys[b * lanes : (b + 1) * lanes],
                    jax.tree.map(lambda x, b=b: x[b * lanes : (b + 1) * lanes], params),
                    lanes,
                )
                k, p = runner.put(k, dev), runner.put(p, dev)
                first = compiling is not None and dev not in runner._compiled
                with compiling() if first else contextlib.nullcontext():
                    init, chunk_fn, template = runner.programs(k, p, dev)
                if start:
                    saved = dict(np.load(writer.checkpoint_path(b)))
                    states.append(runner.put(state_from_arrays(template, [saved]), dev))
                else:
                    state = init(k, p)
                    given = carry(*writer.block_trials(b)) if carry is not None else None
                    if given is not None:
                        trained, source = (runner.put(pad_tree(x, lanes), dev) for x in given)
                        state = runner.carried(state, trained, source)
                    states.append(state)
                keys_on.append(k)
                params_on.append(p)
                programs.append(chunk_fn)
            progress.compile_s = runner.compile_s
            n_real = sum(t1 - t0_ for t0_, t1 in (writer.block_trials(b) for b in blocks))
            for c in range(start // chunk, n_chunks):
                t = time.perf_counter()
                # dispatched asynchronously, one program per device
                out = [f(s, p) for f, s, p in zip(programs, states, params_on, strict=True)]
                states = [o[0] for o in out]
                host = jax.device_get([(o[1], state_to_arrays(o[0])) for o in out])
                progress.chunk_times.append(time.perf_counter() - t)
                for record, _ in host:  # before anything is written: a chunk past the budget
                    runner.check_usage(record)  # has dropped contacts, so it is not kept
                for b, (record, saved) in zip(blocks, host, strict=True):
                    writer.add_chunk(b, c * chunk, record, saved)
                done = min(chunk, n_periods - c * chunk)
                progress.periods_done += done
                progress.physics_steps += n_real * chunk * runner.trial.period_steps  # real trials
                progress.wall_s = time.perf_counter() - t0
                on_chunk(n_real, done, progress)
                if r < len(rounds) - 1 or c < n_chunks - 1:  # after the last: join them first
                    stopping.check(f"{writer.periods_done(blocks[0])} periods")
    return progress
