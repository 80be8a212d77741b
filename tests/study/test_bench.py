"""`mjx-atron bench` on CPU at small sizes."""

import json
import os

import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli, cli_inline

from mjx_atron.study.bench import overhead_line


@pytest.mark.slow
def test_bench_measures_mjx_and_native_mujoco_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    # 1 s periods: a chunk of 200 steps (and as many bare ones), not the paper's 1,400
    r = cli("bench", "--robots", "two-wheeler", "--batches", "2", "--native-batch", "8",
            "--overhead-at", "2", "--period", "1", "--out", out)  # fmt: skip
    assert r.returncode == 0, r.stderr
    result = json.loads(out.read_text())
    engines = [row["engine"] for row in result["rows"]]
    assert engines == [f"native-{os.cpu_count()}threads", "jax-cpu"]  # warp: only on a GPU
    for row in result["rows"]:
        assert row["robot"] == "two-wheeler" and row["timestep"] == 0.005
        assert row["period_s"] == 1.0
        assert row["steps_per_s"] > 0 and row["run_s"] > 0
        np.testing.assert_allclose(row["steps_per_s"], row["steps"] / row["run_s"])
        np.testing.assert_allclose(row["periods_per_s"], row["steps_per_s"] / 200)
        sim_h = row["steps"] * row["timestep"] / 3600
        np.testing.assert_allclose(row["trial_hours_per_hour"], sim_h / (row["run_s"] / 3600))
    native = result["rows"][0]  # the median of its timed rollouts, all of them recorded
    assert len(native["run_s_each"]) == 3 and native["run_s"] == np.median(native["run_s_each"])
    mjx_row = next(row for row in result["rows"] if row["engine"] == "jax-cpu")
    assert mjx_row["compile_s"] > 0 and mjx_row["batch"] == 2 and mjx_row["steps"] == 2 * 200
    # the bare physics of the same number of steps was timed beside the chunk (on a CPU, where
    # MJX's solver exits early, its share is noise: the bare steps take other contacts), and
    # without a compile in its timed call (that would be hundreds of times the chunk)
    assert 0 < mjx_row["physics_only_s"] < 5 * mjx_row["run_s"]
    np.testing.assert_allclose(
        mjx_row["overhead_share"], 1.0 - mjx_row["physics_only_s"] / mjx_row["run_s"]
    )
    sign = "outside bare physics" if mjx_row["overhead_share"] >= 0 else "no overhead share"
    assert sign in r.stdout
    ratio = result["ratios"]["two-wheeler"]["jax-cpu"]
    assert ratio["ratio"] == mjx_row["steps_per_s"] / ratio["native_steps_per_s"]
    assert result["environment"]["device"].startswith("cpu") and "commit" in result["environment"]
    assert "two-wheeler: jax-cpu" in r.stdout and "native-" in r.stdout


def test_the_overhead_line_says_when_bare_physics_was_slower_than_the_chunk():
    def line(physics_s):
        row = {"robot": "two-wheeler", "batch": 2, "run_s": 1.0, "physics_only_s": physics_s}
        return overhead_line({**row, "overhead_share": 1.0 - physics_s})

    assert line(0.75).endswith("25.0% of a chunk's time is outside bare physics (0.75 of 1.00 s)")
    assert "bare physics took longer than the chunk (16.00 against 1.00 s)" in line(16.0)
    assert "%" not in line(16.0)


def test_bench_rejects_bad_input():
    assert_usage_error(cli_inline("bench", "--batches", "1,x"), "--batches")
    assert_usage_error(cli_inline("bench", "--robots", "tripod"), "tripod")
    assert_usage_error(cli_inline("bench", "--period", "0"), "--period", "> 0")
