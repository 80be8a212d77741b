"""Report figures of trials too short for the learner's initial phase still render."""

from types import SimpleNamespace

import numpy as np

from mjx_atron.analysis.report import figures
from mjx_atron.core.learner import INIT_PERIODS


def test_traces_of_trials_shorter_than_the_initial_phase(tmp_path):
    """A 0.3-minute run of 7 s periods has 2 periods, fewer than the initial phase's 3: the
    figure shades the initial phase to the trial's end and names no final controller.
    """
    n = INIT_PERIODS - 1
    trial = {"start_period": INIT_PERIODS, "index": 0, "cell": 0, "converged": False,
             "converged_at_end": False, "final_controller": None, "transitions": [],
             "initial_controller": "SRL", "convergence_time_s": None}  # fmt: skip
    run = SimpleNamespace(velocity=np.full((1, n), 0.02))
    group = SimpleNamespace(n_periods=n, period_s=7.0, run=run, trials=[trial], land=None,
                            codes=None, robot="two-wheeler", physics="realistic",
                            name="two-wheeler__realistic")  # fmt: skip
    name = figures.fig_traces(group, {"normal": 0}, tmp_path)
    assert (tmp_path / name).stat().st_size > 10_000
