"""Self-reconfiguration cells (carry_from): their checks, their group, and a carried sweep whose
robot B continues robot A's learners module by module by name.
"""

import json

import jax
import numpy as np
import pytest
from cli_helpers import cli

from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.reconfiguration import parse_carry, source_cell, switch_periods
from mjx_atron.study.spec import SweepError, group_specs, load_sweep, parse_sweep


def _sweep(*grids, minutes=1.0):
    return {"name": "rc", "minutes": minutes, "grid": list(grids)}


PLAIN = {"robots": ["two-wheeler"], "strategies": ["accelerated"], "trials": 3}


def test_carried_cells_run_last_in_a_group_of_their_own_and_share_their_streams():
    carried = {"robots": ["two-wheeler"], "strategies": ["accelerated"], "trials": 2,
               "carry_from": ["", "two-wheeler@28"]}  # fmt: skip
    sweep = parse_sweep(_sweep(carried, PLAIN | {"strategies": ["normal"]}))
    assert list(sweep.groups()) == ["two-wheeler__realistic", "two-wheeler__realistic__carried"]
    (c,) = sweep.groups()["two-wheeler__realistic__carried"]
    assert c.carry_from == "two-wheeler@28" and "carried from two-wheeler@28" in c.extras_text()
    src = source_cell(sweep.cells, c)
    assert src.strategy == "accelerated" and not src.carry_from
    assert parse_carry("quadrupedal-4active@1750") == ("quadrupedal-4active", 1750.0)
    assert switch_periods(c.carry_from, sweep.period_s) == 4
    (scratch,) = [x for x in sweep.cells if x.strategy == "accelerated" and not x.carry_from]
    a, b = group_specs(sweep, [scratch]), group_specs(sweep, [c])
    assert b[0].carry_cell == scratch.index and b[0].carry_from == "two-wheeler@28"
    # trial i carried and trial i from scratch draw the same random numbers (a paired design)
    assert np.array_equal(jax.random.key_data(a[1].key()), jax.random.key_data(b[1].key()))


@pytest.mark.parametrize(
    ("carry", "extra", "words"),
    [
        ("two-wheeler", {}, "give ROBOT@SECONDS"),
        ("two-wheeler@-7", {}, "give ROBOT@SECONDS"),
        ("walker@28", {}, "no cell of 'walker'"),
        ("two-wheeler@30", {}, "not a whole number of 7 s periods"),
        ("two-wheeler@14", {}, "at least 3 periods"),
        ("two-wheeler@63", {}, "past the source trials' 1 minutes"),
        ("two-wheeler@28", {"trials": 5}, "its source cell only 3"),
        ("two-wheeler@28", {"reward_noise": [0.01]}, "takes no reward path"),
    ],
)
def test_bad_carries_are_one_line_errors(carry, extra, words):
    carried = {"robots": ["two-wheeler"], "strategies": ["accelerated"], "trials": 2,
               "carry_from": [carry]} | extra  # fmt: skip
    with pytest.raises(SweepError) as e:
        parse_sweep(_sweep(PLAIN, carried))
    assert words in str(e.value) and "\n" not in str(e.value)


def _renamed_two_wheeler(path):
    """The two-wheeler with wheel2 renamed wheel3: B shares axle and wheel1 with A."""
    d = get_robot("two-wheeler").to_dict()
    d["name"] = "wheels-b"
    for m in d["modules"]:
        m["name"] = "wheel3" if m["name"] == "wheel2" else m["name"]
    d["connections"] = [[("wheel3" if n == "wheel2" else n) for n in c] for c in d["connections"]]
    path.write_text(json.dumps(d))


@pytest.mark.slow
def test_a_carried_robot_continues_the_shared_modules_and_starts_new_ones_fresh(
    tmp_path, run_program
):
    # A: cli_helpers.RUN's programs (two-wheeler, 1 s periods, chunks of 3, 8 lanes), compiled
    # once for the suite; B: its twin whose wheel2 is wheel3, continuing A's trials after 6 s
    _renamed_two_wheeler(tmp_path / "wheels-b.json")
    (tmp_path / "rc.toml").write_text(
        'name = "rc"\nminutes = 0.2\nperiod_s = 1\nchunk_periods = 3\n'
        '[[grid]]\nrobots = ["two-wheeler"]\nstrategies = ["accelerated"]\ntrials = 5\n'
        '[[grid]]\nrobots = ["wheels-b.json"]\nstrategies = ["accelerated"]\ntrials = 4\n'
        'carry_from = ["two-wheeler@6"]\n'
    )
    assert load_sweep(tmp_path / "rc.toml").n_periods == 12
    r = cli("sweep", tmp_path / "rc.toml", "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 0, r.stderr
    groups = tmp_path / "out" / "groups"
    a = {n: np.load(groups / "two-wheeler__realistic" / f"{n}.npy") for n in ("q", "action")}
    b = {n: np.load(groups / "wheels-b__realistic__carried" / f"{n}.npy")
         for n in ("q", "action", "reward")}  # fmt: skip
    assert b["q"].shape == (4, 12, 3, 3)
    run = json.loads((groups / "wheels-b__realistic__carried" / "run.json").read_text())
    assert run["status"] == "complete"
    taken = b["action"][:, 0]  # (trials, modules): B's first actions
    for t in range(4):
        for m in (0, 1):  # axle and wheel1: A's Q after its 6th period, one EMA step on
            q_a, q_b = a["q"][t, 5, m], b["q"][t, 0, m]
            k = taken[t, m]
            others = [i for i in range(3) if i != k]
            np.testing.assert_array_equal(q_b[others], q_a[others])
            expected = np.float32(0.9) * q_a[k] + np.float32(0.1) * b["reward"][t, 0]
            np.testing.assert_allclose(q_b[k], expected, rtol=1e-6)
        # wheel3 is new: its initial phase sets the taken action's Q to the reward, once each
        q3 = b["q"][t, :3, 2]
        assert sorted(b["action"][t, :3, 2]) == [0, 1, 2]
        np.testing.assert_array_equal(q3[2][b["action"][t, :3, 2]], b["reward"][t, :3])
