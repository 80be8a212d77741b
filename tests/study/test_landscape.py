"""The controller landscape: the two-wheeler's best controllers drive both wheels the same way."""

import csv
import time

import numpy as np
import pytest

from mjx_atron.analysis.stats import code_to_letters
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.landscape import (
    CheckpointError,
    Evaluator,
    _load_checkpoint,
    _save_checkpoint,
    checkpoint_files,
    checkpoint_progress,
    compute_landscape,
    controller_space,
    letters,
    precompute_sample,
    sampled_codes,
    warmup_actions,
    write_landscape,
)


def test_controller_space_enumerates_or_samples_with_extras():
    codes, full = controller_space(3, 1000)
    assert full and len(codes) == 27 and len({tuple(c) for c in codes}) == 27
    codes, full = controller_space(12, 50, extra=["LLLLLLLLLLLL"])
    assert not full and 50 <= len(codes) <= 51 and [2] * 12 in codes.tolist()


@pytest.mark.slow
def test_two_wheeler_best_controllers_drive_both_wheels_the_same_way(tmp_path, landscape_program):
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


@pytest.mark.slow
def test_an_interrupted_landscape_continues_to_the_numbers_of_an_uninterrupted_one(
    tmp_path, landscape_program
):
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


@pytest.mark.slow
def test_a_sample_computed_before_its_extras_gives_the_landscape_computed_in_one_go(
    tmp_path, landscape_program
):
    """A sampled landscape's sample can run before the trials that name the extras (the
    walker's, on a CPU, while its trials wait for a GPU): the landscape that then continues
    from it with the extras has the numbers of one computed in one go.
    """
    morph, args = get_robot("two-wheeler"), dict(periods=2, repeats=1, batch=8, limit=10)
    sample = set(code_to_letters(sampled_codes(3, 10), 3))
    outside = sorted({"SRL", "RLS", "LLL", "SSS", "RRL"} - sample)[:2]
    extra = outside + [sorted(sample)[0]]  # two the sample lacks, one it has
    whole = compute_landscape(morph, "realistic", extra=extra, **args)
    assert not whole.enumerated and len(outside) == 2
    assert set(whole.controllers) == sample | set(outside) and len(whole.controllers) == 12
    assert whole.controllers == letters(controller_space(3, 10, extra)[0])  # in code order
    partial = tmp_path / "land.partial.npz"
    sample_only = tmp_path / "sample-only"
    sample_only.mkdir()
    precompute_sample(morph, "realistic", checkpoint=sample_only / "land.partial.npz", **args)
    assert checkpoint_progress(sample_only / "land.partial.npz") == (10, 10)
    assert not checkpoint_files(sample_only / "land.partial.npz")[1].exists()
    (sample_only / "land.partial.npz").rename(partial)
    lines = []
    split = compute_landscape(morph, "realistic", extra=extra, **args, checkpoint=partial,
                              log=lines.append)  # fmt: skip
    assert lines[0].endswith("10 of 10 runs done")  # the sample was not run again
    assert split.controllers == whole.controllers and split.calls == 2
    np.testing.assert_array_equal(split.mean_velocity, whole.mean_velocity)
    np.testing.assert_array_equal(split.std_velocity, whole.std_velocity)
    assert [p.exists() for p in checkpoint_files(partial)] == [True, True]  # the caller's to remove
    with pytest.raises(CheckpointError, match="repeats, runs differ"):
        precompute_sample(morph, "realistic", checkpoint=partial, **dict(args, repeats=2))
    with pytest.raises(ValueError, match="there is no sample"):
        precompute_sample(morph, "realistic", checkpoint=partial, **dict(args, limit=27))


@pytest.mark.slow
def test_a_warm_up_runs_its_actions_before_the_controller(landscape_program):
    """A warm-up of W periods of the controller itself gives the last periods of a run W periods
    longer without one; warm-up actions are each run's own, drawn from its code and repeat.
    """
    morph = get_robot("two-wheeler")
    codes = np.array([[0, 2, 1], [0, 1, 2], [1, 1, 1]], np.int32)
    yaw = np.array([0.3, 1.1, 2.0], np.float32)
    # the run W = 1 period longer: the landscape program above (2 periods, batches of 8), cached;
    # the warmed runs in batches of 8 too: a program of another batch size rounds otherwise, and
    # the contacts make that 7% of a velocity here (batches of 3 against 8)
    plain = Evaluator(morph, "realistic", 2).velocities(codes, yaw, batch=8)
    warmed = Evaluator(morph, "realistic", 1, warmup=1)
    v = warmed.velocities(codes, yaw, batch=8, warm=codes[:, None, :])
    np.testing.assert_allclose(v, plain[:, 1:], rtol=1e-5, atol=1e-7)
    with pytest.raises(ValueError, match="warm must be"):
        warmed.velocities(codes, yaw, batch=3)
    a = warmup_actions(np.array([5, 7]), 2, 4, 3, seed=1)
    assert a.shape == (4, 4, 3) and set(np.unique(a)) <= {0, 1, 2}
    np.testing.assert_array_equal(a[2:], warmup_actions(np.array([7]), 2, 4, 3, seed=1))
    assert not np.array_equal(a[0], a[1])  # the repeats differ


def test_a_checkpoint_from_before_a_config_field_was_added_still_matches(tmp_path):
    """A checkpoint names its trial config by repr; one written before TrialConfig gained a field
    (the paper study's walker samples: no engine, contacts, rows or module_clocks) holds that
    field's default, so it continues; a config that differs in a real field does not.
    """
    path = tmp_path / "land.partial.npz"
    old = {"robot": "walker", "config": "TrialConfig(period_s=7.0, settle_s=2.0, reward='3d')"}
    _save_checkpoint(path, old, np.zeros((4, 3), np.float32), 2, 8, 1.5, 1)
    now = dict(old, config=repr(TrialConfig(period_s=7.0, settle_s=2.0)))
    assert now["config"] != old["config"]
    out, done, batch, spent, calls = _load_checkpoint(path, now, 4, 3)
    assert (out.shape, done, batch, spent, calls) == ((4, 3), 2, 8, 1.5, 1)
    for other in (
        TrialConfig(period_s=7.0, settle_s=2.0, engine="warp"),
        TrialConfig(period_s=3.5),
    ):
        with pytest.raises(CheckpointError, match=r"\(config differ: it has config="):
            _load_checkpoint(path, dict(old, config=repr(other)), 4, 3)
    for text in ("__import__('os').getcwd()", "TrialConfig(gravity=1)", "TrialConfig(period_s=x)"):
        with pytest.raises(CheckpointError, match="config differ"):
            _load_checkpoint(path, dict(old, config=text), 4, 3)
