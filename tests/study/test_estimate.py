"""`sweep --dry-run --estimate`: every batched program compiled and timed on this device, its
wall time extrapolated from the timed chunks, nothing written.
"""

import math

import pytest
from cli_helpers import assert_usage_error, cli, cli_inline

from mjx_atron.study.estimate import (
    ProgramEstimate,
    ProgramTiming,
    RoundTiming,
    SweepEstimate,
    extrapolate,
)
from mjx_atron.study.spec import load_sweep, program_count, sweep_programs

# two programs of cli_helpers.RUN's settings (two-wheeler, 1 s periods, chunks of 3, 8 lanes),
# the ones run_program and ussr2008_run_program put in the cache: 60 periods, 20 chunks
FILE = """
name = "tiny"
minutes = 1
period_s = 1.0
chunk_periods = 3

[[grid]]
robots = ["two-wheeler"]
physics = ["realistic", "ussr2008"]
strategies = ["accelerated"]
trials = 2
"""


@pytest.fixture
def sweep_file(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(FILE)
    return path


def test_a_program_takes_its_compile_then_each_round_as_long_as_its_timed_kind():
    full, last = RoundTiming(first_s=3.0, chunk_s=2.0), RoundTiming(first_s=1.5, chunk_s=1.0)
    # a round's first chunk as timed, the others steady
    assert full.seconds(5) == 3.0 + 4 * 2.0 and last.seconds(1) == 1.5
    # two full rounds and a last one of fewer blocks, five chunks each
    timing = ProgramTiming(compile_s=10.0, rounds=((2, full), (1, last)))
    assert extrapolate(timing, chunks=5) == 10.0 + 2 * 11.0 + (1.5 + 4 * 1.0)
    a = ProgramEstimate(["a"], 20, 8, 5, chunk_periods=3, period_s=1.0, timing=timing)
    alone = ProgramTiming(compile_s=10.0, rounds=((1, full),))
    b = ProgramEstimate(["b", "c"], 4, 8, 1, chunk_periods=3, period_s=1.0, timing=alone)
    assert a.total_s == 37.5 and b.total_s == 13.0 and b.name == "b+c"
    # 2 x 2 s + 1 s of chunks per 3 simulated seconds: 100 s a simulated minute
    assert a.s_per_simulated_minute == pytest.approx(100.0)
    assert SweepEstimate("cpu x2", [a, b], 1.0).total_s == 50.5


def test_the_programs_are_the_groups_or_packs_the_sweep_runs(sweep_file):
    sweep = load_sweep(sweep_file, ["physics=realistic", "robots=two-wheeler,snake-4,walker"])
    alone = [["two-wheeler__realistic"], ["snake-4__realistic"], ["walker__realistic"]]
    assert sweep_programs(sweep) == alone
    # packs of two, most trials first, then fewest modules: the walker left alone
    assert sweep_programs(sweep, 2) == [["two-wheeler__realistic", "snake-4__realistic"],
                                        ["walker__realistic"]]  # fmt: skip
    assert [program_count(sweep, p) for p in (0, 2, 4)] == [3, 2, 1]


def test_estimate_goes_with_dry_run_and_one_process(sweep_file, tmp_path):
    out = tmp_path / "out"
    assert_usage_error(cli_inline("sweep", sweep_file, "--out", out, "--estimate"),
                       "--estimate goes with --dry-run")  # fmt: skip
    r = cli_inline("sweep", sweep_file, "--out", out, "--dry-run", "--estimate", "--processes", "2")
    assert_usage_error(r, "--estimate", "one process")
    r = cli_inline("sweep", sweep_file, "--out", out, "--dry-run")  # no estimate: nothing compiled
    assert r.returncode == 0, r.stderr
    assert "--estimate measures how long it would take on this device" in r.stdout
    assert "estimated total" not in r.stdout and not out.exists()


@pytest.mark.slow
def test_a_dry_run_estimate_times_each_program_and_writes_nothing(
    sweep_file, tmp_path, run_program, ussr2008_run_program
):
    out = tmp_path / "out"
    r = cli("sweep", sweep_file, "--out", out, "--dry-run", "--estimate")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.split()[:1] == ["trials"])
    assert lines[head].split() == ["trials", "lanes", "compile", "s", "s/sim", "min", "estimate",
                                   "s", "program"]  # fmt: skip
    rows = [ln.split() for ln in lines[head + 1 : head + 3]]
    assert [r[5] for r in rows] == ["two-wheeler__realistic", "two-wheeler__ussr2008"]
    for trials, lanes, compile_s, per_minute, total, _ in rows:
        assert (trials, lanes) == ("2", "8")
        compile_s, per_minute, total = float(compile_s), float(per_minute), float(total)
        assert math.isfinite(total) and total > 0 and 0 <= compile_s < total
        # the run past the compile: about a simulated minute (the first chunk: a little more)
        assert per_minute > 0 and total - compile_s >= 0.5 * per_minute
    summary = lines[head + 3]
    assert summary.startswith("estimated total ") and "2 programs on cpu" in summary, summary
    total = float(summary.split()[2].replace(",", ""))
    assert total == pytest.approx(sum(float(r[4]) for r in rows), abs=0.15)  # (rounding)
    assert not out.exists()
