"""Runs and sweeps over several processes (jax.distributed on localhost): identical numbers to
one process, one joined run folder, clear errors. Real subprocesses and real files.
"""

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest
from cli_helpers import ROOT, assert_usage_error, cli

from mjx_atron.results import ARRAYS, load_run

# the CLI checks of the cluster options
RUN = ["run", "--robot", "two-wheeler", "--trials", "26", "--minutes", "0.2", "--period", "1",
       "--chunk", "3", "--quiet"]  # fmt: skip
ONE_DEVICE = {"XLA_FLAGS": "--xla_force_host_platform_device_count=1"}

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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def cluster(args, n: int):
    """The same command as n processes of one jax.distributed cluster; their CompletedProcesses."""
    port = free_port()
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore", **ONE_DEVICE)
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mjx_atron",
                *map(str, args),
                "--coordinator",
                f"localhost:{port}",
                "--processes",
                str(n),
                "--process-id",
                str(i),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        for i in range(n)
    ]
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=900)
        out.append(subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr))
    return out


def assert_same(a, b):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.trials == b.trials


def test_a_sweep_over_two_processes_gives_one_folder_with_the_numbers_of_one_process(tmp_path):
    """Both groups of the sweep are dealt out in blocks: 0 and 2 to process 0, 1 and 3 (the
    partial one) to process 1. `run` deals out its blocks through the same run_group; its own
    summary line is not run in a cluster here.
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
        assert_same(load_run(one, robot="two-wheeler", physics=physics), group)
    # process 0 alone prints the summary
    assert "mean velocity" in results[0].stdout and "mean velocity" not in results[1].stdout


def test_a_run_over_two_processes_gives_the_run_folder_of_one_process(tmp_path):
    """`run` end to end over a cluster: 26 trials in blocks of 8 (0 and 2 to process 0, 1 and 3
    to process 1), joined into one ordinary run folder; process 0 alone prints the summary, and
    its steps/s is the cluster's (every part's steps over the slowest part's chunk time).
    """
    one, two = tmp_path / "one", tmp_path / "two"
    r = cli(*RUN, "--out", one, **ONE_DEVICE)
    assert r.returncode == 0, r.stderr
    results = cluster([*RUN, "--out", two], 2)
    for r in results:
        assert r.returncode == 0, r.stderr
    run = load_run(two)
    assert_same(load_run(one), run)
    assert run.meta["status"] == "complete" and run.meta["processes"] == 2
    assert not (two / "parts").exists()
    timing = run.meta["timing"]
    parts = timing["per_process"]
    assert [t["process"] for t in parts] == [0, 1]
    assert [t["physics_steps"] for t in parts] == [16 * 2400, 10 * 2400]  # 12 periods of 200 steps
    slowest = max(t["physics_steps"] / t["steps_per_s"] for t in parts)
    assert timing["steps_per_s"] == pytest.approx(timing["physics_steps"] / slowest)
    assert f"{timing['steps_per_s']:,.0f} physics steps/s" in results[0].stdout
    assert results[1].stdout == ""


def test_cluster_options_are_checked():
    assert_usage_error(cli(*RUN, "--out", "x", "--processes", "2"), "--coordinator")
    assert_usage_error(
        cli(*RUN, "--out", "x", "--processes", "2", "--process-id", "2", "--coordinator",
            "localhost:1"),
        "--process-id must be 0 .. 1",
    )  # fmt: skip
    assert_usage_error(cli(*RUN, "--out", "x", "--process-id", "1"), "--processes")
