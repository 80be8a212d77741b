"""`mjx-atron runs DIR`: run and sweep folders found, with status and progress from their JSON."""

import json
import os
import time

from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.study.catalog import describe, find_runs


def write_run(folder, status, n_trials, n_periods, blocks=None, lanes=8, command="mjx-atron run"):
    folder.mkdir(parents=True)
    config = {"n_trials": n_trials, "n_periods": n_periods, "command": command}
    meta = {"status": status, "lanes": lanes, "config": config}
    (folder / "run.json").write_text(json.dumps(meta))
    if blocks is not None:
        manifest = {"blocks": {str(b): {"periods_done": p} for b, p in blocks.items()}}
        (folder / "manifest.json").write_text(json.dumps(manifest))


def test_runs_and_sweeps_are_listed_with_their_progress(tmp_path):
    write_run(tmp_path / "a", "complete", 10, 20)
    # 10 trials in blocks of 8: block 0 has 8 trials 5 periods in, block 1 its 2 trials 3 in
    write_run(tmp_path / "deep" / "b", "running", 10, 20, {0: 5, 1: 3})
    sweep = tmp_path / "s"
    write_run(sweep / "groups" / "g1", "complete", 4, 10)
    write_run(sweep / "groups" / "g2", "running", 4, 10, {0: 5}, lanes=4)
    (sweep / "sweep.json").write_text(json.dumps({
        "status": "running", "n_periods": 10, "n_trials": 8, "command": "mjx-atron sweep s.toml",
        "groups": {"g1": {"folder": "groups/g1"}, "g2": {"folder": "groups/g2"}}}))  # fmt: skip
    (tmp_path / "not-ours").mkdir()
    entries = {e.path.name: e for e in find_runs(tmp_path)}
    assert set(entries) == {"a", "b", "s"}  # the sweep's groups are the sweep's
    assert (entries["a"].done, entries["a"].total, entries["a"].progress) == (200, 200, "100%")
    assert (entries["b"].done, entries["b"].total) == (8 * 5 + 2 * 3, 200)
    assert (entries["s"].kind, entries["s"].done, entries["s"].total) == ("sweep", 40 + 20, 80)
    table = "\n".join(describe(list(entries.values()), tmp_path))
    assert "deep/b" in table and "mjx-atron sweep s.toml" in table and "75%" in table
    # when each was last written: a "running" folder untouched for hours was stopped
    now = time.time()
    for f in (tmp_path / "deep" / "b").iterdir():
        os.utime(f, (now - 2 * 3600, now - 2 * 3600))
    rows = describe(find_runs(tmp_path), tmp_path, now=now)
    assert "last written" in rows[0]
    row = next(r for r in rows if r.startswith("deep/b"))
    assert "running" in row and "2 h ago" in row
    assert "2 h ago" not in next(r for r in rows if r.startswith("a "))


def test_the_command_lists_them_and_refuses_a_missing_folder(tmp_path):
    write_run(tmp_path / "a", "complete", 1, 1, command="mjx-atron run --robot walker")
    r = cli_inline("runs", tmp_path)
    assert r.returncode == 0 and "mjx-atron run --robot walker" in r.stdout, r.stderr
    (tmp_path / "empty").mkdir()
    assert cli_inline("runs", tmp_path / "empty").stdout.startswith(
        "no run or sweep folder under"
    )
    assert_usage_error(cli_inline("runs", tmp_path / "missing"), "is not a folder")
