"""The physics presets a run selects by name: the registry every default and CLI choice reads."""

from __future__ import annotations

import dataclasses

DEFAULT_PRESET = "realistic"
# the servo gain of every preset before run folders and landscapes recorded it (2026-12-21)
UNRECORDED_MOTOR_KV = 10.0


@dataclasses.dataclass(frozen=True)
class PhysicsPreset:
    """Simulation settings that a run selects by name."""

    name: str
    timestep: float
    iterations: int
    ls_iterations: int
    linear_velocity_factor: (
        float  # per-step factor on every hemisphere's linear velocity (1 = none)
    )
    description: str
    motor_kv: float = UNRECORDED_MOTOR_KV  # N m s/rad: the velocity servo's gain


PRESETS = {
    "realistic": PhysicsPreset(
        "realistic", 0.005, 6, 6, 1.0, "5 ms step, Newton solver, no artificial damping"
    ),
    "ussr2008": PhysicsPreset(
        "ussr2008",
        0.01,
        6,
        6,
        0.5,
        "the 2008 USSR world: 10 ms step, every hemisphere's linear velocity halved each step",
    ),
}
