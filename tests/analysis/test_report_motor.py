"""A landscape is the trials' physics: its servo gain must be the one the trials ran."""

import dataclasses
import json

from report_sweep import make_sweep, report_asking_landscapes

from mjx_atron.sim import presets
from mjx_atron.study import ground_truth


def test_landscapes_of_another_servo_gain_are_neither_read_nor_computed(tmp_path, monkeypatch):
    """The synthetic groups record no gain, so they ran kv = 10 (as every run before the gain
    was recorded): a cache computed at kv = 50 is recomputed for realistic (kv = 10), and a
    ussr2008 group without a cache, in a version whose ussr2008 has kv = 50, gets no landscape
    rather than one of other physics; the report says why for both.
    """
    assert presets.PRESETS["realistic"].motor_kv == presets.UNRECORDED_MOTOR_KV
    stiff = dataclasses.replace(presets.PRESETS["ussr2008"], motor_kv=50.0)
    monkeypatch.setitem(presets.PRESETS, "ussr2008", stiff)
    sweep_dir, _ = make_sweep(tmp_path)
    json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")[1]
    meta = json.loads(json_path.read_text())
    json_path.write_text(json.dumps({**meta, "config": {"motor_kv": 50.0}}))
    for path in ground_truth.landscape_paths(sweep_dir, "two-wheeler", "ussr2008"):
        path.unlink()
    out, asked = report_asking_landscapes(sweep_dir, tmp_path / "r")
    # (the 4-active quadrupedal's cache, kv = 10, is read)
    assert [(robot, physics) for robot, physics, _, _ in asked] == [("two-wheeler", "realistic")]
    notes = json.loads((out / "summary.json").read_text())["landscape_notes"]
    assert "computed with the servo kv = 50, the trials ran kv = 10" in notes[
        "two-wheeler__realistic"]  # fmt: skip
    assert ("not computed: the trials ran the servo kv = 10, this version's `ussr2008` preset "
            "has kv = 50") in notes["two-wheeler__ussr2008"]  # fmt: skip
