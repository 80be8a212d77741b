"""The shipped section 5 sweeps hold what the report's fault and reward-path sections pair up."""

import dataclasses
from pathlib import Path

import numpy as np

from mjx_atron.core.reward_path import reward_path
from mjx_atron.study.reconfiguration import source_cell
from mjx_atron.study.spec import load_sweep

SWEEPS = Path(__file__).resolve().parents[2] / "sweeps"


def _twin(c, **change):
    return dataclasses.replace(c, index=0, **change)


def test_every_fault_cell_has_its_fault_free_twin():
    for name in ("fault-2008", "faults"):
        cells = load_sweep(SWEEPS / f"{name}.toml").cells
        free = {_twin(c) for c in cells if not c.faults}
        faulty = [c for c in cells if c.faults]
        assert faulty and all(_twin(c, faults=()) in free for c in faulty), name
    kinds = {f.split(":")[1] for c in load_sweep(SWEEPS / "faults.toml").cells for f in c.faults}
    assert kinds == {"held", "limp", "stuck", "reset", "reward-lost"}
    s2008 = load_sweep(SWEEPS / "fault-2008.toml")
    assert {c.faults for c in s2008.cells} == {(), ("x3:held:3500:1750",)}
    assert s2008.minutes * 60 > 3500 + 1750  # time after the window to recover


def test_reward_path_levels_have_their_baseline_and_scaling_its_sizes():
    cells = load_sweep(SWEEPS / "reward-path.toml").cells
    base = {_twin(c) for c in cells if c.reward_delay == 0 and c.reward_noise == 0}
    assert all(_twin(c, reward_delay=0.0, reward_noise=0.0, reward_from="") in base
               or _twin(c, reward_delay=0.0, reward_noise=0.0) in base for c in cells)  # fmt: skip
    assert {c.robot for c in cells} == {"quadrupedal-4active", "two-wheeler",
                                        "quadrupedal-radio-4active", "two-wheeler-radio"}
    radio = [c for c in cells if "radio" in c.robot]
    assert {c.reward_from for c in radio if c.reward_path} == {"radio"}
    scaling = load_sweep(SWEEPS / "scaling.toml")
    assert {c.robot for c in scaling.cells} == {f"millipede-{n}" for n in range(1, 13)}
    assert {c.strategy for c in scaling.cells} == {"random", "normal", "accelerated"}
    assert all(c.trials == 100 for c in scaling.cells) and scaling.minutes == 60


def test_every_carried_cell_has_its_source_and_its_scratch_twin():
    sweep = load_sweep(SWEEPS / "reconfiguration.toml")
    carried = [c for c in sweep.cells if c.carry_from]
    scratch = {_twin(c) for c in sweep.cells if not c.carry_from}
    assert len(carried) == 8 and all(_twin(c, carry_from="") in scratch for c in carried)
    pairs = {(source_cell(sweep.cells, c).robot, c.robot) for c in carried}
    assert pairs == {("quadrupedal", "walker"), ("walker", "quadrupedal"),
                     ("tripedal", "crawler"), ("crawler", "tripedal")}  # fmt: skip
    assert {c.carry_from.split("@")[1] for c in carried} == {"1750"}


def test_the_radio_module_is_passive_and_the_reward_enters_there():
    # the physical robots' protocol: the passive Sun SPOT module receives the tracker's reward
    # and passes it on, 0.1 s a hop: axle 1 hop, each wheel 2 (10 ms steps: 10 and 20 steps)
    sweep = load_sweep(SWEEPS / "reward-path.toml")
    two = sweep.morphologies["two-wheeler-radio"]
    assert two.names == ["axle", "wheel1", "wheel2", "radio"]
    assert two.active.tolist() == [True, True, True, False]
    np.testing.assert_array_equal(reward_path(two, "radio", 0.1, 0.0, 0.01).delay, [10, 20, 20, 0])
    quad = sweep.morphologies["quadrupedal-radio-4active"]
    assert quad.active_names == ["x1", "x2", "x3", "x4"] and not quad.active[quad.index("radio")]
