"""Sweeps over several processes (jax.distributed on localhost): identical numbers to one
process, one joined folder per group, clear errors (a run over a cluster is checked against the
one-process reference in test_reliability.py). Real subprocesses and real files.
"""

import json

import pytest
from cli_helpers import ONE_DEVICE, RUN, assert_usage_error, cli, cluster
from run_checks import assert_same_runs

from mjx_atron.study.results import load_run

SWEEP = """
name = "tiny"
minutes = 0.1
period_s = 1.0
chunk_periods = 3
seed = 5

[[grid]]
robots = ["two-wheeler"]
physics = ["realistic", "ussr2008"]
strategies = ["random", "accelerated"]
trials = 13
"""


@pytest.mark.slow
def test_a_sweep_over_two_processes_gives_one_folder_with_the_numbers_of_one_process(
    tmp_path, run_program, ussr2008_run_program
):
    """Both groups of the sweep are dealt out in blocks: 0 and 2 to process 0, 1 and 3 (the
    partial one) to process 1. `run` deals out its blocks through the same run_group (its cluster
    test, beside its one-process reference: tests/test_reliability.py).
    """
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(SWEEP)
    one = tmp_path / "one"
    r = cli("sweep", sweep, "--out", one, "--quiet", **ONE_DEVICE)
    assert r.returncode == 0, r.stderr
    two = tmp_path / "two"
    results = cluster(["sweep", sweep, "--out", two], 2)
    for r in results:
        assert r.returncode == 0, r.stderr
    assert json.loads((two / "sweep.json").read_text())["status"] == "complete"
    for physics in ("realistic", "ussr2008"):  # two groups of 26 trials: blocks of 8, 8, 8, 2
        group = load_run(two, robot="two-wheeler", physics=physics)
        meta = group.meta
        assert meta["status"] == "complete" and meta["layout"] == "arrays"
        assert meta["processes"] == 2 and meta["lanes"] == 8 and meta["config"]["n_trials"] == 26
        per_process = meta["timing"]["per_process"]
        assert [t["process"] for t in per_process] == [0, 1]
        assert sum(t["physics_steps"] for t in per_process) == meta["timing"]["physics_steps"]
        (call,) = meta["calls"]  # one command: the slower part's time, both parts' trials
        assert call["trial_periods"] == 26 * 6 and meta["untimed_trial_periods"] == 0
        assert call["wall_s"] > 0
        assert not (group.path / "parts").exists()
        assert_same_runs(load_run(one, robot="two-wheeler", physics=physics), group, trials=True)
    # process 0 alone prints the summary
    assert "mean velocity" in results[0].stdout and "mean velocity" not in results[1].stdout


def test_cluster_options_are_checked():
    assert_usage_error(cli(*RUN, "--out", "x", "--processes", "2"), "--coordinator")
    assert_usage_error(
        cli(*RUN, "--out", "x", "--processes", "2", "--process-id", "2", "--coordinator",
            "localhost:1"),
        "--process-id must be 0 .. 1",
    )  # fmt: skip
    assert_usage_error(cli(*RUN, "--out", "x", "--process-id", "1"), "--processes")
