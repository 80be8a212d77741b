"""The sweep report on the synthetic sweep folder of report_sweep, whose right answers are known
(no physics runs): its files, sections, paper comparison, landscapes and caches.
"""

import json
import re
import shutil
from types import SimpleNamespace

import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli_inline
from report_sweep import (
    PERIOD_S,
    QUAD_OPT,
    WHEEL_OPT,
    Record,
    make_sweep,
    planted_landscape,
    quad_4active,
    quad_paths,
    report_asking_landscapes,
    wheel_paths,
    write_group,
    write_landscape,
)
from scipy import stats as scipy_stats

from mjx_atron.analysis import report
from mjx_atron.analysis.report import claims, comparison, document
from mjx_atron.analysis.report.numbers import fmt_p
from mjx_atron.analysis.report.sections import setup as report_setup
from mjx_atron.analysis.stats import code_to_letters
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study import ground_truth, results
from mjx_atron.study.group import module_rows
from mjx_atron.study.landscape import (
    _save_checkpoint,
    checkpoint_files,
    checkpoint_progress,
    sampled_codes,
)
from mjx_atron.study.results import RunWriter, create_run_folder, write_json


def test_files_exist_and_the_cache_is_used(built):
    sweep_dir, out, _, logs = built
    assert out == sweep_dir / "report"
    for name in ("report.html", "report.md", "summary.json", "summary.csv"):
        assert (out / name).stat().st_size > 500, name
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert any(p.startswith("s3-map-quadrupedal-4active") for p in pngs)
    assert any(p.startswith("s3-ranked-two-wheeler") for p in pngs)
    assert any(p.startswith("s8-alpha-epsilon-two-wheeler") for p in pngs)  # alpha 0.1 and 0.5
    assert {"s6-velocity-realistic.png", "s6-velocity-ussr2008.png"} <= set(pngs)
    assert all((out / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert not any("computing" in m for m in logs)
    # section 8's answers in summary.json: one robot's grid per preset is too little for a region
    found = json.loads((out / "summary.json").read_text())["alpha_epsilon"]
    assert [a["physics"] for a in found["answers"]] == ["realistic", "ussr2008"]
    assert all("1 robot with a landscape" in a["strategies"]["normal"]["missing"]
               for a in found["answers"])  # fmt: skip
    assert {m["figure"] for m in found["maps"]} == {p for p in pngs if p.startswith("s8-")}


def test_the_answer_tells_learning_against_random_and_where_the_learners_ended(built):
    """The report's first lines (and summary.json's answer): per group, the learners' window
    velocity against random's with its P, and the learners that ended in the optimal set.
    """
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    answer = summary["answer"]
    n_learning = sum(1 for s, *_ in wheel_paths() if s != "random")
    for physics in ("realistic", "ussr2008"):
        mine = [line for line in answer if line.startswith(f"two-wheeler ({physics}): ")]
        assert len(mine) == 2, answer
        assert f"its {n_learning} learning trials moved at" in mine[0]
        assert "its 3 random ones at" in mine[0] and mine[0].endswith(": learning beats random.")
        assert f"{n_learning} of {n_learning} learning trials ended in the optimal set" in mine[1]
    md = (out / "report.md").read_text().split("\n\n")
    assert md[1 : 1 + len(answer)] == [f"**{line}**" for line in answer]


def test_sections_and_self_contained_html(built):
    _, out, _, _ = built
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    for heading in report.SECTION_TITLES:
        assert f"## {heading}" in md, heading
        assert f">{heading}</h2>" in page, heading
    n_png = len(list(out.glob("*.png")))
    assert page.count('src="data:image/png;base64,') == n_png
    assert not re.search(r'(src|href)="(https?:|//|[^"#d][^"]*\.(png|css|js))', page)
    assert "<link" not in page and "<script" not in page
    for png in out.glob("*.png"):
        assert f"]({png.name})" in md


def test_paper_comparison_statuses(built):
    _, out, _, _ = built
    rows = json.loads((out / "summary.json").read_text())["paper_comparison"]
    real = {r["result"]: r for r in rows if r["physics"] == "realistic"}
    # normal converges at ~1900 s as in the paper; accelerated at ~1127 s vs 1146
    assert real["4-active quadrupedal, normal: time to converge (s)"]["status"] == "agrees"
    assert real["4-active quadrupedal, accelerated: time to converge (s)"]["status"] == "agrees"
    welch = "4-active quadrupedal: accelerated converges faster than normal (Welch P)"
    assert real[welch]["status"] == "agrees"
    wheel = "two-wheeler: learning beats random (window velocity, one-sided Welch)"
    assert real[wheel]["status"] == "agrees"
    # accelerated's higher velocity (Sec. 3.2): scipy's one-sided Welch on the window velocities
    trials = json.loads((out / "summary.json").read_text())["trials"]
    v = {s: [t["velocity"] for t in trials if t["robot"] == "quadrupedal-4active" and
             t["strategy"] == s] for s in ("accelerated", "normal")}  # fmt: skip
    p = scipy_stats.ttest_ind(v["accelerated"], v["normal"], equal_var=False,
                              alternative="greater").pvalue  # fmt: skip
    faster = real["4-active quadrupedal: accelerated reaches a higher velocity than normal"]
    assert f"P = {fmt_p(p)}" in faster["ours"]
    assert faster["status"] == ("agrees" if p < 0.05 else "inconclusive")
    assert "lacks the 4-active quadrupedal" in next(
        r["note"] for r in rows if r["physics"] == "ussr2008" and r["result"] == faster["result"]
    )
    absent = next(r for r in real.values() if r["result"].startswith("snake-4, bipedal"))
    assert absent["status"] == "not comparable" and "lacks" in absent["note"]
    statuses = {r["status"] for r in rows}
    assert statuses <= set(document.STATUSES)
    page = (out / "report.html").read_text()
    assert '<td class="agrees">agrees</td>' in page and '<td class="nc">' in page


def test_existing_report_folder_is_refused(built):
    sweep_dir, out, _, _ = built
    with pytest.raises(report.ReportError, match="already exists"):
        report.write_report(sweep_dir)
    with pytest.raises(ValueError):
        report.write_report(sweep_dir, out_dir=out)


def test_a_sweep_without_landscapes_still_renders(tmp_path):
    """A sweep whose groups have no landscape and cannot compute one: every section renders."""
    sweep_dir, _ = make_sweep(tmp_path)
    for p in (sweep_dir / "landscapes").glob("landscape-two-wheeler-*"):
        p.unlink()
    for p in (sweep_dir / "landscapes").glob("landscape-quadrupedal-*"):
        p.write_text("garbage")

    def fail(*a, **k):
        raise RuntimeError("no physics in this test")

    old = ground_truth.compute_ground_truth
    ground_truth.compute_ground_truth = fail
    try:
        out = report.write_report(sweep_dir, tmp_path / "r", log=lambda m: None)
    finally:
        ground_truth.compute_ground_truth = old
    md = (out / "report.md").read_text()
    assert all(f"## {h}" in md for h in report.SECTION_TITLES)
    assert "could not be computed" in md
    summary = json.loads((out / "summary.json").read_text())
    assert all(t["convergence_time_s"] is None for t in summary["trials"])


def test_the_landscape_limit_reaches_the_landscape(tmp_path):
    """`report --landscape-limit N` samples N controllers of a robot with 3^k > N (a GPU can
    afford more than the CPU default of 729); a bad N is a usage error.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    for p in (sweep_dir / "landscapes").glob("landscape-quadrupedal-*"):
        p.unlink()
    _, asked = report_asking_landscapes(sweep_dir, tmp_path / "r", landscape_limit=6561)
    assert asked and all(limit == 6561 for _, _, limit, _ in asked), asked
    r = cli_inline("report", sweep_dir, "--out", tmp_path / "r2", "--landscape-limit", "0")
    assert_usage_error(r, "landscape limit")
    assert not (tmp_path / "r2").exists()


def test_snake_gait_rule_and_its_qualitative_status():
    """The snake-4 claim has no test: a miss is 'differs (qualitative)', shown only when seen."""
    others = [0.02, 0.03, 0.05]  # median 0.03, slowest 0.02
    assert comparison.snake_gait_status(0.01, others) == (document.AGREES, 0.03, 0.02)
    # over half the median
    assert comparison.snake_gait_status(0.016, others)[0] == document.DIFFERS_QUALITATIVE
    assert comparison.snake_gait_status(0.025, [0.02, 0.2, 0.3])[0] == document.DIFFERS_QUALITATIVE
    colour = document.STATUS_COLOR
    assert colour[document.DIFFERS_QUALITATIVE] != colour[document.AGREES]
    shown = dict(document.glance_counts({document.AGREES: 3}))
    assert document.DIFFERS_QUALITATIVE not in shown and shown[document.DIFFERS] == 0
    shown = dict(document.glance_counts({document.AGREES: 3, document.DIFFERS_QUALITATIVE: 1}))
    assert shown[document.DIFFERS_QUALITATIVE] == 1 and shown[document.AGREES] == 3


@pytest.mark.slow
def test_landscapes_only_computes_the_ground_truth_of_groups_not_run_yet(tmp_path):
    """`report DIR --landscapes-only` fills DIR/landscapes from the sweep file, before the
    groups run (real physics, short periods); the report later reads them as its cache.
    """
    sweep_dir = tmp_path / "sweep"
    sweep_dir.mkdir()
    (sweep_dir / "sweep.toml").write_text(
        'name = "early"\nminutes = 1\nperiod_s = 0.5\nsettle_s = 0.5\n[[grid]]\n'
        'robots = ["two-wheeler", "snake-4"]\nstrategies = ["normal"]\ntrials = 1\n'
    )
    write_json(sweep_dir / "sweep.json", {"format": "mjx-atron-sweep/1", "status": "running"})
    # snake-4's 81 controllers > 27: only its sample, in the checkpoint the report continues from
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--landscape-limit", "27",
                       "--landscape-repeats", "1", "--group", "snake-4__realistic")  # fmt: skip
    assert r.returncode == 0, r.stderr
    partial = ground_truth.landscape_checkpoint(sweep_dir, "snake-4", "realistic")
    assert re.fullmatch(
        r"snake-4__realistic: 3\^4 = 81 controllers > 27: its sample of 27 is computed \(\d+ s of "
        r"compute\) in `landscape-snake-4-realistic.partial.npz`; the report adds the controllers "
        r"its trials end on",
        r.stdout.strip(),
    ), r.stdout
    assert checkpoint_progress(partial) == (27, 27)
    assert sorted(p.name for p in (sweep_dir / "landscapes").iterdir()) == [partial.name]
    kept = partial.read_bytes()  # other settings: a usage error, and the sample is kept
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--landscape-limit", "27",
                       "--group", "snake-4__realistic")  # fmt: skip
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    error = r.stderr.strip().splitlines()[-1]  # after the progress line saying what it computes
    assert error.startswith(f"error: the landscape checkpoint {partial} was started with other "
                            "settings (repeats, runs differ: it has repeats=1); it is kept: "
                            "rerun with its settings")  # fmt: skip
    assert partial.read_bytes() == kept
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--group", "walker__realistic")
    assert_usage_error(r, "no group walker__realistic in")
    r = cli_inline("report", sweep_dir, "--group", "snake-4__realistic")
    assert_usage_error(r, "--group needs")
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--landscape-limit", "27",
                       "--landscape-repeats", "1")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert (
        "snake-4__realistic: 3^4 = 81 controllers > 27: its sample of 27 is computed already"
        in r.stdout
    )
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")
    land, _ = ground_truth.read_landscape_cache(csv_path, json_path, 3)
    assert land.enumerated and len(land.controllers) == 27 and land.repeats == 1
    meta = json.loads(json_path.read_text())
    assert meta["morphology"] == get_robot("two-wheeler").to_dict()  # what run.json records
    assert meta["config"] == {"period_s": 0.5, "settle_s": 0.5, "reward": "3d", "timestep": 0.005,
                              "motor_kv": 10.0}  # fmt: skip
    assert not ground_truth.landscape_paths(sweep_dir, "snake-4", "realistic")[0].exists()
    assert checkpoint_progress(partial) == (27, 27)
    mtime = csv_path.stat().st_mtime_ns
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--landscape-limit", "27",
                       "--landscape-repeats", "1")  # fmt: skip
    assert "two-wheeler__realistic: cached already" in r.stdout and r.returncode == 0, r.stderr
    assert csv_path.stat().st_mtime_ns == mtime
    r = cli_inline("report", sweep_dir, "--landscapes-only", "--out", tmp_path / "r")
    assert_usage_error(r, "--landscapes-only")
    r = cli_inline("report", tmp_path, "--landscapes-only")
    assert_usage_error(r, "not a sweep folder")
    r = cli_inline("report", sweep_dir, "--landscape-repeats", "0")
    assert_usage_error(r, "landscape repeats")


def test_a_run_folder_gets_the_report_of_its_one_cell(tmp_path):
    """`report RUN`: a run folder is reported as the one-cell sweep it is (its landscape beside
    it, in RUN/landscapes), with the constructed convergence times; through the command too.
    """
    quad = quad_4active()
    velocity = planted_landscape(4, QUAD_OPT)
    cell = {"cell": 0, "robot": quad.name, "physics": "realistic", "strategy": "accelerated",
            "alpha": 0.1, "epsilon": 0.2, "q_init": "0.1 0 0", "trials": 0}  # fmt: skip
    accelerated = [(p, cn) for s, p, cn, *_ in quad_paths() if s == "accelerated"]
    env = {"mjx_atron": "0.1.0", "python": "3.12", "platform": "cpu", "device": "cpu"}
    rng = np.random.default_rng(0)
    group = write_group(tmp_path, quad, "realistic", [(0, p, "0.1 0 0") for p, _ in accelerated],
                         {0: cell}, velocity, env, rng)  # fmt: skip
    run_dir = tmp_path / "groups" / group
    write_landscape(run_dir, quad.name, "realistic", velocity, QUAD_OPT)
    out = report.write_report(run_dir, tmp_path / "r", log=lambda m: None)
    md = (out / "report.md").read_text()
    assert md.startswith(f"# Run report: {run_dir.name}") and f"| run | `{run_dir.name}` |" in md
    summary = json.loads((out / "summary.json").read_text())
    assert [(c["strategy"], c["n_trials"]) for c in summary["cells"]] == [
        ("accelerated", len(accelerated))
    ]
    got = [t["convergence_time_s"] for t in summary["trials"]]
    assert got == [None if cn is None else (cn + 1) * PERIOD_S for _, cn in accelerated]
    r2 = tmp_path / "new" / "deeper" / "r2"  # missing parents are made, as for any output
    r = cli_inline("report", run_dir, "--out", r2)
    assert r.returncode == 0 and (r2 / "report.html").is_file(), r.stderr
    assert r.stdout.splitlines()[1:] == summary["answer"] and len(summary["answer"]) == 1
    assert summary["answer"][0].startswith(f"{quad.name} (realistic): its best fixed controller")


def test_a_running_folder_whose_later_blocks_have_no_chunk_yet_reads_as_zero_periods(tmp_path):
    """A run stopped in its first round of blocks (more blocks than devices), as a sweep's next
    group is when a call ends: load_run (and so a report of the sweep) reads it with 0 periods
    in every array's own shape, and with every block started, the periods all blocks have.
    """
    morph = get_robot("two-wheeler")
    m, n, lanes = morph.n_modules, 5, 2  # blocks of 2, 2 and 1 trials

    def record(k):
        return Record(
            reward=np.ones((lanes, k), np.float32),
            action=np.ones((lanes, k, m), np.int8),
            q=np.ones((lanes, k, m, 3), np.float32),
            com=np.ones((lanes, k, 3), np.float32),
            diverged=np.zeros((lanes, k), bool),
        )

    folder = create_run_folder(tmp_path / "run")
    trials = [{"index": i, "robot": morph.name, "strategy": "normal", "alpha": 0.1,
               "epsilon": 0.2, "seed": 0, "q_init": None, "cell": 0, "physics": "realistic"}
              for i in range(n)]  # fmt: skip
    meta = {"config": {"robot": morph.name, "n_periods": 6, "period_s": PERIOD_S}}
    writer = RunWriter(folder, meta, trials, module_rows(morph), (n, 6, m), lanes=lanes)
    writer.add_chunk(0, 0, record(3), {})
    run = results.load_run(folder)
    assert run.meta["status"] == "running"
    shapes = {k: getattr(run, k).shape for k in ("reward", "action", "q", "com", "diverged")}
    assert shapes == {"reward": (n, 0), "action": (n, 0, m), "q": (n, 0, m, 3),
                      "com": (n, 0, 3), "diverged": (n, 0)}  # fmt: skip
    writer.add_chunk(1, 0, record(3), {})
    writer.add_chunk(2, 0, record(3), {})
    writer.add_chunk(0, 3, record(3), {})
    run = results.load_run(folder)
    assert run.action.shape == (n, 3, m) and (run.reward == 1).all()


def test_an_unfinished_sweep_is_not_compared_with_the_paper(tmp_path):
    """Trials that have run only part of their 60 minutes: every numeric row is 'not
    comparable', with a note saying how far the sweep has got.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    run_json = sweep_dir / "groups" / "two-wheeler__ussr2008" / "run.json"
    meta = json.loads(run_json.read_text())
    meta["status"] = "running"
    run_json.write_text(json.dumps(meta))
    out = report.write_report(sweep_dir, tmp_path / "r", log=lambda m: None)
    rows = json.loads((out / "summary.json").read_text())["paper_comparison"]
    # (the landscapes' qualitative rows do not depend on how long the trials have run)
    numeric = [r for r in rows if r["claim"] not in (comparison.SNAKE_GAIT, claims.QUAD4_OPTIMA)]
    assert numeric and all(r["status"] == document.NOT_COMPARABLE for r in numeric)
    welch = next(r for r in rows if r["result"].endswith("faster than normal (Welch P)"))
    assert "unfinished: 1 group(s) have run" in welch["note"]
    # the report's first lines say which group is not done, and how far it has got
    answer = json.loads((out / "summary.json").read_text())["answer"]
    running = [a for a in answer if a.startswith("two-wheeler (ussr2008)")]
    assert running and all(a.startswith(f"two-wheeler (ussr2008) [running, {meta['periods_done']} "
                                         f"of {meta['config']['n_periods']} periods]:")
                           for a in running)  # fmt: skip
    assert not any("[" in a.split(":")[0] for a in answer if a not in running)


def test_the_setup_names_the_engine_and_what_warp_does_not_keep():
    run = lambda config: SimpleNamespace(run=SimpleNamespace(meta={"config": config}))  # noqa: E731
    assert report_setup._engine_text({"engine": "jax"}, []) == "jax"
    warp = report_setup._engine_text({"engine": "warp"}, [])
    assert warp.startswith("warp (") and "not bit for bit" in warp
    # a run folder (no sweep manifest), and folders from before the switch, which ran jax
    assert report_setup._engine_text({}, [run({"engine": "warp"})]).startswith("warp (")
    assert report_setup._engine_text({}, [run({}), run({"engine": "jax"})]) == "jax"


def test_the_setup_says_where_a_sweep_was_resumed():
    assert report_setup._resumes_text([]) == "never (one uninterrupted command)"
    assert report_setup._resumes_text(None).startswith("not recorded")
    h100, h200 = {"device": "NVIDIA H100"}, {"device": "NVIDIA H200"}
    text = report_setup._resumes_text([{"date": "d1", "environment": h200},
                                 {"date": "d2", "environment": h100},
                                 {"date": "d3", "environment": h200}])  # fmt: skip
    assert text == "3 times (d1 to d3), 2 on NVIDIA H200, 1 on NVIDIA H100"
    two = report_setup._resumes_text(
        [{"date": "d1", "environment": h200}, {"date": "d2", "environment": h200}]
    )
    assert two == "2 times (d1 to d2), all on NVIDIA H200"
    start, a, b = (
        {"source_digest": "aaaa"},
        h100 | {"source_digest": "aaaa"},
        {"source_digest": "bbbb"},
    )
    same = report_setup._resumes_text([{"date": "d1", "environment": a}], start)
    assert same == "once (d1), on NVIDIA H100; the same source throughout"
    changed = report_setup._resumes_text([{"date": "d1", "environment": a},
                                    {"date": "d2", "environment": b}], start)  # fmt: skip
    assert changed.endswith("; the source changed between them (aaaa, bbbb)")
    assert report_setup._resumes_text([{"date": "d1", "environment": a}], {}).endswith(
        "some of them only"
    )


def test_a_resumed_sweeps_time_is_summed_over_its_timed_calls():
    assert report_setup._ran_for_text({}) == (
        "unknown: not recorded (its 1 command ran before commands were timed, "
        "and it has not finished)"
    )
    assert report_setup._ran_for_text({"status": "complete", "resumes": [{}]}) == (
        "unknown: not recorded (its 2 commands ran before commands were timed)"
    )
    assert report_setup._ran_for_text({"wall_s": 12.4, "resumes": []}) == "12 s wall-clock"
    resumes = [{"date": "d1"}, {"date": "d2"}]
    # a folder from before commands were timed: the last command's, said to be that
    last = {"wall_s": 386.2, "resumes": resumes}
    assert report_setup._ran_for_text(last) == "386 s wall-clock in the last of 3 commands"
    calls = [{"wall_s": 100.2}, {"wall_s": 50.0}, {"wall_s": 386.2}]
    assert report_setup._ran_for_text(last | {"calls": calls}) == "536 s wall-clock over 3 commands"
    assert report_setup._ran_for_text(last | {"calls": calls[2:], "untimed_commands": 2}) == (
        "386 s wall-clock, and 2 earlier commands not timed (run before commands were timed)"
    )
    assert report_setup._group_wall({"resumes": resumes}, 386.2) == "386 (last of 3 calls)"
    assert report_setup._group_wall({}, 12.4) == "12"
    one_call = {"calls": calls[:1], "untimed_trial_periods": 0}
    assert report_setup._group_wall(one_call, 100.2) == "100"
    assert report_setup._group_wall({"resumes": resumes, "calls": calls}, 386.2) == "536 (3 calls)"
    legacy = {"resumes": resumes, "calls": calls[1:], "untimed_trial_periods": 1200}
    assert report_setup._group_wall(legacy, 386.2) == (
        "436 (2 calls; 1,200 trial-periods before them untimed)"
    )


def test_run_writer_times_each_call_and_says_what_ran_untimed(tmp_path):
    """A folder started before calls were timed (no "calls" in its manifest) is timed from its
    next resume on, with the trial-periods done before that said to be untimed.
    """
    def chunk(k):
        return SimpleNamespace(reward=np.ones((2, k), np.float32), action=np.zeros((2, k, 3)),
                               q=np.zeros((2, k, 3, 3)), com=np.zeros((2, k, 3)),
                               diverged=np.zeros((2, k), bool))  # fmt: skip

    def open_writer(folder, resume):
        return RunWriter(folder, {"config": {}}, [], [], (2, 4, 3), lanes=2, resume=resume)

    timed, legacy = tmp_path / "timed", tmp_path / "legacy"
    for folder in (timed, legacy):
        folder.mkdir()
        open_writer(folder, False).add_chunk(0, 0, chunk(2), {})
    m = json.loads((legacy / "manifest.json").read_text())
    del m["calls"]
    (legacy / "manifest.json").write_text(json.dumps(m))
    for folder in (timed, legacy):
        w = open_writer(folder, True)
        w.add_chunk(0, 2, chunk(2), {})
        w.finish()
    meta = json.loads((timed / "run.json").read_text())
    assert [c["trial_periods"] for c in meta["calls"]] == [4, 4]
    assert meta["untimed_trial_periods"] == 0 and all(c["wall_s"] >= 0 for c in meta["calls"])
    meta = json.loads((legacy / "run.json").read_text())
    assert [c["trial_periods"] for c in meta["calls"]] == [4] and meta["untimed_trial_periods"] == 4


def test_the_source_digest_names_the_code_that_ran(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.json").write_text("{}")
    (pkg / "notes.txt").write_text("not source")
    first = results.source_digest(pkg)
    (pkg / "notes.txt").write_text("still not source")
    assert results.source_digest(pkg) == first
    (pkg / "sub" / "b.json").write_text('{"k": 1}')
    assert results.source_digest(pkg) != first
    (pkg / "sub" / "b.json").write_text("{}")
    assert results.source_digest(pkg) == first
    (pkg / "a.py").rename(pkg / "c.py")  # same bytes under another name: other source
    assert results.source_digest(pkg) != first
    env = results.environment()
    assert env["source_digest"] == results.source_digest()
    assert isinstance(env["git_dirty"], bool)


def test_a_landscape_checkpoint_of_other_settings_is_kept_and_the_report_says_why(tmp_path):
    """A report that finds a checkpoint started with other settings (another --landscape-limit,
    say: hours of compute) renders without that landscape and leaves the file as it was.
    """
    sweep_dir = tmp_path / "sweep"
    partial = ground_truth.landscape_checkpoint(sweep_dir, "two-wheeler", "realistic")
    partial.parent.mkdir(parents=True)
    _save_checkpoint(partial, {"limit": 6561}, np.zeros((54, 3), np.float32), 20, 8, 9.0, 1)
    kept, lines = partial.read_bytes(), []
    morph = get_robot("two-wheeler")
    cfg = {"period_s": 0.5, "settle_s": 0.5, "reward": "3d"}
    land, note = ground_truth.compute_into_cache(
        morph, "realistic", cfg, 729, [], 3, 2, morph.active_names, sweep_dir, lines.append
    )
    assert land is None and note.startswith("could not be computed: the landscape checkpoint")
    assert "was started with other settings" in note and note.endswith("remove it to start anew")
    assert partial.read_bytes() == kept and lines
    assert not ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")[0].exists()


def test_a_cached_sampled_landscape_lacking_a_trials_final_controller_is_recomputed(tmp_path):
    """A sampled landscape cached by a report of an unfinished sweep lacks controllers that
    later trials end on: the next report does not use it as it is, but recomputes it with every
    final controller (continuing from the sample's checkpoint, kept beside the cache).
    """
    sweep_dir, _ = make_sweep(tmp_path)
    wheel = {c: 0.01 for c in ("SLR", "SRL", "RSS", "RRR")}  # all but RRR: where trials end
    write_landscape(sweep_dir, "two-wheeler", "realistic", wheel, WHEEL_OPT)
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")
    meta = json.loads(json_path.read_text())
    meta.update(method="sampled uniformly, plus extras", controller_space=27)
    json_path.write_text(json.dumps(meta))
    _, asked = report_asking_landscapes(sweep_dir, tmp_path / "r", landscape_limit=10)
    assert asked == []  # the cache holds every controller the trials ended on
    rows = [ln for ln in csv_path.read_text().splitlines()[1:] if not ln.startswith("SRL")]
    csv_path.write_text("controller,mean_velocity,std_velocity,optimal\n" + "\n".join(rows) + "\n")
    out, asked = report_asking_landscapes(sweep_dir, tmp_path / "r2", landscape_limit=10)
    seen = {(robot, physics): extra for robot, physics, _, extra in asked}
    assert list(seen) == [("two-wheeler", "realistic")] and "SRL" in seen[list(seen)[0]]
    md = (out / "report.md").read_text()
    assert "it lacks 1 controller(s) the trials ended on, e.g. SRL" in md


def test_a_cached_landscape_of_another_morphology_is_recomputed(tmp_path):
    """A cache whose JSON names another morphology than the group's is not used but recomputed,
    and the report says why; one that names the group's own morphology is read as it is.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    for robot, morph in (("two-wheeler", get_robot("snake-4").to_dict()),
                         ("quadrupedal-4active", quad_4active().to_dict())):  # fmt: skip
        json_path = ground_truth.landscape_paths(sweep_dir, robot, "realistic")[1]
        meta = json.loads(json_path.read_text())
        json_path.write_text(json.dumps({**meta, "morphology": morph}))
    out, asked = report_asking_landscapes(sweep_dir, tmp_path / "r")
    assert [(robot, physics) for robot, physics, _, _ in asked] == [("two-wheeler", "realistic")]
    notes = json.loads((out / "summary.json").read_text())["landscape_notes"]
    assert "it was computed for a different morphology" in notes["two-wheeler__realistic"]
    assert notes["quadrupedal-4active__realistic"].startswith("read from the cache")


@pytest.mark.slow
def test_a_sampled_landscape_keeps_its_sample_and_adds_later_extras_with_the_same_numbers(
    tmp_path,
):
    """In the sweep folder's cache a sampled landscape keeps its sample's checkpoint (its
    extras' is removed): computed again with more extras, it runs only those, and the extras
    both computations share get the same numbers (each one's headings come from its own code).
    """
    morph = get_robot("two-wheeler")
    sample = {code_to_letters(int(c), 3) for c in sampled_codes(3, 10)}
    outside = sorted({code_to_letters(c, 3) for c in range(27)} - sample)
    sweep_dir, lines = tmp_path / "sweep", []

    def landscape(extra):
        cfg = {"period_s": 0.5, "settle_s": 0.5}
        land, _ = ground_truth.compute_into_cache(
            morph, "realistic", cfg, 10, extra, 3, 1, morph.active_names, sweep_dir, lines.append
        )
        return land

    first = landscape(outside[:1])
    partial = ground_truth.landscape_checkpoint(sweep_dir, "two-wheeler", "realistic")
    assert len(first.controllers) == 11 and set(first.controllers) == sample | {outside[0]}
    assert checkpoint_progress(partial) == (10, 10)
    assert not checkpoint_files(partial)[1].exists()
    json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")[1]
    assert json.loads(json_path.read_text())["sample_size"] == 10
    lines.clear()
    second = landscape(outside[:2])
    assert any(ln.endswith("10 of 10 runs done") for ln in lines), lines
    assert len(second.controllers) == 12 and second.calls == 2
    v1 = dict(zip(first.controllers, first.mean_velocity, strict=True))
    v2 = dict(zip(second.controllers, second.mean_velocity, strict=True))
    assert all(v1[c] == v2[c] for c in v1), (v1, v2)


def test_a_cached_landscape_of_other_settings_is_used_and_the_report_says_so(tmp_path):
    """The cache wins over landscape_periods, --landscape-repeats and --landscape-limit (a
    walker's sample is hours of compute): it is read, never replaced unasked, and the report and
    log say how it falls short.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")
    meta = json.loads(json_path.read_text())
    meta.update(periods=5, repeats=1, method="sampled uniformly, plus extras")
    json_path.write_text(json.dumps(meta))
    before, lines = csv_path.read_bytes(), []

    def no_physics(*a, **k):
        raise AssertionError("a cached landscape is not recomputed")

    old, ground_truth.compute_ground_truth = ground_truth.compute_ground_truth, no_physics
    try:
        out = report.write_report(sweep_dir, tmp_path / "r", log=lines.append)
    finally:
        ground_truth.compute_ground_truth = old
    notes = json.loads((out / "summary.json").read_text())["landscape_notes"]
    note = notes["two-wheeler__realistic"]
    assert "5 periods a run, not 3; 1 repeats, fewer than the 2 asked" in note
    assert "a sample of the 27 controllers, not all of them" in note
    assert f"remove `{csv_path.name}` and `{json_path.name}`" in note
    assert "other settings" not in notes.get("quadrupedal-4active__realistic", "")
    assert any("two-wheeler__realistic: the cached landscape" in m for m in lines)
    assert csv_path.read_bytes() == before


def test_a_cached_sample_is_checked_against_the_sample_the_limit_draws():
    codes = sampled_codes(5, 40)
    land = ground_truth.GroundTruth(
        robot="r", physics="realistic", controllers=[code_to_letters(int(c), 5) for c in codes],
        mean_velocity=np.zeros(40), std_velocity=np.zeros(40), optimal=np.zeros(40, bool),
        enumerated=False, space=243, tolerance=0.1, periods=3, repeats=2, wall_s=0.0,
        origin="cached",
    )  # fmt: skip
    differ = ground_truth.cache_settings_differ
    assert differ(land, 5, 40, 3, 2) == "" and differ(land, 5, 40, 3, 1) == ""  # more repeats
    assert "not the sample of 41" in differ(land, 5, 41, 3, 2)
    assert differ(land, 5, 30, 3, 2, sample_size=40) == ""  # a larger sample than asked
    assert differ(land, 5, 41, 3, 2, sample_size=40) == (
        "a sample of 40 controllers, fewer than the 41 asked"
    )
    assert "not all of them" in differ(land, 5, 243, 3, 2)
    land.enumerated = True
    assert differ(land, 5, 41, 3, 2) == ""
    assert differ(land, 5, 41, 3, 3) == "2 repeats, fewer than the 3 asked"


def test_robots_a_sweep_has_not_run_yet_are_said_to_be_not_run_yet(tmp_path):
    """A group planned in cells.csv whose folder does not exist yet: its rows say 'not run yet',
    the section says how many groups have run, and a robot the sweep never plans still 'lacks'.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    shutil.rmtree(sweep_dir / "groups" / "quadrupedal-4active__realistic")
    manifest = json.loads((sweep_dir / "sweep.json").read_text())
    manifest["status"] = "running"
    manifest["groups"]["quadrupedal-4active__realistic"]["status"] = "pending"
    (sweep_dir / "sweep.json").write_text(json.dumps(manifest))
    out = report.write_report(sweep_dir, tmp_path / "r", log=lambda m: None)
    rows = json.loads((out / "summary.json").read_text())["paper_comparison"]
    quad = [r for r in rows if r["result"].startswith("4-active quadrupedal")]
    assert quad and all(r["status"] == document.NOT_COMPARABLE for r in quad)
    pending = "the 4-active quadrupedal has not run yet (the sweep is unfinished)"
    assert {r["note"] for r in quad if r["physics"] == "realistic"} == {pending}
    # under ussr2008 the sweep never planned it
    assert {r["note"] for r in quad if r["physics"] == "ussr2008"} == {
        "the sweep lacks the 4-active quadrupedal"
    }
    text = (out / "report.md").read_text()
    assert "**The sweep is unfinished: 2 of its 3 groups have run.**" in text


def _disagreeing_copy(sweep_dir, tmp_path, physics):
    """A copy of the sweep whose two-wheeler (under `physics`) held RSS as fast as the optimal
    set and SLR slow, against their landscape velocities.
    """
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy, ignore=shutil.ignore_patterns("report"))
    group = copy / "groups" / f"two-wheeler__{physics}"
    action, reward = np.load(group / "action.npy"), np.load(group / "reward.npy")
    codes = np.array([[code_to_letters(int(c), 3) for c in row] for row in
                      action.astype(int) @ np.array([9, 3, 1])])  # fmt: skip
    reward[codes == "RSS"] = 0.0305 * PERIOD_S
    reward[codes == "SLR"] = 0.004 * PERIOD_S
    np.save(group / "reward.npy", reward)
    return copy


def test_the_landscape_is_checked_against_the_velocities_the_trials_held(built, tmp_path):
    sweep_dir, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    for name, check in summary["landscape_check"].items():  # rewards follow the landscape
        assert check["controllers"], name
        assert not any(r["disagrees"] for r in check["controllers"]), name
    held = {
        r["controller"] for r in summary["landscape_check"]["two-wheeler__realistic"]["controllers"]
    }
    assert {"SSS", "RSS"} <= held  # the random trials' two long runs

    copy = _disagreeing_copy(sweep_dir, tmp_path, "ussr2008")
    old = ground_truth.compute_ground_truth
    ground_truth.compute_ground_truth = lambda *a, **k: pytest.fail("the landscapes are cached")
    try:
        out2 = report.write_report(copy, out_dir=tmp_path / "r", log=lambda m: None)
    finally:
        ground_truth.compute_ground_truth = old
    rows = {
        r["controller"]: r
        for r in json.loads((out2 / "summary.json").read_text())["landscape_check"][
            "two-wheeler__ussr2008"
        ]["controllers"]
    }
    assert rows["RSS"]["disagrees"] and rows["RSS"]["would_join"] and not rows["RSS"]["optimal"]
    np.testing.assert_allclose(rows["RSS"]["held_velocity"], 0.0305, rtol=1e-5)
    assert rows["SLR"]["disagrees"] and rows["SLR"]["would_leave"]
    assert not rows["SSS"]["disagrees"]
    conv = {
        r["physics"]: r["note"]
        for r in json.loads((out2 / "summary.json").read_text())["paper_comparison"]
        if r["result"].startswith("six non-snake robots: trials converged")
    }
    assert "the trials of two-wheeler held controllers" in conv["ussr2008"]
    assert "held controllers" not in conv["realistic"]
    md = (out2 / "report.md").read_text()
    line = next(
        x for x in md.splitlines() if x.startswith("| two-wheeler | ussr2008 |") and "would" in x
    )
    assert "`RSS` would join" in line and "`SLR` would leave" in line
    held_pngs = sorted(p.name for p in out2.glob("s2-held-*.png"))
    assert held_pngs == ["s2-held-two-wheeler__ussr2008.png"]  # the one group that disagrees
    assert (out2 / held_pngs[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("s2-held-*.png"))


def test_only_the_convergence_rows_are_told_the_trials_dispute_the_landscape(
    built, tmp_path, monkeypatch
):
    """The note naming the two-wheeler goes on the rows that count convergence over the six
    robots; the wheeled-against-legged row after them compares learned velocities and has none.
    """
    sweep_dir, _, _, _ = built
    copy = _disagreeing_copy(sweep_dir, tmp_path, "realistic")
    monkeypatch.setattr(comparison, "LEGGED", ("quadrupedal-4active",))  # gives the wheeled row
    out = report.write_report(copy, out_dir=tmp_path / "r", log=lambda m: None)
    rows = json.loads((out / "summary.json").read_text())["paper_comparison"]
    realistic = {r["result"]: r for r in rows if r["physics"] == "realistic"}
    wheeled = realistic["wheeled (two-wheeler) faster than legged robots (learned window velocity)"]
    assert wheeled["status"] != document.NOT_COMPARABLE
    noted = {r for r, row in realistic.items() if "held controllers" in row["note"]}
    assert noted == {
        "six non-snake robots: trials converged within 60 min",
        "six non-snake robots: mean convergence time under 15 min",
    }


def test_where_the_trials_ended_is_the_final_controllers_share_of_the_best(built):
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    velocity = planted_landscape(4, QUAD_OPT)
    best = max(velocity.values())
    quad = [t for t in summary["trials"] if t["robot"] == "quadrupedal-4active"]
    assert len(quad) == 8
    for t in quad:
        np.testing.assert_allclose(
            t["final_share_of_best"], velocity[t["final_controller"]] / best, rtol=1e-5
        )  # the cached CSV keeps 6 significant digits
    accel = sorted(t["final_share_of_best"] for t in quad if t["strategy"] == "accelerated")
    assert accel[0] < 0.5 < 0.97 < accel[1]  # the one that never converges ends on LLLL
    md = (out / "report.md").read_text()
    row = next(
        x
        for x in md.splitlines()
        if x.startswith("| quadrupedal-4active | realistic | accelerated | 4 |")
    )
    assert row.split("|")[5:8] == [" 3 ", " 3 ", " 3 "]
    cell = next(
        c
        for c in summary["cells"]
        if c["robot"] == "quadrupedal-4active" and c["strategy"] == "accelerated"
    )
    np.testing.assert_allclose(cell["final_share_median"], np.median(accel))
