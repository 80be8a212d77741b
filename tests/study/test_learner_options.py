"""The learner options initial_phase and reward_unit as sweep keys, cells, trial parameters and
`run` flags; the defaults leave the paper's cells, columns and random streams as they were.
"""

import jax
import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.cli import build_parser
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.spec import (
    RunRequest,
    SweepError,
    TrialSpec,
    cell_rows,
    group_specs,
    parse_sweep,
    spec_params,
)

GRID = {"robots": ["two-wheeler"], "strategies": ["accelerated"], "trials": 2}


def sweep(*grids, period_s=7.0):
    data = {"name": "o", "minutes": 2, "period_s": period_s, "grid": [GRID | g for g in grids]}
    return parse_sweep(data, "o.toml")


def test_options_are_cells_with_their_own_parameters_and_columns():
    s = sweep({}, {"initial_phase": "untried", "reward_unit": "m/s", "q_init": [0.1, 0, 0]},
              period_s=3.5)  # fmt: skip
    plain, new = s.cells
    assert (plain.initial_phase, plain.reward_unit) == ("forced", "m")
    assert (new.initial_phase, new.reward_unit) == ("untried", "m/s")
    rows = cell_rows(s)
    assert "initial_phase" not in rows[0] and "reward_unit" not in rows[0]
    assert rows[1]["initial_phase"] == "untried" and rows[1]["reward_unit"] == "m/s"
    specs = group_specs(s, s.cells)
    params = spec_params(specs, get_robot("two-wheeler"))
    np.testing.assert_array_equal(np.asarray(params.untried), [False, False, True, True])
    np.testing.assert_allclose(np.asarray(params.reward_scale), [1, 1, 1 / 3.5, 1 / 3.5])
    assert specs[0].cell_label == "realistic|accelerated|0.1|0.2|-"  # the defaults: as before
    assert specs[2].cell_label.endswith("|untried|m/s")


def test_default_trial_streams_are_unchanged():
    old = TrialSpec(3, "two-wheeler", "normal", 0.1, 0.2, 7, None)
    untried = TrialSpec(3, "two-wheeler", "normal", 0.1, 0.2, 7, None, initial_phase="untried")
    key = lambda s: np.asarray(jax.random.key_data(s.key()))  # noqa: E731
    assert old.cell_label == "realistic|normal|0.1|0.2|-"
    assert not np.array_equal(key(old), key(untried))


@pytest.mark.parametrize("grid,message", [
    ({"initial_phase": "random"}, "initial_phase must be one of forced, untried"),
    ({"reward_unit": "cm"}, "reward_unit must be one of m, m/s"),
])  # fmt: skip
def test_bad_options_are_one_line_errors(grid, message):
    with pytest.raises(SweepError, match=message):
        sweep(grid)
    with pytest.raises(SweepError, match=message):
        RunRequest(get_robot("two-wheeler"), **grid).as_sweep()


def test_run_flags_parse_and_reject_unknown_choices():
    run = ["run", "--robot", "two-wheeler", "--out", "r"]
    args = build_parser().parse_args([*run, "--initial-phase", "untried", "--reward-unit", "m/s"])
    assert (args.initial_phase, args.reward_unit) == ("untried", "m/s")
    args = build_parser().parse_args(run)
    assert (args.initial_phase, args.reward_unit) == ("forced", "m")
    for flag in ("--initial-phase", "--reward-unit"):
        assert_usage_error(cli_inline(*run, flag, "x"), flag[2:])
