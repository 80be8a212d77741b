"""Module faults as trial parameters: a schedule of (module, kind, window) in fixed-size slots.

A fault is written MODULE:KIND:START:DURATION[:ANGLE] (seconds of learning time, t = 0 when the
first period begins, after the settle; ANGLE in degrees), with KIND one of

- `held`: the motor turns the joint home by the shortest path and holds it there (the 2008
  code's "stopped" module); the learner goes on choosing, but its choices are not executed;
- `limp`: the motor gives no torque (its servo is switched off: the joint turns freely);
- `stuck`: the motor turns the joint to ANGLE from home by the shortest path and holds it;
- `reset`: the learner forgets at START (Q back to its initial value, the initial phase anew);
  an instant, so DURATION is left out (or 0);
- `reward-lost`: rewards that arrive in the window do not reach the module: its learner state
  (Q, last action, last reward, place in the initial phase) stays as it was; others learn on.

The motor faults act on every physics step inside [START, START + DURATION); the learner faults
act at the module's period boundaries (when its reward arrives, see reward_path.py). Where motor
windows overlap on one module, limp wins, then the later-listed held or stuck.

A trial's schedule is F slots of arrays (empty slots: module -1), so trials with different
faults, or none, run in one compiled program; F is the longest schedule of the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass as host_dataclass

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.core.pytree import dataclass

FAULT_KINDS = ("held", "limp", "stuck", "reset", "reward-lost")
MOTOR_KINDS = ("held", "limp", "stuck")
HELD, LIMP, STUCK, RESET, REWARD_LOST = range(len(FAULT_KINDS))
SYNTAX = "MODULE:KIND:START:DURATION[:ANGLE]"


class FaultError(ValueError):
    """A fault that cannot be read or does not fit its robot; the message is one line."""


@host_dataclass(frozen=True)
class Fault:
    """One fault as written: a module by name, a kind, a window in seconds, an angle (stuck)."""

    module: str
    kind: str
    start_s: float
    duration_s: float = 0.0
    angle_deg: float = 0.0

    def text(self) -> str:
        """The fault as MODULE:KIND:START:DURATION[:ANGLE] (what parse_fault reads back)."""
        if self.kind == "reset":
            return f"{self.module}:reset:{self.start_s:g}"
        angle = f":{self.angle_deg:g}" if self.kind == "stuck" else ""
        return f"{self.module}:{self.kind}:{self.start_s:g}:{self.duration_s:g}{angle}"


def _seconds(text: str, what: str, source: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise FaultError(f"{source}: {what} must be a number of seconds, not {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise FaultError(f"{source}: {what} must be >= 0 seconds, not {text}")
    return v


def parse_fault(text: str) -> Fault:
    """A fault from MODULE:KIND:START:DURATION[:ANGLE]; FaultError (one line) if it is not one."""
    source = f"fault {text!r}"
    if not isinstance(text, str):
        raise FaultError(f"fault {text!r}: write it as a string {SYNTAX}")
    parts = [p.strip() for p in text.split(":")]
    if len(parts) < 3 or not parts[0]:
        raise FaultError(f"{source}: write it as {SYNTAX}, e.g. wheel1:held:60:30")
    module, kind = parts[0], parts[1]
    if kind not in FAULT_KINDS:
        raise FaultError(f"{source}: unknown kind {kind!r}; choose from {', '.join(FAULT_KINDS)}")
    start = _seconds(parts[2], "START", source)
    if kind == "reset":
        if len(parts) > 4 or (len(parts) == 4 and _seconds(parts[3], "DURATION", source) != 0):
            raise FaultError(f"{source}: a reset is an instant; write MODULE:reset:START")
        return Fault(module, kind, start)
    want = 5 if kind == "stuck" else 4
    if len(parts) != want:
        form = "MODULE:stuck:START:DURATION:ANGLE" if kind == "stuck" else (
            f"MODULE:{kind}:START:DURATION")  # fmt: skip
        raise FaultError(f"{source}: write it as {form}")
    duration = _seconds(parts[3], "DURATION", source)
    if duration <= 0:
        raise FaultError(f"{source}: DURATION must be > 0 seconds, not {parts[3]}")
    angle = 0.0
    if kind == "stuck":
        try:
            angle = float(parts[4])
        except ValueError:
            angle = math.nan
        if not math.isfinite(angle):
            raise FaultError(f"{source}: ANGLE must be a number of degrees, not {parts[4]!r}")
    return Fault(module, kind, start, duration, angle)


def check_faults(faults, names, source: str = "faults") -> tuple[Fault, ...]:
    """The faults (Fault or text) as Faults, each naming a module of `names`; FaultError if not."""
    out = []
    for f in faults:
        fault = f if isinstance(f, Fault) else parse_fault(f)
        if fault.module not in names:
            raise FaultError(f"{source}: fault {fault.text()!r}: no module named "
                             f"{fault.module!r} (the robot has {', '.join(names)})")  # fmt: skip
        out.append(fault)
    return tuple(out)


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
