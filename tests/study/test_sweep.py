"""Sweep files: validation, one batched program per robot, the sweep folder and load_run."""

import json
import tomllib
from pathlib import Path

import jax
import numpy as np
import pytest

import mjx_atron
from mjx_atron.study.results import RunFolderError, command_line
from mjx_atron.study.spec import SweepError, TrialSpec, load_sweep, parse_sweep
from mjx_atron.study.sweep import execute_sweep

GOOD = {
    "name": "t",
    "minutes": 0.25,
    "grid": [{"robots": ["two-wheeler"], "strategies": ["random", "accelerated"], "trials": 2}],
}


def with_(**changes):
    d = json.loads(json.dumps(GOOD))
    for k, v in changes.items():
        if k.startswith("grid_"):
            d["grid"][0][k[5:]] = v
        else:
            d[k] = v
    return d


@pytest.mark.parametrize(
    "data,words",
    [
        ([], ["TOML table"]),
        (with_(name=""), ["name"]),
        (with_(minutes=-1), ["minutes"]),
        (with_(minutes=0.01), ["shorter than one"]),
        (with_(colour="red"), ["unknown key", "colour"]),
        (with_(grid=[]), ["[[grid]]"]),
        (with_(grid_robots=["tank"]), ["tank"]),
        (with_(grid_strategies=["greedy"]), ["greedy"]),
        (with_(grid_alpha=[0.0]), ["alpha"]),
        (with_(grid_epsilon=[1.5]), ["epsilon"]),
        (with_(grid_trials=0), ["trials"]),
        (with_(grid_trials=True), ["trials"]),
        (with_(grid_physics=["ode"]), ["ode"]),
        (with_(grid_q_init=[1, 2]), ["q_init"]),
        (with_(grid_disabled=["nope"]), ["nope"]),
        (with_(grid_strategies=["normal", "normal"]), ["twice"]),
        (with_(grid_speed=3), ["unknown key", "speed"]),
        (with_(minutes=10**400), ["minutes"]),
        (with_(grid_trials=10**400), ["trials"]),
        (with_(reward="2d"), ["reward", "3d", "horizontal", "2d"]),
        (with_(settle_s=-1), ["settle_s"]),
        (with_(refine=-1), ["refine", ">= 0"]),
        (with_(refine=2.5), ["refine", "integer"]),
        (with_(refine_repeats=1), ["refine_repeats", ">= 2"]),
    ],
)
def test_bad_sweeps_are_one_line_errors(data, words):
    with pytest.raises(SweepError) as e:
        parse_sweep(data, "s.toml")
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_shipped_sweeps_parse():
    paper = load_sweep("sweeps/paper.toml")
    assert {c.robot for c in paper.cells} >= {"quadrupedal-4active", "walker", "two-wheeler"}
    q4 = [c for c in paper.cells if c.robot == "quadrupedal-4active"]
    assert {c.strategy for c in q4} == {"normal", "accelerated"} and q4[0].q_init == (0.1, 0, 0)
    assert int(paper.morphologies["quadrupedal-4active"].active.sum()) == 4
    assert all(c.trials == 1000 for c in load_sweep("sweeps/paper-x100.toml").cells)
    grid = load_sweep("sweeps/alpha-epsilon.toml")
    assert len({c.alpha for c in grid.cells}) >= 6 and len({c.epsilon for c in grid.cells}) >= 6
    assert load_sweep("sweeps/quick.toml").trial_hours() < 2
    assert load_sweep("sweeps/quick.toml").refine == 0  # (no second stage unless asked)


def test_a_sweep_file_asks_for_the_landscapes_second_stage():
    s = parse_sweep(with_(refine=32), "t.toml")
    assert (s.refine, s.refine_repeats) == (32, 10)
    s = parse_sweep(with_(refine=8, refine_repeats=20), "t.toml")
    assert (s.refine, s.refine_repeats) == (8, 20)


def test_random_cells_collapse_to_epsilon_one():
    s = parse_sweep(with_(grid_epsilon=[0.1, 0.2]))
    assert sorted((c.strategy, c.epsilon) for c in s.cells) == [
        ("accelerated", 0.1),
        ("accelerated", 0.2),
        ("random", 1.0),
    ]


def test_trial_keys_depend_on_identity_only():
    a = TrialSpec(3, "two-wheeler", "normal", 0.1, 0.2, 7, None, cell=0)
    b = TrialSpec(3, "two-wheeler", "normal", 0.1, 0.2, 7, None, cell=5)  # another cell index
    c = TrialSpec(3, "two-wheeler", "normal", 0.1, 0.3, 7, None, cell=0)
    d = TrialSpec(3, "snake-4", "normal", 0.1, 0.2, 7, None, cell=0)
    key = lambda s: np.asarray(jax.random.key_data(s.key()))  # noqa: E731
    np.testing.assert_array_equal(key(a), key(b))  # same parameters: same stream
    assert not np.array_equal(key(a), key(c)) and not np.array_equal(key(a), key(d))


