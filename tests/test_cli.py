"""The mjx-atron command as a user runs it: real subprocesses, real files."""

import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from cli_helpers import ROOT, assert_usage_error, cli, cli_inline
from PIL import Image

import mjx_atron
from mjx_atron.cli import build_parser
from mjx_atron.core.reference import greedy_replay_mismatches


def test_robots_lists_the_seven_paper_robots_with_module_counts():
    r = cli_inline("robots")
    assert r.returncode == 0, r.stderr
    counts = {
        ln.split()[0]: int(ln.split()[1]) for ln in r.stdout.splitlines()[1:] if ln[:1] != "m"
    }
    assert counts == {
        "two-wheeler": 3,
        "snake-4": 4,
        "bipedal": 5,
        "crawler": 5,
        "tripedal": 6,
        "quadrupedal": 8,
        "walker": 12,
    }
    assert "millipede" in r.stdout


def test_show_writes_a_picture_and_the_mjcf(tmp_path):
    png, xml = tmp_path / "q.png", tmp_path / "q.xml"
    r = cli("show", "quadrupedal", "--out", png, "--mjcf", xml, "--size", "320x240")
    assert r.returncode == 0, r.stderr
    image = np.asarray(Image.open(png).convert("RGB"), float)
    assert image.shape == (240, 320, 3)
    assert image.std() > 10  # not blank
    # the robot's blue and red hemispheres are in the picture
    red = (image[..., 0] > 150) & (image[..., 1] < 110) & (image[..., 2] < 110)
    blue = (image[..., 2] > 150) & (image[..., 0] < 110)
    assert red.sum() > 100 and blue.sum() > 100
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.nu == 8 and model.njnt == 9


@pytest.mark.parametrize(
    "args,words",
    [
        (["--robot", "two-wheeler", "--alpha", "0"], ["alpha", "(0, 1]"]),
        (["--robot", "two-wheeler", "--alpha", "1.5"], ["alpha"]),
        (["--robot", "two-wheeler", "--alpha", "abc"], ["alpha", "number"]),
        (["--robot", "two-wheeler", "--epsilon", "-0.1"], ["epsilon"]),
        (["--robot", "two-wheeler", "--trials", "0"], ["trials"]),
        (["--robot", "two-wheeler", "--trials", "9" * 400], ["trials", "at most"]),
        (["--robot", "two-wheeler", "--minutes", "0.05"], ["minutes"]),
        (["--robot", "two-wheeler", "--strategy", "greedy"], ["strategy"]),
        (["--robot", "two-wheeler", "--physics", "ode"], ["physics"]),
        (["--robot", "two-wheeler", "--q-init", "1,2"], ["q-init"]),
        (["--robot", "tank"], ["tank"]),
        (["--morphology", "missing.json"], ["missing.json"]),
        (["--robot", "two-wheeler", "--morphology", "x.json"], ["not allowed"]),
    ],
)
def test_run_rejects_bad_input_in_one_line(tmp_path, args, words):
    out = tmp_path / "out"
    r = cli_inline("run", *args, "--out", out, cwd=tmp_path)
    assert_usage_error(r, *words)
    assert not out.exists()


def main_in_new_process(args, modules):
    """main(args) in a new interpreter, which then prints its exit code and which of `modules`
    it loaded (sorted): `rc [names]` as its last line of stdout.
    """
    code = ("import sys; from mjx_atron.cli import main; rc = main(sys.argv[2:]); "
            "print(rc, sorted(m for m in sys.argv[1].split(',') if m in sys.modules))")  # fmt: skip
    return subprocess.run([sys.executable, "-c", code, ",".join(modules), *args],
                          capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)  # fmt: skip


def test_a_bad_flag_is_reported_before_jax_loads():
    """A bad flag is reported before the library is imported: one line at once, not seconds."""
    r = main_in_new_process(["run", "--trials", "x", "--out", "o"], ("jax", "mujoco", "scipy"))
    assert r.stdout.strip() == "2 []", (r.stdout, r.stderr)
    assert (
        r.stderr.strip()
        == "error: mjx-atron run: argument --trials: trials must be a number, not 'x'"
    )


NO_JAX = ("jax", "mujoco")


@pytest.mark.parametrize(
    "args, out, unloaded",
    [
        (["robots"], "two-wheeler", NO_JAX),
        (["runs", "nowhere"], "error: nowhere is not a folder", NO_JAX),
        (["run", "--robot", "nope", "--out", "o"], "error: unknown robot 'nope'", NO_JAX),
        (["run", "--robot", "two-wheeler", "--out", "tests"], "error: output folder tests already",
         NO_JAX),
        # (a sweep file's checks load jax and mujoco, not MJX)
        (["sweep", "sweeps/quick.toml", "--out", "tests"], "error: output folder tests already",
         ("mujoco.mjx",)),
        (["sweep", "sweeps/quick.toml", "--dry-run", "--out", "o"], "27 trials", ("mujoco.mjx",)),
    ],
)  # fmt: skip
def test_commands_that_end_before_any_trial_never_load_mjx(args, out, unloaded):
    """Listing robots or run folders, a sweep's dry run, a run's bad robot or existing --out: at
    once, without MJX's seconds of imports (a command configures jax once its flags are checked).
    """
    r = main_in_new_process(args, unloaded)
    assert r.stdout.strip().splitlines()[-1] in ("0 []", "2 []"), (r.stdout, r.stderr)
    assert out in r.stdout + r.stderr, (r.stdout, r.stderr)


