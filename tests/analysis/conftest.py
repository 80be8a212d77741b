"""The report tests' synthetic sweep, reported once a session (report_sweep.make_sweep)."""

import pytest
from report_sweep import make_sweep

from mjx_atron.analysis import report
from mjx_atron.study import ground_truth


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """(sweep folder, its report folder, the right answers, the report's log lines)."""
    tmp = tmp_path_factory.mktemp("report")
    sweep_dir, expected = make_sweep(tmp)
    logs = []

    def no_physics(*a, **k):
        raise AssertionError("the report must use the cached landscapes")

    old = ground_truth.compute_ground_truth
    ground_truth.compute_ground_truth = no_physics
    try:
        out = report.write_report(sweep_dir, log=logs.append)
    finally:
        ground_truth.compute_ground_truth = old
    return sweep_dir, out, expected, logs
