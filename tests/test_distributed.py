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

# Four blocks of 8 lanes (26 trials), 1 s periods, chunks of 3 periods.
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
trials = 5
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


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    r = cli(*RUN, "--out", out, **ONE_DEVICE)
    assert r.returncode == 0, r.stderr
    return out


def test_three_processes_give_one_run_folder_with_the_same_numbers(reference, tmp_path):
    out = tmp_path / "run"
    results = cluster([*RUN, "--out", out], 3)
    for r in results:
        assert r.returncode == 0, r.stderr
    # blocks 0 and 3 (10 trials) ran in process 0, block 1 in process 1, block 2 in process 2
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["layout"] == "arrays"
    assert meta["processes"] == 3 and meta["lanes"] == 8 and meta["config"]["n_trials"] == 26
    per_process = meta["timing"]["per_process"]
    assert [t["process"] for t in per_process] == [0, 1, 2]
    assert sum(t["physics_steps"] for t in per_process) == meta["timing"]["physics_steps"]
    assert not (out / "parts").exists()
    assert_same(load_run(out), load_run(reference))
    # process 0 alone prints the summary
    assert "mean velocity" in results[0].stdout
    assert all("mean velocity" not in r.stdout for r in results[1:])


def test_a_sweep_over_two_processes_matches_one(tmp_path):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text(SWEEP)
    one = tmp_path / "one"
    r = cli("sweep", sweep, "--out", one, "--quiet", **ONE_DEVICE)
    assert r.returncode == 0, r.stderr
    two = tmp_path / "two"
    for r in cluster(["sweep", sweep, "--out", two, "--quiet"], 2):
        assert r.returncode == 0, r.stderr
    assert json.loads((two / "sweep.json").read_text())["status"] == "complete"
    for physics in ("realistic", "ussr2008"):  # two groups, each 10 trials in blocks 0 and 1
        a = load_run(one, robot="two-wheeler", physics=physics)
        b = load_run(two, robot="two-wheeler", physics=physics)
        assert b.meta["processes"] == 2
        assert_same(a, b)


def test_cluster_options_are_checked():
    assert_usage_error(cli(*RUN, "--out", "x", "--processes", "2"), "--coordinator")
    assert_usage_error(
        cli(*RUN, "--out", "x", "--processes", "2", "--process-id", "2", "--coordinator",
            "localhost:1"),
        "--process-id must be 0 .. 1",
    )  # fmt: skip
    assert_usage_error(cli(*RUN, "--out", "x", "--process-id", "1"), "--processes")
