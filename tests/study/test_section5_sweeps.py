"""The shipped section 5 sweeps hold what the report's fault and reward-path sections pair up."""

import dataclasses
from pathlib import Path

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
    assert {c.robot for c in cells} == {"quadrupedal-4active", "two-wheeler"}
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
