"""The summary window: the minutes whose velocity sums a run up, in the CLI and the report."""

import numpy as np
import pytest

from mjx_atron.analysis.report.comparison import load_paper_numbers
from mjx_atron.analysis.stats import window_mean_velocity
from mjx_atron.study.progress import (
    PAPER_WINDOW_MIN,
    summary_velocity,
    summary_window,
    window_periods,
    window_text,
)


def test_hand_computed_windows():
    # 60 min of 7 s periods = 514 periods, ending at 59.97 min: the paper's minutes 50-60, whose
    # periods are 428 (ending at 3003 s) to 513
    assert summary_window(514, 7.0) == (50.0, 60.0)
    assert np.flatnonzero(window_periods(514, 7.0)).tolist() == list(range(428, 514))
    assert window_text(514, 7.0) == "minutes 50-60"
    assert summary_window(900, 7.0) == (50.0, 60.0)  # a longer run: the paper's window still
    assert np.flatnonzero(window_periods(900, 7.0)).tolist() == list(range(428, 514))
    # 4 min = 34 periods (3.97 min): the second half, 17 periods, 17 to 33
    lo, hi = summary_window(34, 7.0)
    assert (lo, hi) == pytest.approx((17 * 7 / 60, 34 * 7 / 60))
    assert np.flatnonzero(window_periods(34, 7.0)).tolist() == list(range(17, 34))
    assert window_text(34, 7.0) == "minutes 2.0-4.0"
    # 30 min = 257 periods: the last 10 minutes, round(600 / 7) = 86 periods
    assert np.flatnonzero(window_periods(257, 7.0)).tolist() == list(range(171, 257))
    assert window_text(12, 1.0) == "minutes 0.1-0.2"


def test_the_paper_window_is_the_papers():
    assert tuple(load_paper_numbers()["fig4_window_min"]["value"]) == PAPER_WINDOW_MIN


@pytest.mark.parametrize("n,period_s", [(514, 7.0), (900, 7.0), (34, 7.0), (257, 7.0), (12, 1.0),
                                        (3, 7.0), (1, 7.0)])  # fmt: skip
def test_the_report_averages_the_periods_the_summary_averages(n, period_s):
    reward = np.random.default_rng(n).normal(0.1, 0.05, (5, n)).astype(np.float32)
    cli, _ = summary_velocity(reward, period_s)
    report = window_mean_velocity(reward, period_s, *summary_window(n, period_s))
    np.testing.assert_allclose(cli, report, rtol=1e-6)
