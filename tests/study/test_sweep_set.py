"""`sweep --set KEY=VALUE`: a sweep file's keys overridden on the command line, checked as the
file is, recorded in the sweep folder and required of a resume.
"""

import json

import pytest
from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.study.spec import SweepError, load_sweep

FILE = """
name = "s"
minutes = 0.05
period_s = 1.0
seed = 3

[[grid]]
robots = ["two-wheeler", "snake-4"]
strategies = ["random", "normal"]
epsilon = [0.2]
trials = 4
"""


@pytest.fixture
def sweep_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(FILE)
    return path


def test_top_level_and_grid_keys_are_overridden(sweep_file):
    s = load_sweep(sweep_file, ["trials=2", "robots=two-wheeler", "minutes=0.1",
                                "epsilon=[0.1, 0.3]", "seed=9"])  # fmt: skip
    assert s.minutes == 0.1 and s.seed == 9
    assert {c.robot for c in s.cells} == {"two-wheeler"}
    assert {c.trials for c in s.cells} == {2}
    assert sorted({c.epsilon for c in s.cells if c.strategy == "normal"}) == [0.1, 0.3]
    s = load_sweep(sweep_file, ["robots=two-wheeler,snake-4", "strategies=accelerated"])
    assert {(c.robot, c.strategy) for c in s.cells} == {("two-wheeler", "accelerated"),
                                                        ("snake-4", "accelerated")}  # fmt: skip
    assert load_sweep(sweep_file, []) == load_sweep(sweep_file)


@pytest.mark.parametrize(
    "item,words",
    [
        ("trial=2", ["unknown key 'trial'"]),
        ("trials", ["give KEY=VALUE"]),
        ("trials=0", ["trials must be >= 1"]),
        ("epsilon=2", ["epsilon must be in [0, 1], not 2"]),
        ("robots=no-such-robot", ["unknown robot"]),
        ("engine=cuda", ["engine must be one of"]),
    ],
)
def test_bad_overrides_are_the_files_own_one_line_errors(sweep_file, item, words):
    with pytest.raises(SweepError) as e:
        load_sweep(sweep_file, [item])
    assert "\n" not in str(e.value)
    for w in words:
        assert w in str(e.value)


@pytest.mark.parametrize(
    "item,word",
    [("trial=2", "unknown key 'trial'"), ("epsilon=2", "epsilon must be in [0, 1], not 2"),
     ("trials", "give KEY=VALUE")],
)
def test_the_command_line_refuses_an_unknown_key_or_bad_value_in_one_line(sweep_file, tmp_path,
                                                                          item, word):  # fmt: skip
    """`sweep --set` with an unknown field or a bad value: exit 2, one line, nothing written."""
    out = tmp_path / "x"
    for flags in ([], ["--dry-run"]):
        assert_usage_error(cli_inline("sweep", sweep_file, "--out", out, "--set", item, *flags),
                           word)  # fmt: skip
    assert not out.exists()


def test_the_command_line_records_overrides_and_a_resume_must_repeat_them(sweep_file, tmp_path):
    r = cli_inline("sweep", sweep_file, "--out", tmp_path / "x", "--set", "trials=0")
    assert_usage_error(r, "trials must be >= 1")
    r = cli_inline("sweep", sweep_file, "--out", tmp_path / "x", "--set", "trials=1", "--dry-run")
    assert r.returncode == 0 and "4 cells, 4 trials" in r.stdout, r.stdout
    out = tmp_path / "out"
    r = cli_inline("sweep", sweep_file, "--out", out, "--quiet", "--set", "trials=1",
            "--set", "robots=two-wheeler")  # fmt: skip
    assert r.returncode == 0, r.stderr
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["overrides"] == ["trials=1", "robots=two-wheeler"]
    assert manifest["n_trials"] == 2 and list(manifest["groups"]) == ["two-wheeler__realistic"]
    r = cli_inline("sweep", sweep_file, "--out", out, "--resume", "--quiet")
    assert_usage_error(r, "--set trials=1 --set robots=two-wheeler", "resume it with the same")
