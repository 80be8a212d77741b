"""`mjx-atron bench` on CPU at small sizes, and memory-based block sizing."""

import json
import os

import jax
import numpy as np
from cli_helpers import assert_usage_error, cli

from mjx_atron.model import build_robot
from mjx_atron.morphology import get_robot
from mjx_atron.runner import (
    BatchRunner,
    lanes_that_fit,
    program_bytes,
    stack_params,
    trial_key,
)
from mjx_atron.trial import Trial, TrialConfig, strategy_params


def test_bench_measures_mjx_and_native_mujoco_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    r = cli("bench", "--robots", "two-wheeler", "--batches", "2", "--native-batch", "8",
            "--overhead-at", "2", "--out", out)  # fmt: skip
    assert r.returncode == 0, r.stderr
    result = json.loads(out.read_text())
    engines = [row["engine"] for row in result["rows"]]
    assert engines == [f"native-{os.cpu_count()}threads", "mjx-cpu"]
    for row in result["rows"]:
        assert row["robot"] == "two-wheeler" and row["timestep"] == 0.005
        assert row["steps_per_s"] > 0 and row["run_s"] > 0
        np.testing.assert_allclose(row["steps_per_s"], row["steps"] / row["run_s"])
        sim_h = row["steps"] * row["timestep"] / 3600
        np.testing.assert_allclose(row["trial_hours_per_hour"], sim_h / (row["run_s"] / 3600))
    mjx_row = next(row for row in result["rows"] if row["engine"] == "mjx-cpu")
    assert mjx_row["compile_s"] > 0 and mjx_row["batch"] == 2
    # the bare physics of the same number of steps was timed beside the chunk (on a CPU, where
    # MJX's solver exits early, its share is noise: the bare steps take other contacts)
    assert mjx_row["physics_only_s"] > 0
    np.testing.assert_allclose(
        mjx_row["overhead_share"], 1.0 - mjx_row["physics_only_s"] / mjx_row["run_s"]
    )
    assert "outside bare physics" in r.stdout
    ratio = result["ratios"]["two-wheeler"]
    assert ratio["ratio"] == mjx_row["steps_per_s"] / ratio["native_steps_per_s"]
    assert result["environment"]["device"].startswith("cpu") and "commit" in result["environment"]
    assert "two-wheeler: MJX" in r.stdout and "native-" in r.stdout


def test_bench_rejects_bad_input():
    assert_usage_error(cli("bench", "--batches", "1,x"), "--batches")
    assert_usage_error(cli("bench", "--robots", "tripod"), "tripod")


def test_memory_sizing_narrows_a_block_that_does_not_fit():
    # RUN's program in tests/test_reliability.py (robot, period, chunk, lanes): often cached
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