def test_sweep_runs_every_cell_and_load_run_reads_it(tmp_path, run_program):
    # the program of cli_helpers.RUN (robot, period, chunk, lanes): often cached
    grid = with_(grid_epsilon=[0.0, 0.2], minutes=0.1, period_s=1.0, chunk_periods=3)
    sweep = parse_sweep(grid, "t.toml")
    out = execute_sweep(sweep, tmp_path / "sw", "# source\n", progress=False)
    results = mjx_atron.load_run(out)
    assert list(results.runs) == ["two-wheeler__realistic"]
    trials = results.trials
    assert len(trials) == 6 and results.reward.shape == (6, 6)
    assert sorted({(t["strategy"], t["epsilon"]) for t in trials}) == [
        ("accelerated", 0.0),
        ("accelerated", 0.2),
        ("random", 1.0),
    ]
    assert {t["cell"] for t in trials} == {0, 1, 2}
    run = mjx_atron.load_run(out, robot="two-wheeler")
    assert run.action.shape == (6, 6, 3)
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["status"] == "complete"
    assert (out / "sweep.toml").read_text() == "# source\n"
    with pytest.raises(RunFolderError):
        mjx_atron.load_run(out, robot="walker")


# -- fuzzing: any input is either a valid sweep or one clear SweepError ---------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True),
    st.text(max_size=12),
    st.sampled_from(
        ["two-wheeler", "random", "accelerated", "realistic", "ussr2008", "y1", "snake-4", "3d"]
    ),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
grid_keys = st.sampled_from(
    sorted(
        [
            "robots",
            "physics",
            "strategies",
            "alpha",
            "epsilon",
            "trials",
            "q_init",
            "disabled",
            "other",
        ]
    )
)
grids = st.dictionaries(grid_keys, values, max_size=8)
top = st.fixed_dictionaries(
    {},
    optional={
        "name": st.one_of(st.text(max_size=6), values),
        "minutes": st.one_of(st.floats(0.1, 5), values),
        "seed": values,
        "period_s": values,
        "settle_s": values,
        "reward": values,
        "chunk_periods": values,
        "description": values,
        "grid": st.one_of(st.lists(grids, max_size=3), values),
    },
)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(top)
def test_fuzzed_sweeps_give_a_sweep_or_a_one_line_error(data):
    try:
        sweep = parse_sweep(data, "fuzz.toml")
    except SweepError as e:
        assert "\n" not in str(e) and str(e).startswith("fuzz.toml: ")
        return
    assert sweep.cells and sweep.n_periods >= 1


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(grid_keys, values, max_size=8))
def test_fuzzed_grids_on_a_valid_file(grid):
    data = with_()
    data["grid"][0].update(grid)
    try:
        parse_sweep(data, "fuzz.toml")
    except SweepError as e:
        assert "\n" not in str(e)


def test_the_recorded_command_reads_as_a_user_would_type_it():
    main = str(Path(mjx_atron.__file__).with_name("__main__.py"))  # python -m mjx_atron
    assert command_line([main, "sweep", "my sweep.toml", "--out", "x"]) == (
        "mjx-atron sweep 'my sweep.toml' --out x"
    )
    assert command_line(["/venv/bin/mjx-atron", "run", "--robot", "walker"]) == (
        "mjx-atron run --robot walker"
    )
    assert command_line(["/usr/bin/pytest", "-q"]) == "/usr/bin/pytest -q"
    assert command_line(["/x/other/__main__.py", "-q"]) == "/x/other/__main__.py -q"


def test_the_sweep_keeps_its_name_and_the_shipped_sweeps_theirs():
    """The name of the file (its folder's and its bar's), whatever grid keys come after it."""
    assert parse_sweep(with_(name="mine", grid_epsilon=[0.1, 0.2]), "t.toml").name == "mine"
    root = Path(__file__).resolve().parents[2]
    shipped = sorted((root / "sweeps").glob("*.toml"))
    assert len(shipped) >= 3
    for path in shipped:
        data = tomllib.loads(path.read_text())
        # (a folder of robots made by a command: the shipped robots' files stand in for them)
        files = [f"morphologies={root}/morphologies/*.json"] if any(
            "morphologies" in g for g in data["grid"]) else []  # fmt: skip
        assert load_sweep(path, files).name == data["name"], path