def test_run_rejects_invalid_morphology_file_naming_the_module(tmp_path):
    bad = {
        "name": "bad",
        "connections": "auto",
        "modules": [
            {"name": "a", "lattice": [0, 0, 0], "axis": "+x"},
            {"name": "b", "lattice": [1, 1, 0], "axis": "-x"},
        ],
    }
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    r = cli_inline("run", "--morphology", path, "--out", tmp_path / "out")
    assert_usage_error(r, "'a'", "'b'")
    path.write_text("{not json")
    assert_usage_error(
        cli_inline("run", "--morphology", path, "--out", tmp_path / "out"), "JSON"
    )


def test_run_never_touches_an_existing_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    r = cli_inline("run", "--robot", "two-wheeler", "--out", out)
    assert_usage_error(r, "already exists")
    assert [p.name for p in out.iterdir()] == ["precious.txt"]
    assert (out / "precious.txt").read_text() == "keep me"


def test_show_refuses_to_overwrite(tmp_path):
    png = tmp_path / "robot.png"
    png.write_bytes(b"old")
    assert_usage_error(cli_inline("show", "two-wheeler", "--out", png), "already exists")
    assert png.read_bytes() == b"old"


def test_run_defaults_are_the_papers_period_alpha_and_epsilon():
    args = build_parser().parse_args(["run", "--robot", "two-wheeler", "--out", "x"])
    assert (args.period, args.minutes, args.trials) == (7.0, 60.0, 10)
    assert (args.alpha, args.epsilon, args.strategy) == (0.1, 0.2, "accelerated")
    assert args.physics == "realistic" and args.reward == "3d"


@pytest.mark.slow
def test_run_writes_a_run_folder_that_numpy_reads(tmp_path, ussr2008_run_program):
    out = tmp_path / "run"
    r = cli(
        "run",
        "--robot",
        "two-wheeler",
        "--trials",
        "3",
        "--minutes",
        "0.19",  # 11 periods: the last of 4 chunks of 3 runs past the end and is cut off
        "--period",
        "1",
        "--seed",
        "4",
        "--physics",
        "ussr2008",
        "--strategy",
        "accelerated",
        "--epsilon",
        "0",
        "--out",
        out,
        "--chunk",
        "3",
    )  # the program of the ussr2008 groups in tests/test_reliability.py's sweep: often cached
    assert r.returncode == 0, r.stderr
    assert "mean velocity" in r.stdout and "steps/s" in r.stdout
    run = mjx_atron.load_run(out)
    assert run.reward.shape == (3, 11) and run.reward.dtype == np.float32
    assert run.action.shape == (3, 11, 3)
    assert set(np.unique(run.action)) <= {0, 1, 2}
    assert run.period_s == 1.0
    assert run.trials[1] == {
        "index": 1,
        "robot": "two-wheeler",
        "strategy": "accelerated",
        "alpha": 0.1,
        "epsilon": 0.0,
        "seed": 4,
        "q_init": None,
        "cell": 0,
        "physics": "ussr2008",
    }
    # the initial phase: every module tries each action once in the first three periods
    assert all(sorted(run.action[t, :3, m]) == [0, 1, 2] for t in range(3) for m in range(3))
    # with epsilon 0, the recorded actions are Algorithm 1's, replayed from the recorded rewards
    for t in range(3):
        assert greedy_replay_mismatches(run.reward[t], run.action[t], 0.1, True) == []
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["periods_done"] == 11
    assert meta["environment"]["jax"] and meta["environment"]["mujoco"] == mujoco.__version__
    # plain numpy reads the arrays without this package
    np.testing.assert_array_equal(np.load(out / "reward.npy"), run.reward)


def test_every_option_of_run_and_sweep_has_help_and_shows_its_default():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    for name in ("run", "sweep"):
        text = sub[name].format_help()
        for action in sub[name]._actions:
            if action.dest == "help":
                continue
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"
            d = action.default
            if action.option_strings and not (d is None or d is False or d == []):
                assert "default" in sub[name]._get_formatter()._get_help_string(action), action
        assert "default: 0.2" in text if name == "run" else "docs/sweep-format.md" in text


def test_version():
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"mjx-atron {mjx_atron.__version__}"
