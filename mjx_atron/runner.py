"""Run many trials of one robot as one batched program: vmap over trials, chunks of periods."""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron import learner
from mjx_atron.trial import PeriodRecord, Trial


@dataclass(frozen=True)
class TrialSpec:
    """One trial's identity and parameters, as recorded in the run folder."""

    index: int
    robot: str
    strategy: str
    alpha: float
    epsilon: float
    seed: int
    q_init: tuple[float, float, float] | None = None
    cell: int = 0
    physics: str = "realistic"

    @property
    def cell_label(self) -> str:
        """The cell's identity: what its trials share (their random streams derive from it)."""
        q = "-" if self.q_init is None else ",".join(f"{v:g}" for v in self.q_init)
        return f"{self.physics}|{self.strategy}|{self.alpha:g}|{self.epsilon:g}|{q}"

    def key(self) -> jax.Array:
        return trial_key(self.seed, self.index, self.robot, self.cell_label)

    def as_dict(self) -> dict:
        return {
            "index": self.index,
            "robot": self.robot,
            "strategy": self.strategy,
            "alpha": self.alpha,
            "epsilon": self.epsilon,
            "seed": self.seed,
            "q_init": "" if self.q_init is None else " ".join(f"{v:g}" for v in self.q_init),
            "cell": self.cell,
            "physics": self.physics,
        }


def trial_key(seed: int, index: int, robot: str = "", cell: str = "") -> jax.Array:
    """A trial's random stream, from the recorded root seed and the trial's identity alone
    (robot, cell, index within the cell), never from its place in a batch.
    """
    key = jax.random.key(seed)
    for label in (robot, cell):
        key = jax.random.fold_in(key, np.uint32(zlib.crc32(label.encode())))
    return jax.random.fold_in(key, index)


def trial_keys(specs: list[TrialSpec]) -> jax.Array:
    return jnp.stack([s.key() for s in specs])


def stack_params(params: list[learner.LearnerParams]) -> learner.LearnerParams:
    return jax.tree.map(lambda *xs: jnp.asarray(np.stack(xs)), *params)


def plan_chunks(n_periods: int, chunk_periods: int) -> tuple[int, int]:
    """(number of chunks, periods per chunk): equal chunks, at most chunk_periods, covering n."""
    n_chunks = max(1, math.ceil(n_periods / max(1, chunk_periods)))
    return n_chunks, math.ceil(n_periods / n_chunks)


@dataclass
class Progress:
    periods_done: int = 0
    wall_s: float = 0.0
    compile_s: float = 0.0
    physics_steps: int = 0
    chunk_times: list[float] = field(default_factory=list)


class BatchRunner:
    """Compiles init and one chunk of periods for a batch of trials, and drives them."""

    def __init__(self, trial: Trial, chunk_periods: int):
        self.trial = trial
        self.chunk_periods = chunk_periods

        def chunk(state, params):
            return jax.lax.scan(lambda s, _: trial.step(s, params), state, None, chunk_periods)

        self._init = jax.jit(jax.vmap(trial.init))
        self._chunk = jax.jit(jax.vmap(chunk), donate_argnums=0)

    def run(
        self,
        keys: jax.Array,
        params: learner.LearnerParams,
        n_chunks: int,
        on_chunk: Callable[[int, PeriodRecord, Progress], None],
    ) -> Progress:
        """Run n_chunks chunks; on_chunk(index, host record (trials, periods, ...), progress)."""
        progress = Progress()
        n_trials = keys.shape[0]
        t0 = time.perf_counter()
        init = self._init.lower(keys, params).compile()
        progress.compile_s += time.perf_counter() - t0
        state = init(keys, params)
        t = time.perf_counter()
        chunk = self._chunk.lower(state, params).compile()
        progress.compile_s += time.perf_counter() - t
        steps_per_chunk = n_trials * self.chunk_periods * self.trial.period_steps
        for c in range(n_chunks):
            t = time.perf_counter()
            state, record = chunk(state, params)
            record = jax.device_get(record)
            progress.chunk_times.append(time.perf_counter() - t)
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
