"""A trial's faults as traced arrays of F slots, and what they do at a physics step or period.

A schedule is F slots (an empty slot has module -1), so trials with different faults, or none,
run in one compiled program; F is the longest schedule of the batch. Times are physics steps of
learning time (step 0: the first period's first step).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.core.faults import FAULT_KINDS, HELD, LIMP, RESET, REWARD_LOST, STUCK
from mjx_atron.core.pytree import dataclass


@dataclass
class FaultSchedule:
    """A trial's faults as F slots (an empty slot has module -1), in physics steps."""

    module: jax.Array  # (F,) int32 module index, -1 for an empty slot
    kind: jax.Array  # (F,) int32, an index into FAULT_KINDS
    start: jax.Array  # (F,) int32 first physics step of the window (0: learning's first step)
    end: jax.Array  # (F,) int32 first step after the window (= start for a reset)
    angle: jax.Array  # (F,) float32 radians from home (stuck; 0 for held)


def schedule(faults, names, timestep: float, slots: int) -> FaultSchedule:
    """The host arrays of one trial's faults (Faults of modules in `names`) in `slots` slots."""
    if len(faults) > slots:
        raise ValueError(f"{len(faults)} faults do not fit {slots} slots")
    module = np.full(slots, -1, np.int32)
    kind = np.zeros(slots, np.int32)
    start = np.zeros(slots, np.int32)
    end = np.zeros(slots, np.int32)
    angle = np.zeros(slots, np.float32)
    for k, f in enumerate(faults):
        module[k] = list(names).index(f.module)
        kind[k] = FAULT_KINDS.index(f.kind)
        start[k] = int(round(f.start_s / timestep))
        end[k] = int(round((f.start_s + f.duration_s) / timestep))
        angle[k] = math.radians(f.angle_deg)
    return FaultSchedule(module, kind, start, end, angle)


def _slots_on(faults: FaultSchedule, on: jax.Array, n_modules: int) -> jax.Array:
    """(F, M) bool: slot f is on (on: (F,) or (F, M)) and names module m."""
    names = faults.module[:, None] == jnp.arange(n_modules)[None, :]
    return names & (on if on.ndim == 2 else on[:, None])


def motor_faults(faults: FaultSchedule, step: jax.Array, n_modules: int):
    """What the motor faults do at physics step `step` (learning time, int32): (hold (M,) bool,
    target (M,) radians from home to hold at, limp (M,) bool).
    """
    inside = (step >= faults.start) & (step < faults.end)
    hits = lambda kind: _slots_on(faults, inside & (faults.kind == kind), n_modules)  # noqa: E731
    limp = hits(LIMP).any(axis=0)
    holding = hits(HELD) | hits(STUCK)  # (F, M)
    # the last slot holding a module gives its target (held: 0, stuck: its angle)
    last = jnp.argmax(jnp.where(holding, jnp.arange(holding.shape[0])[:, None], -1), axis=0)
    target = jnp.where(faults.kind[last] == STUCK, faults.angle[last], 0.0)
    return holding.any(axis=0) & ~limp, target, limp


def learner_faults(faults: FaultSchedule, period_start: jax.Array, period_steps: int,
                   n_modules: int):  # fmt: skip
    """What the learner faults do in a period whose start, in each module's time, is step
    period_start ((M,) int32: the period's first step, later by each module's reward delay):
    (reset (M,) bool: the learner forgets before it chooses; lost (M,) bool: the reward that
    ends the period, arriving at period_start + period_steps, does not reach it).
    """
    start, arrival = period_start[None, :], (period_start + period_steps)[None, :]
    s, e = faults.start[:, None], faults.end[:, None]
    due = (s > start - period_steps) & (s <= start)  # the first period start at or after START
    reset = _slots_on(faults, due & (faults.kind == RESET)[:, None], n_modules).any(axis=0)
    inside = (arrival >= s) & (arrival < e) & (faults.kind == REWARD_LOST)[:, None]
    return reset, _slots_on(faults, inside, n_modules).any(axis=0)
