"""Module faults as trial parameters: what a fault is, as written and checked against a robot.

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

In a trial the schedule is F slots of arrays (fault_schedule.py). This module has no jax, so
the command line reads faults before jax loads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FAULT_KINDS = ("held", "limp", "stuck", "reset", "reward-lost")
MOTOR_KINDS = ("held", "limp", "stuck")
HELD, LIMP, STUCK, RESET, REWARD_LOST = range(len(FAULT_KINDS))
SYNTAX = "MODULE:KIND:START:DURATION[:ANGLE]"


class FaultError(ValueError):
    """A fault that cannot be read or does not fit its robot; the message is one line."""


@dataclass(frozen=True)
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
