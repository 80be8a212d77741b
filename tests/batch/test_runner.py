"""The batch runner's block sizing: how many trials a compiled block holds in a device's memory."""

import jax
import numpy as np

from mjx_atron.batch.runner import BatchRunner, lanes_that_fit, program_bytes
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot


def test_memory_sizing_narrows_a_block_that_does_not_fit(run_program):
    # the program of cli_helpers.RUN (robot, period, chunk, lanes): cached by the
    # time this file's turn comes, where xdist runs the files in order
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, "realistic"), TrialConfig(period_s=1.0))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * 3)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(3))
    runner = BatchRunner(trial, 3, 8)
    assert runner.memory_lanes(keys, params) == 8  # a CPU reports no memory limit
    assert runner.memory_lanes(keys, params, limit_bytes=1 << 40) == 8  # compiles at 8 lanes
    init, chunk, _ = runner._compiled[0]
    need = max(program_bytes(init), program_bytes(chunk))
    assert need > 0
    # memory for 5 lanes of this program: 5
    assert runner.memory_lanes(keys, params, limit_bytes=int(need / 8 * 5.5 / 0.7)) == 5
    assert runner.memory_lanes(keys, params, limit_bytes=int(need / 8 * 0.5 / 0.7)) == 1


def test_lanes_that_fit_round_down_to_a_multiple_of_8_where_one_fits():
    need = 16_000  # bytes at 16 lanes: 1,000 a lane
    assert lanes_that_fit(need, 16, int(20_000 / 0.7)) == 16
    assert lanes_that_fit(need, 16, int(12_500 / 0.7)) == 8  # 12 lanes would fit
    assert lanes_that_fit(need, 16, int(7_500 / 0.7)) == 7  # no multiple of 8 fits
    assert lanes_that_fit(need, 16, int(300 / 0.7)) == 1  # not even one: try one
