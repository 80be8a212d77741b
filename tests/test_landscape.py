"""The controller landscape: the two-wheeler's best controllers drive both wheels the same way."""

import csv
import time

import numpy as np
import pytest

from mjx_atron.landscape import (
    CheckpointError,
    compute_landscape,
    controller_space,
    write_landscape,
)
from mjx_atron.morphology import get_robot


def test_controller_space_enumerates_or_samples_with_extras():
    codes, full = controller_space(3, 1000)
    assert full and len(codes) == 27 and len({tuple(c) for c in codes}) == 27
    codes, full = controller_space(12, 50, extra=["LLLLLLLLLLLL"])
    assert not full and 50 <= len(codes) <= 51 and [2] * 12 in codes.tolist()


def test_two_wheeler_best_controllers_drive_both_wheels_the_same_way(tmp_path):
    morph = get_robot("two-wheeler")
    land = compute_landscape(morph, "realistic", periods=2, repeats=1, batch=8)  # as below
    write_landscape(land, morph, tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "landscape.csv")))
    assert len(rows) == 27
    v = [float(r["mean_velocity"]) for r in rows]
    assert v == sorted(v, reverse=True)
    # The wheels face opposite ways (axes -y and +y): "the same way" is one R and one L.
    top = [r["controller"] for r in rows[:6]]
    assert all({c[1], c[2]} == {"R", "L"} for c in top), top
    optimal = [r["controller"] for r in rows if r["optimal"] == "1"]
    assert optimal and all({c[1], c[2]} == {"R", "L"} for c in optimal)
    assert v[0] > 2 * np.median(v)
    assert (tmp_path / "landscape.png").stat().st_size > 10_000


class Interrupted(Exception):
    pass


def test_an_interrupted_landscape_continues_to_the_numbers_of_an_uninterrupted_one(tmp_path):
    morph, args = get_robot("two-wheeler"), dict(periods=2, repeats=1, batch=8)
    whole = compute_landscape(morph, "realistic", **args)
    partial, lines = tmp_path / "land.partial.npz", []

    def stop_after_two_saves(line):
        lines.append(line)
        if len(lines) == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        compute_landscape(morph, "realistic", **args, checkpoint=partial, save_every_s=0,
                          log=stop_after_two_saves)  # fmt: skip
    assert lines[1].startswith("16 of 27 runs")
    with pytest.raises(CheckpointError, match=r"repeats, runs differ: it has repeats=1"):
        compute_landscape(morph, "realistic", periods=2, repeats=2, checkpoint=partial)
    lines.clear()
    # batch 27 asked for: the checkpoint's batch of 8 is kept, so the lanes are the same
    t = time.perf_counter()
    resumed = compute_landscape(morph, "realistic", periods=2, repeats=1, batch=27,
                                checkpoint=partial, log=lines.append)  # fmt: skip
    this_call = time.perf_counter() - t
    assert lines[0].endswith("16 of 27 runs done")
    # its time and calls count the interrupted call too
    assert (whole.calls, resumed.calls) == (1, 2) and resumed.wall_s > this_call
    np.testing.assert_array_equal(resumed.mean_velocity, whole.mean_velocity)
    np.testing.assert_array_equal(resumed.std_velocity, whole.std_velocity)
    assert resumed.controllers == whole.controllers
