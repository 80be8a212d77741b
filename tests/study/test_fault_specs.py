"""Faults and the reward path as sweep cells, `run` flags and trial parameters; hop counts, the
late module's clock and the carry-over of Q by module name, against hand-computed cases.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.core import learner
from mjx_atron.core.learner import strategy_params
from mjx_atron.core.reward_path import hop_counts, period_clock, reward_path
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.spec import SweepError, group_specs, pack_groups, parse_sweep, spec_params

GRID = {"robots": ["quadrupedal"], "strategies": ["accelerated"], "trials": 2,
        "faults": [[], ["x2:held:60:30", "y1:stuck:10:5:-45"], ["x3:reset:30"]],
        "reward_delay": [0.0, 0.1], "reward_from": "y1"}  # fmt: skip


def sweep(**grid):
    return parse_sweep({"name": "f", "minutes": 2, "grid": [GRID | grid]}, "f.toml")


def test_faults_and_reward_delays_are_cells_whose_trials_share_their_streams():
    s = sweep()
    assert [(c.faults, c.reward_delay, c.reward_from) for c in s.cells] == [
        ((), 0.0, ""), ((), 0.1, "y1"),
        (("x2:held:60:30", "y1:stuck:10:5:-45"), 0.0, ""),
        (("x2:held:60:30", "y1:stuck:10:5:-45"), 0.1, "y1"),
        (("x3:reset:30",), 0.0, ""), (("x3:reset:30",), 0.1, "y1"),
    ]  # fmt: skip
    paper = parse_sweep({"name": "f", "minutes": 2, "grid": [GRID | {"faults": None,
                         "reward_delay": None, "reward_from": None}]})  # fmt: skip
    assert [c.extras_text() for c in paper.cells] == [""]  # a paper cell, as before
    specs = [spec for g in s.groups().values() for spec in group_specs(s, g)]
    keys = {(spec.cell, spec.index): np.asarray(jax.random.key_data(spec.key())) for spec in specs}
    for cell in range(1, 6):  # trial i of a cell with faults is trial i of the cell without
        np.testing.assert_array_equal(keys[(cell, 1)], keys[(0, 1)])
    assert not np.array_equal(keys[(0, 0)], keys[(0, 1)])
    assert pack_groups(s, 4) == {}  # groups with faults or a reward path run alone
    assert pack_groups(paper, 4) == {"realistic": [["quadrupedal__realistic"]]}


def test_a_group_with_faults_gives_every_trial_the_same_slots_and_path():
    s = sweep()
    morph = s.morphologies["quadrupedal"]
    params = spec_params(group_specs(s, s.cells), morph)
    assert params.faults.module.shape == (12, 2)  # 6 cells x 2 trials, slots of the longest
    np.testing.assert_array_equal(params.faults.module[:, 0], [-1] * 4 + [1] * 4 + [2] * 4)
    np.testing.assert_array_equal(params.faults.module[4, 1], morph.index("y1"))
    np.testing.assert_array_equal(params.faults.start[4], [12_000, 2_000])  # 60 s, 10 s at 5 ms
    np.testing.assert_array_equal(params.faults.end[4], [18_000, 3_000])
    assert params.faults.angle[4, 1] == pytest.approx(-np.pi / 4)
    # hops from y1: y1 0, x1 1, x2 x3 2, x4 y2 y3 3, y4 4; 20 steps (0.1 s) a hop
    np.testing.assert_array_equal(params.path.delay[2], [20, 40, 40, 60, 0, 60, 60, 80])
    np.testing.assert_array_equal(params.path.delay[0], 0)
    plain = spec_params(group_specs(sweep(faults=None, reward_delay=None), s.cells[:1]), morph)
    assert plain.faults is None and plain.path is None  # the paper's program, unchanged


@pytest.mark.parametrize("grid,words", [
    ({"faults": ["x2:held:1:2"]}, ["faults must be a list of schedules"]),
    ({"faults": [["x2:held:1"]]}, ["MODULE:held:START:DURATION"]),
    ({"faults": [["z9:limp:1:2"]]}, ["no module named 'z9'"]),
    ({"faults": [["x2:held:500:2"]]}, ["starts after the trial's 2 minutes"]),
    ({"reward_delay": [-0.1]}, ["reward_delay", ">= 0"]),
    ({"reward_delay": [2.0]}, ["'y4' is 4 hops from 'y1'", "8 s late"]),
    ({"reward_from": "nope", "reward_delay": [0.1]}, ["no module named 'nope'"]),
    ({"faults": [["x2:held:1:2"], ["x2:held:1:2"]]}, ["appears twice"]),
])  # fmt: skip
def test_bad_faults_and_reward_paths_are_one_line_errors(grid, words):
    with pytest.raises(SweepError) as e:
        sweep(**grid)
    assert "\n" not in str(e.value) and all(w in str(e.value) for w in words), str(e.value)


@pytest.mark.parametrize("args,words", [
    (["--fault", "wheel1:held:1"], ["--fault", "MODULE:held:START:DURATION"]),
    (["--fault", "wheel7:limp:1:2"], ["no module named 'wheel7'"]),
    (["--reward-from", "axle"], ["--reward-from goes with"]),
    (["--reward-delay", "-1"], ["reward-delay must be in [0, 60]"]),
])  # fmt: skip
def test_bad_fault_flags_of_run_are_one_line(tmp_path, args, words):
    out = tmp_path / "r"
    assert_usage_error(cli_inline("run", "--robot", "two-wheeler", "--out", out, *args), *words)
    assert not out.exists()


def test_hop_counts_and_the_late_modules_clock():
    two = get_robot("two-wheeler")
    np.testing.assert_array_equal(hop_counts(3, two.connections, two.index("wheel2")), [1, 2, 0])
    # 7 s periods of 1400 steps; wheel1 hears the axle's reward 1 hop x 0.25 s = 50 steps late
    delay = reward_path(two, "axle", 0.25, 0.0, 0.005).delay
    np.testing.assert_array_equal(delay, [0, 50, 50])
    cases = [(0, [1, 0, 0], [0, 1350, 1350]), (49, [1, 0, 0], [49, 1399, 1399]),
             (50, [1, 1, 1], [50, 0, 0]), (1399, [1, 1, 1], [1399, 1349, 1349])]  # fmt: skip
    for step, started, elapsed in cases:
        s, e = period_clock(jnp.int32(step), jnp.asarray(delay), 1400)
        np.testing.assert_array_equal(np.asarray(s), np.array(started, bool))
        np.testing.assert_array_equal(np.asarray(e), elapsed)


def test_carry_over_keeps_q_by_module_name_and_starts_new_modules_fresh():
    # A: modules a, b, c after 10 periods; B: c, d, a (d is new, b is dropped)
    pa = strategy_params("accelerated", 0.1, 0.2, 3)
    trained = learner.init(jax.random.key(0), pa).replace(
        q=jnp.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]),
        action=jnp.array([1, 1, 0], jnp.int32), reward=jnp.float32(5.0),
        period=jnp.int32(10))  # fmt: skip
    pb = strategy_params("accelerated", 0.1, 0.2, 3)
    fresh = learner.init(jax.random.key(1), pb, per_module=True)
    source = learner.module_sources(["a", "b", "c"], ["c", "d", "a"])
    np.testing.assert_array_equal(source, [2, -1, 0])
    b = learner.carry_over(trained, source, fresh)
    np.testing.assert_array_equal(b.q, [[7, 8, 9], [0, 0, 0], [1, 2, 3]])
    np.testing.assert_array_equal(b.action, [0, 0, 1])
    np.testing.assert_array_equal(b.reward, [5.0, -np.inf, 5.0])
    np.testing.assert_array_equal(b.init_order[1], fresh.init_order[1])
    np.testing.assert_array_equal(b.init_order[0], trained.init_order[2])
    np.testing.assert_array_equal(learner.age(b), [10, 0, 10])
    # the new module d runs the initial phase (its own order); c (max Q 9 > the last reward 5)
    # takes its greedy LeftRotate, a (max Q 3 < 5) repeats its last action, RightRotate
    greedy = learner.Draws(jnp.ones(3), jnp.zeros(3, jnp.int32), jnp.full((3, 3), 0.5))
    chosen = np.asarray(learner.select(b, pb, greedy))
    assert chosen[1] == int(fresh.init_order[1, 0])
    assert chosen[0] == 2 and chosen[2] == 1
