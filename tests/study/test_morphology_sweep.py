"""A sweep over a folder of morphology files (`morphologies = "DIR/*.json"` in a [[grid]]): each
file a robot named by its stem, checked at parse time, summarised by a dry run, packed by size.
"""

import shutil
from collections import Counter
from pathlib import Path

import pytest
from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.sim.morphology import load_morphology
from mjx_atron.study.spec import SweepError, load_sweep, pack_groups, program_count

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "sweeps" / "random-morphologies.toml"
FILE = """
name = "many"
minutes = 1
[[grid]]
morphologies = {morphologies}
strategies = ["random", "normal", "accelerated"]
alpha = {alpha}
trials = 10
"""


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """A folder `robots/` of four generated robots (4-6 modules) under a sweep folder."""
    root = tmp_path_factory.mktemp("many")
    r = cli_inline("morphologies", "random", "--count", "4", "--modules", "4-6", "--seed", "1",
                   "--quiet", "--out", root / "robots")  # fmt: skip
    assert r.returncode == 0, r.stderr
    return root


def sweep_file(root, name="s.toml", morphologies='"robots/*.json"', alpha="[0.1]"):
    path = root / name
    path.write_text(FILE.format(morphologies=morphologies, alpha=alpha))
    return path


def test_each_matched_file_is_a_robot_named_by_its_stem(robots):
    files = sorted((robots / "robots").glob("*.json"))
    sweep = load_sweep(sweep_file(robots))
    assert sorted(sweep.morphologies) == [f.stem for f in files]
    for f in files:
        assert sweep.morphologies[f.stem].to_dict() == load_morphology(f).to_dict()
        assert sweep.morphologies[f.stem].self_collision == load_morphology(f).self_collision
    # a random cell each and one of each learner: 3 cells of 10 trials a robot
    assert len(sweep.cells) == 3 * len(files) and sweep.n_trials == 30 * len(files)
    # a list of globs and files: a file matched twice is one robot; another stem, another name
    other = robots / "other"
    other.mkdir(exist_ok=True)
    shutil.copy(files[0], other / "mine.json")
    listed = f'["robots/*.json", "robots/{files[1].name}", "other/mine.json"]'
    sweep = load_sweep(sweep_file(robots, "list.toml", listed))
    assert sorted(sweep.morphologies) == sorted([f.stem for f in files] + ["mine"])
    assert sweep.morphologies["mine"].modules == sweep.morphologies[files[0].stem].modules
    # one stem, two different robots: refused
    shutil.copy(files[1], other / files[0].name)
    with pytest.raises(SweepError, match=f"two different robots are both named '{files[0].stem}'"):
        load_sweep(sweep_file(robots, "twice.toml", '["robots/*.json", "other/*.json"]'))


def test_a_dry_run_counts_the_cells_and_summarises_the_robots(robots):
    files = sorted((robots / "robots").glob("*.json"))
    sizes = Counter(load_morphology(f).n_modules for f in files)
    histogram = ", ".join(f"{n} modules x{sizes[n]}" for n in sorted(sizes))
    r = cli_inline("sweep", sweep_file(robots), "--out", robots / "x", "--dry-run")
    assert r.returncode == 0, r.stderr
    assert f"{len(files)} robots: {histogram}; self-collision on in 4 of 4" in r.stdout
    assert f"{3 * len(files)} cells, {30 * len(files)} trials" in r.stdout
    assert r.stdout.count("\ncell ") + r.stdout.startswith("cell ") == 3 * len(files)
    # more cells than a dry run lists: counted, listed only with --cells
    alphas = "[" + ", ".join(f"0.{k}" for k in range(1, 9)) + "]"
    big = sweep_file(robots, "big.toml", alpha=alphas)
    n_cells = len(files) * 3 * 8  # (a random cell per ALPHA too)
    r = cli_inline("sweep", big, "--out", robots / "x", "--dry-run")
    assert r.returncode == 0 and "cell " not in r.stdout, r.stdout
    assert f"{n_cells} cells, {10 * n_cells} trials" in r.stdout and "--cells" in r.stdout
    r = cli_inline("sweep", big, "--out", robots / "x", "--dry-run", "--cells")
    assert [ln.startswith("cell ") for ln in r.stdout.splitlines()].count(True) == n_cells
    assert_usage_error(cli_inline("sweep", big, "--out", robots / "x", "--cells"),
                       "--cells goes with --dry-run")  # fmt: skip
    assert not (robots / "x").exists()


def test_packs_hold_robots_of_one_size_where_the_trials_allow(robots):
    sweep = load_sweep(sweep_file(robots))
    packs = pack_groups(sweep, 2)["realistic"]
    size = [[sweep.morphologies[g.split("__")[0]].n_modules for g in p] for p in packs]
    flat = [n for p in size for n in p]
    assert flat == sorted(flat) and len(packs) == 2
    assert program_count(sweep, 2) == 2 and program_count(sweep) == len(sweep.morphologies)
    r = cli_inline("sweep", sweep_file(robots), "--out", robots / "x", "--dry-run", "--pack", "3")
    assert "in 2 batched programs" in r.stdout, r.stdout


@pytest.mark.parametrize(
    "morphologies,words",
    [
        ('"bad/*.json"', ["grid 1", "broken.json", "invalid JSON"]),
        ('"none/*.json"', ["morphologies 'none/*.json' matches no file"]),
        ('["robots/*.json", "gone.json"]', ["no such file", "gone.json"]),
        ("3", ["morphologies must be a glob"]),
    ],
)
def test_a_bad_or_missing_file_is_a_one_line_error(robots, morphologies, words):
    bad = robots / "bad"
    bad.mkdir(exist_ok=True)
    shutil.copy(next((robots / "robots").glob("*.json")), bad / "fine.json")
    (bad / "broken.json").write_text('{"name": "broken", "modules": [')
    out = robots / "y"
    r = cli_inline("sweep", sweep_file(robots, "bad.toml", morphologies), "--out", out,
                   "--dry-run")  # fmt: skip
    assert_usage_error(r, "bad.toml", *words)
    r = cli_inline("sweep", robots / "bad.toml", "--out", out, "--quiet")
    assert_usage_error(r, *words)
    assert not out.exists()


def test_the_shipped_study_runs_its_robots_three_ways_ten_trials_an_hour(robots):
    """sweeps/random-morphologies.toml on a folder of robots (here 4 of the 1,000 its header's
    command makes): random, normal, accelerated, 10 trials each, 60 minutes, so 514 periods of 7 s
    each (its header's trial-hours for 1,000); without the folder, a one-line error.
    """
    files = sorted((robots / "robots").glob("*.json"))
    sweep = load_sweep(SHIPPED, [f"morphologies={robots}/robots/*.json"])
    assert sweep.minutes == 60 and sorted(sweep.morphologies) == [f.stem for f in files]
    assert {(c.strategy, c.trials) for c in sweep.cells} == {("random", 10), ("normal", 10),
                                                            ("accelerated", 10)}  # fmt: skip
    hours = 30 * 514 * 7 / 3600  # (60 minutes: 514 whole 7 s periods)
    assert sweep.n_periods == 514 and sweep.trial_hours() == pytest.approx(hours * len(files))
    text = SHIPPED.read_text()
    assert "--count 1000 --modules 4-12 --seed 1 --out morphologies/random" in text
    assert f"{1000 * hours:,.0f} trial-hours" in text
    with pytest.raises(SweepError, match="matches no file"):
        load_sweep(SHIPPED, [f"morphologies={robots}/none/*.json"])
