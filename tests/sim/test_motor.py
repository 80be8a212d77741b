"""The joints' motor: each preset's servo gain, and how closely a loaded joint follows it."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim import actions
from mjx_atron.sim.model import MOTOR_KV, MOTOR_SPEED, Robot, build_mjcf, build_packed_mjcf
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim
from mjx_atron.sim.presets import PRESETS

# sha256 of the realistic preset's MJCF text as built at commit 0743a94 (before presets had their
# own servo gain): the realistic physics, and so its results, must stay bit-identical.
REALISTIC_MJCF_0743A94 = {
    "walker": "74b17d812040a2138978fa9a8b0f64f943da127287f8ee0d5120688e029cd8c1",
    "quadrupedal": "c11a02fcaabb76b6a5f92006ddeeb37568d5f3d5f7ccc94182f4da953cb0b834",
    "walker+snake-4": "4276ef7f4593261e6c2fefc96b0a93868813d676a16e9132e399d0a7da37c12e",
}


@pytest.mark.parametrize("name", sorted(REALISTIC_MJCF_0743A94))
def test_realistic_model_unchanged(name):
    preset = PRESETS["realistic"]
    morphs = [get_robot(n) for n in name.split("+")]
    text = build_mjcf(morphs[0], preset) if len(morphs) == 1 else build_packed_mjcf(morphs, preset)
    assert hashlib.sha256(text.encode()).hexdigest() == REALISTIC_MJCF_0743A94[name]


STIFF_KV = 50.0  # the gain docs/design.md tried for ussr2008's motor (and did not keep)


def test_preset_gain_reaches_model_and_servo():
    morph = get_robot("two-wheeler")
    robot_of = {p: Robot(morph, PRESETS[p], build_mjcf(morph, PRESETS[p])) for p in PRESETS}
    assert PRESETS["realistic"].motor_kv == MOTOR_KV
    for p, robot in robot_of.items():
        np.testing.assert_allclose(robot.mj_model.actuator_gainprm[:, 0], PRESETS[p].motor_kv)
    kv = STIFF_KV
    ctrl = actions.servo_ctrl(np, np.array([5.0, -5.0, 0.1]), np.zeros(3), kv)
    np.testing.assert_allclose(kv * ctrl, [3.0, -3.0, kv * 0.1 if kv * 0.1 < 3 else 3.0])


def _median_lag(physics: str, kv: float) -> float:
    """Median (commanded - actual) / commanded speed of the walker's joints commanded full speed
    (for 0.2 s or more) over one period of a fixed gait, in C MuJoCo.
    """
    morph = get_robot("walker")
    preset = dataclasses.replace(PRESETS[physics], motor_kv=kv)
    robot = Robot(morph, preset, build_mjcf(morph, preset))
    config = TrialConfig(settle_s=0.5)
    gait = np.array([actions.LEFT_ROTATE, actions.RIGHT_ROTATE, actions.HOME_STOP] * 4)
    motor = []
    NativeSim(robot, config).settle().run(gait, config.period_steps(robot), motor=motor)
    cmd = np.array([c for c, _, _ in motor])
    qvel = np.array([v for _, _, v in motor])
    full = np.isclose(np.abs(cmd), MOTOR_SPEED)
    n = int(round(0.2 / preset.timestep))
    held = np.array([full[max(i - n, 0) : i + 1].all(axis=0) & (i >= n) for i in range(len(full))])
    return float(np.median((cmd[held] - qvel[held]) / cmd[held]))


def test_stiffer_servo_lags_less_on_a_loaded_joint():
    old = _median_lag("ussr2008", MOTOR_KV)
    new = _median_lag("ussr2008", STIFF_KV)
    assert old > 0.01  # the soft servo lags measurably under the walker's load
    assert new < old / 3
