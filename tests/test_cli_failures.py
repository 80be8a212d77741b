"""Every command driven into a write failure (a folder it cannot write, a path that is a file) and
a missing input: one line on stderr, exit code 2, no traceback, nothing left behind.
"""

import os
from pathlib import Path

import pytest
from cli_helpers import RUN, assert_usage_error, cli_inline

# a folder even root cannot write into: sysfs refuses new entries
UNWRITABLE = Path("/sys")


def _refuses_writes(folder: Path) -> bool:
    try:
        (folder / f"mjx-atron-probe-{os.getpid()}").mkdir()
    except OSError:
        return True
    (folder / f"mjx-atron-probe-{os.getpid()}").rmdir()
    return False


needs_unwritable = pytest.mark.skipif(not _refuses_writes(UNWRITABLE),
                                      reason=f"{UNWRITABLE} takes writes here")  # fmt: skip

COMMANDS = {
    "run": lambda out: [*RUN, "--out", out],
    "sweep": lambda out: ["sweep", "sweeps/quick.toml", "--out", out, "--quiet"],
    "landscape": lambda out: ["landscape", "two-wheeler", "--out", out],
    "report": lambda out: ["report", "sweeps", "--out", out],
    "bench": lambda out: ["bench", "--robots", "two-wheeler", "--out", out],
    "show": lambda out: ["show", "two-wheeler", "--out", out],
    "show-mjcf": lambda out: ["show", "two-wheeler", "--mjcf", out],
    "record": lambda out: ["record", "--robot", "two-wheeler", "--controller", "SLR", "--out", out],
    "render": lambda out: ["render", "--robot", "two-wheeler", "--controller", "SLR", "--out", out],
    "morphologies": lambda out: ["morphologies", "random", "--count", "1", "--modules", "3",
                                 "--quiet", "--out", out],  # fmt: skip
}
SUFFIX = {"bench": ".json", "show": ".png", "show-mjcf": ".xml", "record": ".mcap",
          "render": ".gif"}  # fmt: skip


@needs_unwritable
@pytest.mark.parametrize("command", COMMANDS)
def test_an_unwritable_output_folder_is_one_line(command):
    out = UNWRITABLE / f"mjx-atron-test{SUFFIX.get(command, '')}"
    r = cli_inline(*COMMANDS[command](out))
    assert_usage_error(r, str(UNWRITABLE))
    assert not out.exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_under_a_file_is_one_line(tmp_path, command):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    out = blocker / f"out{SUFFIX.get(command, '')}"
    r = cli_inline(*COMMANDS[command](out), cwd=Path(__file__).resolve().parent.parent)
    assert_usage_error(r, str(blocker))
    assert blocker.read_text() == "not a folder\n"


@pytest.mark.parametrize(
    "args,words",
    [
        (["sweep", "no-such.toml", "--out", "x"], ["no-such.toml", "no such sweep file"]),
        (["run", "--morphology", "no-such.json", "--out", "x"], ["no-such.json"]),
        (["report", "no-such-folder"], ["no-such-folder", "not a folder"]),
        (["record", "--run", "no-such-run", "--out", "x.mcap"], ["no-such-run"]),
        (["landscape", "--morphology", "no-such.json"], ["no-such.json"]),
    ],
)
def test_a_missing_input_is_one_line(tmp_path, args, words):
    assert_usage_error(cli_inline(*args, cwd=tmp_path), *words)


def test_resume_of_a_folder_that_does_not_exist_says_it_starts_it(tmp_path):
    """--resume on a missing folder starts the run and says so (a job script can always pass
    --resume); the run is the ordinary one.
    """
    out = tmp_path / "runs" / "new"  # (runs/ is missing too: made with it)
    r = cli_inline(*RUN, "--out", out, "--resume", "--trials", "2")
    assert r.returncode == 0, r.stderr
    assert f"--resume: {out} does not exist yet; starting it" in r.stderr
    assert (out / "reward.npy").is_file()


def test_a_dry_run_on_an_existing_sweep_folder_shows_what_a_resume_would_do(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('name = "s"\nminutes = 0.05\nperiod_s = 1.0\n[[grid]]\n'
                     'robots = ["two-wheeler"]\nstrategies = ["random"]\ntrials = 2\n')  # fmt: skip
    out = tmp_path / "out"
    r = cli_inline("sweep", sweep, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    r = cli_inline("sweep", sweep, "--out", out, "--dry-run", "--force")
    assert r.returncode == 0, r.stderr
    assert "1 cells, 2 trials" in r.stdout
    assert "a --resume would run the remaining 0 trial-periods" in r.stdout
    assert "two-wheeler__realistic: complete" in r.stdout
    assert "--force would delete" in r.stdout and (out / "sweep.json").is_file()
