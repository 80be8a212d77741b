"""The sweep report on a synthetic sweep folder whose right answers are known (no physics runs).

The folder has the layout sweep.py writes (sweep.json, cells.csv, groups/ROBOT__PHYSICS run
folders written by results.RunWriter) plus cached landscapes, so write_report never simulates.
Each trial's Q is built so that its preferred controller follows a planned path: it enters the
optimal set at a known period, with blips that censoring must ignore and one fallback that it
must not (the paper's convergence allows it and counts it; the stricter one waits for the return
after it). The random trials' preferred controllers enter the optimal set too, while what they
run (and are rewarded for) stays slow: they must get no convergence.
"""

import csv
import json
import re
import shutil
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli_inline
from scipy import stats as scipy_stats

from mjx_atron.analysis import report
from mjx_atron.analysis.report import claims, comparison, document, groups
from mjx_atron.analysis.report.numbers import fmt_p
from mjx_atron.analysis.report.sections import setup as report_setup
from mjx_atron.analysis.stats import code_to_letters, letters_to_code
from mjx_atron.sim.morphology import get_robot, parse_morphology
from mjx_atron.study import ground_truth, results
from mjx_atron.study.group import module_rows
from mjx_atron.study.landscape import (
    _save_checkpoint,
    checkpoint_files,
    checkpoint_progress,
    sampled_codes,
)
from mjx_atron.study.refine import Refinement, refine
from mjx_atron.study.refine import summary as refinement_summary
from mjx_atron.study.refine import write_csv as write_refinement_csv
from mjx_atron.study.results import RunWriter, create_run_folder, write_csv, write_json

PERIOD_S = 7.0
MINUTES = 60.0
N_PERIODS = int(MINUTES * 60 / PERIOD_S)  # 514
QUAD_OPT = ("LRLR", "RLRL", "RRLL", "LLRR")
WHEEL_OPT = ("SLR", "SRL")
QUAD_NORMAL_CONV = [240, 260, 280, 300]
QUAD_ACCEL_CONV = [150, 160, 170, None]
WHEEL_LATE = N_PERIODS - 5  # an entry too late to be held 10 periods: converged at the end only
WHEEL_CONV = {"normal": [12, 20, 3, WHEEL_LATE], "accelerated": [5, 8, 40]}
RANDOM_ENTERS = 100  # where the random trials' preferred controller enters the optimal set


@dataclass
class Record:
    reward: np.ndarray
    action: np.ndarray
    q: np.ndarray
    com: np.ndarray
    diverged: np.ndarray


@dataclass
class Expected:
    """A synthetic trial's right answers: convergence times (s) by the paper's rule and at the
    end (None: not converged), transitions to convergence (None: not checked), fallbacks.
    """

    time_s: float | None
    n_transitions: int | None
    at_end_s: float | None
    fallbacks: int | None
    learner: bool = True


def _time(period):
    return None if period is None else (period + 1) * PERIOD_S


def _landscape(k: int, optimal) -> dict:
    """Velocity of every controller: the optimal set at 0.03-0.031 m/s, the rest below 0.015."""
    out = {}
    for code in range(3**k):
        c = code_to_letters(code, k)
        out[c] = (
            0.03 + 0.001 * optimal.index(c) / len(optimal)
            if c in optimal
            else (0.002 + 0.012 * ((code * 7) % 11) / 11)
        )
    return out


def _write_landscape(sweep_dir, robot, physics, velocity: dict, optimal) -> None:
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, robot, physics)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    order = sorted(velocity, key=lambda c: -velocity[c])
    with open(csv_path, "w") as f:
        f.write("controller,mean_velocity,std_velocity,optimal\n")
        for c in order:
            f.write(f"{c},{velocity[c]:.6g},0.0005,{int(c in optimal)}\n")
    json_path.write_text(
        json.dumps(
            {
                "robot": robot,
                "physics": physics,
                "controllers_evaluated": len(velocity),
                "controller_space": len(velocity),
                "method": "enumerated",
                "periods": 3,
                "repeats": 2,
                "tolerance": 0.1,
                "optimal": list(optimal),
                "wall_s": 1.0,
            }
        )
    )


# the two-wheeler's ussr2008 landscape has a second stage: its two optimal gaits tied, and the
# screen's third best far below (controller, mean, sd over 10 runs)
WHEEL_REFINED = [("SRL", 0.0302, 0.0010), ("SLR", 0.0301, 0.0012), ("RRS", 0.0129, 0.0008)]


def _write_refinement(sweep_dir, robot, physics, rows, top_k) -> None:
    """A cached landscape's second stage: its CSV and the JSON's summary of it."""
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, robot, physics)
    codes = np.array([letters_to_code(c) for c, _, _ in rows])
    r = Refinement(codes, np.array([m for _, m, _ in rows]), np.array([d for *_, d in rows]), 10,
                   0.1, top_k)  # fmt: skip
    write_refinement_csv(r, len(rows[0][0]), ground_truth.refined_path(csv_path))
    meta = json.loads(json_path.read_text())
    meta["refined"] = refinement_summary(r, len(rows[0][0]))
    json_path.write_text(json.dumps(ground_truth.json_ready(meta)))


def _path(segments, n=N_PERIODS) -> list[str]:
    """Controllers per period from [(first period, controller), ...]."""
    out = []
    for i, (start, c) in enumerate(segments):
        end = segments[i + 1][0] if i + 1 < len(segments) else n
        out += [c] * (end - start)
    return out


def _quad_paths():
    """(strategy, path, expected convergence period or None, transitions to convergence, the
    convergence period at the end or None, fallbacks after convergence).
    """
    trials = []
    for i, cn in enumerate(QUAD_NORMAL_CONV):
        seg = [(0, "SSSS"), (cn - 90, "LSSS"), (cn - 60, "LRSS"), (cn - 30, "LRLS"), (cn, "LRLR")]
        path = _path(seg)
        at_end, n_tr, fallbacks = cn, 4, 0
        if i == 0:  # a 1-period blip before and a 2-period excursion after: both censored
            path[cn - 75] = "RRRR"
            path[cn + 50 : cn + 52] = ["LRLS"] * 2
        if i == 1:  # a 3-period fallback is real: the paper's convergence keeps its first entry
            path[cn + 40 : cn + 43] = ["LRLS"] * 3  # and counts it; at the end: after it
            at_end, fallbacks = cn + 43, 1
        if i == 2:  # one extra 1-step move before converging, within the optimal set after
            path[cn - 10 : cn] = ["LRLL"] * 10
            path[cn + 100 :] = ["RLRL"] * (N_PERIODS - cn - 100)
            n_tr = 5
        trials.append(("normal", path, cn, n_tr, at_end, fallbacks))
    for cn in QUAD_ACCEL_CONV:
        if cn is None:
            trials.append(("accelerated", _path([(0, "SSSS"), (40, "LLLL")]), None, None, None, 0))
            continue
        seg = [(0, "SSSS"), (cn - 60, "RSSS"), (cn - 30, "RLSS"), (cn, "RLRL")]
        trials.append(("accelerated", _path(seg), cn, 3, cn, 0))
    return trials


def _wheel_paths():
    """(strategy, alpha, epsilon, preferred path, expected convergence period or None, the path
    run or None where it is the preferred one).
    """
    trials = []
    rng = np.random.default_rng(1)
    init = ["RRR", "LLL", "SSS"]  # the initial phase: ignored by the report
    for _ in range(3):
        preferred = init + _path([(0, "SSS"), (RANDOM_ENTERS, WHEEL_OPT[0])])[3:]
        run = init + _path([(0, "SSS"), (200, "RSS")])[3:]
        trials.append(("random", 0.1, 1.0, preferred, None, run))
    for strategy, convs in WHEEL_CONV.items():
        for alpha in (0.1, 0.5):
            for cn in convs:
                start_c = ["RRS", "LSS", "SSR"][int(rng.integers(3))]
                seg = [(0, start_c), (cn, WHEEL_OPT[int(rng.integers(2))])]
                if cn <= 3:
                    seg = [(0, WHEEL_OPT[0])]
                trials.append((strategy, alpha, 0.2, init + _path(seg)[3:], cn, None))
    return trials


def _q_of(path, active, n_modules) -> np.ndarray:
    q = np.zeros((len(path), n_modules, 3), np.float32)
    for t, c in enumerate(path):
        for m, letter in zip(active, c, strict=True):
            q[t, m, "SRL".index(letter)] = 1.0
    return q


def _write_group(sweep_dir, morph, physics, trials, cells_of, velocity, env, rng):
    """trials: (cell, preferred path, q_init[, path run]); writes groups/ROBOT__PHYSICS with
    RunWriter: each trial runs (and is rewarded for) its preferred path unless it has one of its
    own to run.
    """
    group = f"{morph.name}__{physics}"
    folder = create_run_folder(sweep_dir / "groups" / group)
    active = np.flatnonzero(morph.active)
    n = len(trials)
    q = np.stack([_q_of(t[1], active, morph.n_modules) for t in trials])
    run = [t[3] if len(t) > 3 and t[3] is not None else t[1] for t in trials]
    v = np.array([[velocity[c] for c in p] for p in run])
    reward = ((v + rng.normal(0, 0.001, v.shape)) * PERIOD_S).astype(np.float32)
    rec = Record(
        reward=reward,
        action=np.stack([_q_of(p, active, morph.n_modules) for p in run]).argmax(-1).astype(
            np.int8),
        q=q,
        com=np.zeros((n, N_PERIODS, 3), np.float32),
        diverged=np.zeros((n, N_PERIODS), bool),
    )
    specs = []
    for i, (cell, _, q_init, *_) in enumerate(trials):
        c = cells_of[cell]
        specs.append(
            {
                "index": sum(1 for x in trials[:i] if x[0] == cell),
                "robot": morph.name,
                "strategy": c["strategy"],
                "alpha": c["alpha"],
                "epsilon": c["epsilon"],
                "seed": 0,
                "q_init": q_init,
                "cell": cell,
                "physics": physics,
            }
        )
    meta = {
        "config": {
            "sweep": "synthetic",
            "minutes": MINUTES,
            "seed": 0,
            "robot": morph.name,
            "morphology": morph.to_dict(),
            "physics": physics,
            "timestep": 0.005,
            "period_s": PERIOD_S,
            "settle_s": 2.0,
            "reward": "3d",
            "n_periods": N_PERIODS,
            "chunk_periods": 16,
            "n_trials": n,
        },
        "environment": env,
    }
    writer = RunWriter(folder, meta, specs, module_rows(morph), (n, N_PERIODS, morph.n_modules))
    writer.add(0, rec)
    writer.finish(timing={"wall_s": 1.0, "compile_s": 0.5, "physics_steps": 1, "steps_per_s": 1.0})
    return group


def _quad_4active():
    """The paper's 4-active quadrupedal (the y modules disabled), as make_sweep's groups run it."""
    quad = get_robot("quadrupedal").to_dict()
    quad.update(name="quadrupedal-4active", disabled=["y1", "y2", "y3", "y4"])
    return parse_morphology(quad)


def make_sweep(tmp_path):
    """A sweep folder with known answers; returns (folder, expected convergence per trial)."""
    sweep_dir = tmp_path / "sweep"
    sweep_dir.mkdir()
    env = {"mjx_atron": "0.1.0", "python": "3.12", "jax": "x", "mujoco": "y", "platform": "cpu",
           "device": "cpu", "device_count": 1, "git_commit": "abc"}  # fmt: skip
    rng = np.random.default_rng(0)
    quad = _quad_4active()
    wheel = get_robot("two-wheeler")
    cells, expected, groups = [], {}, {}

    def cell(robot, physics, strategy, alpha, epsilon, q_init, trials):
        cells.append(
            {"cell": len(cells), "robot": robot, "physics": physics, "strategy": strategy,
             "alpha": alpha, "epsilon": epsilon, "q_init": q_init, "trials": trials,
             "group": f"{robot}__{physics}"}
        )  # fmt: skip
        return len(cells) - 1

    quad_v = _landscape(4, QUAD_OPT)
    _write_landscape(sweep_dir, quad.name, "realistic", quad_v, QUAD_OPT)
    qt = _quad_paths()
    c_norm = cell(quad.name, "realistic", "normal", 0.1, 0.2, "0.1 0 0", 4)
    c_acc = cell(quad.name, "realistic", "accelerated", 0.1, 0.2, "0.1 0 0", 4)
    rows = [(c_norm if s == "normal" else c_acc, p, "0.1 0 0") for s, p, *_ in qt]
    by = {c["cell"]: c for c in cells}
    g = _write_group(sweep_dir, quad, "realistic", rows, by, quad_v, env, rng)
    groups[g] = [c_norm, c_acc]
    for i, (s, _, cn, ntr, at_end, fallbacks) in enumerate(qt):
        cid = c_norm if s == "normal" else c_acc
        index = sum(1 for x in rows[:i] if x[0] == cid)
        expected[(g, cid, index)] = Expected(_time(cn), ntr, _time(at_end), fallbacks)

    wheel_v = _landscape(3, WHEEL_OPT)
    for physics in ("realistic", "ussr2008"):
        _write_landscape(sweep_dir, wheel.name, physics, wheel_v, WHEEL_OPT)
        if physics == "ussr2008":
            _write_refinement(sweep_dir, wheel.name, physics, WHEEL_REFINED, top_k=3)
        wt = _wheel_paths()
        ids = {}
        for s, a, e, *_ in wt:
            if (s, a) not in ids:
                ids[(s, a)] = cell(wheel.name, physics, s, a, e, "", 0)
        for s, a, *_ in wt:
            cells[ids[(s, a)]]["trials"] += 1
        rows = [(ids[(s, a)], p, "", run) for s, a, _, p, _, run in wt]
        by = {c["cell"]: c for c in cells}
        g = _write_group(sweep_dir, wheel, physics, rows, by, wheel_v, env, rng)
        groups[g] = sorted(set(ids.values()))
        for i, (s, a, _, _, cn, _) in enumerate(wt):
            cid = ids[(s, a)]
            index = sum(1 for x in rows[:i] if x[0] == cid)
            if s == "random":  # not a learner: no convergence by either rule
                expected[(g, cid, index)] = Expected(None, None, None, None, learner=False)
                continue
            first = None if cn == WHEEL_LATE else cn  # (too late to be held HOLD_PERIODS)
            expected[(g, cid, index)] = Expected(_time(first), None, _time(cn), 0)

    write_csv(sweep_dir / "cells.csv", list(cells[0]), cells)
    (sweep_dir / "sweep.toml").write_text('name = "synthetic"\ndescription = "test sweep"\n')
    write_json(
        sweep_dir / "sweep.json",
        {
            "format": "mjx-atron-sweep/1",
            "name": "synthetic",
            "status": "complete",
            "minutes": MINUTES,
            "n_periods": N_PERIODS,
            "period_s": PERIOD_S,
            "seed": 0,
            "n_trials": sum(c["trials"] for c in cells),
            "trial_hours": 1.0,
            "groups": {
                g: {"folder": f"groups/{g}", "status": "complete", "cells": cs, "wall_s": 1.0}
                for g, cs in groups.items()
            },
            "environment": env,
            "command": "synthetic",
            "wall_s": 3.0,
        },
    )
    return sweep_dir, expected


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    sweep_dir, expected = make_sweep(tmp)
    logs = []

    def no_physics(*a, **k):
        raise AssertionError("the report must use the cached landscapes")

    old = ground_truth.compute_ground_truth
    ground_truth.compute_ground_truth = no_physics
    try:
        out = report.write_report(sweep_dir, log=logs.append)
    finally:
        ground_truth.compute_ground_truth = old
    return sweep_dir, out, expected, logs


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


def test_the_answer_tells_learning_against_random_and_where_the_learners_ended(built):
    """The report's first lines (and summary.json's answer): per group, the learners' window
    velocity against random's with its P, and the learners that ended in the optimal set.
    """
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    answer = summary["answer"]
    n_learning = sum(1 for s, *_ in _wheel_paths() if s != "random")
    for physics in ("realistic", "ussr2008"):
        mine = [line for line in answer if line.startswith(f"two-wheeler ({physics}): ")]
        assert len(mine) == 2, answer
        assert f"its {n_learning} learning trials moved at" in mine[0]
        assert "its 3 random ones at" in mine[0] and mine[0].endswith(": learning beats random.")
        assert f"{n_learning} of {n_learning} learning trials ended in the optimal set" in mine[1]
    md = (out / "report.md").read_text().split("\n\n")
    assert md[1 : 1 + len(answer)] == [f"**{line}**" for line in answer]


def test_convergence_times_are_the_constructed_ones(built):
    """Both rules per trial (the paper's first entry, the stricter at the end), none for random
    trials; per cell, both columns in summary.json and summary.csv.
    """
    _, out, expected, _ = built
    summary = json.loads((out / "summary.json").read_text())
    got = {(t["group"], t["cell"], t["index"]): t for t in summary["trials"]}
    assert set(got) == set(expected)
    for key, want in expected.items():
        t = got[key]
        assert t["convergence_time_s"] == want.time_s, (key, t["convergence_time_s"], want)
        assert t["convergence_at_end_time_s"] == want.at_end_s, (key, t, want)
        assert t["fallbacks"] == want.fallbacks, key
        if want.learner:
            assert t["converged"] == (want.time_s is not None), key
            assert t["converged_at_end"] == (want.at_end_s is not None), key
        else:
            assert t["converged"] is None and t["converged_at_end"] is None, key
            assert t["convergence_period"] is None and t["final_in_optimal"] is None, key
        if want.n_transitions is not None:
            assert t["n_transitions_to_convergence"] == want.n_transitions, key
    # per cell: mean of the constructed convergence times of the converged trials
    cells = {c["cell"]: c for c in summary["cells"]}
    normal = [(c + 1) * PERIOD_S for c in QUAD_NORMAL_CONV]  # the paper's: the first entries
    assert cells[0]["convergence_s_mean"] == pytest.approx(np.mean(normal))
    assert cells[0]["converged_fraction"] == 1.0 and cells[0]["n_with_fallbacks"] == 1
    normal[1] += 43 * PERIOD_S  # at the end: after the fallback
    assert cells[0]["convergence_at_end_s_mean"] == pytest.approx(np.mean(normal))
    assert cells[0]["converged_at_end_fraction"] == 1.0
    assert cells[1]["converged_fraction"] == 0.75
    assert cells[1]["convergence_s_mean"] == pytest.approx(np.mean([151, 161, 171]) * PERIOD_S)
    first = [(c + 1) * PERIOD_S for c in QUAD_NORMAL_CONV]
    lo, hi = cells[0]["convergence_s_ci_lo"], cells[0]["convergence_s_ci_hi"]
    assert min(first) <= lo <= np.mean(first) <= hi <= max(first)
    assert cells[0]["transitions_mean"] == pytest.approx(np.mean([4, 4, 5, 4]))
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(summary["cells"])
    assert float(rows[0]["convergence_s_mean"]) == pytest.approx(np.mean(first))
    assert float(rows[0]["convergence_at_end_s_mean"]) == pytest.approx(np.mean(normal))


def test_random_trials_get_no_convergence_and_both_rules_are_columns(built):
    """The random trials' preferred controllers enter the optimal set (as a random robot's Q
    does): they are not learners, so no convergence, fallback or final-controller figure of
    theirs is in summary.csv, summary.json or the report's tables; both rules are columns.
    """
    _, out, _, _ = built
    with open(out / "summary.csv", newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert {"n_converged", "converged_fraction", "convergence_s_mean", "n_with_fallbacks",
            "n_converged_at_end", "converged_at_end_fraction",
            "convergence_at_end_s_mean"} <= set(reader.fieldnames)  # fmt: skip
    random_rows = [r for r in rows if r["strategy"] == "random"]
    assert len(random_rows) == 2  # (the two-wheeler under each preset)
    for r in random_rows:
        assert r["velocity_mean"] != ""
        for k in groups.CONVERGENCE_COLUMNS:
            assert r[k] == "", (k, r[k])
    learner = next(r for r in rows if r["robot"] == "two-wheeler" and r["strategy"] == "normal")
    # alpha 0.1: entries at 12, 20, 3 and the late one, in the set at the end for 5 periods
    assert float(learner["converged_fraction"]) == 0.75
    assert float(learner["converged_at_end_fraction"]) == 1.0
    assert int(learner["n_converged"]) == 3 and int(learner["n_converged_at_end"]) == 4
    md = (out / "report.md").read_text()
    assert "**Convergence, two rules.**" in md
    physics = md[md.index("## 10. Physics presets") :]
    lines = [x for x in physics.splitlines() if x.startswith("| two-wheeler | ")]
    rnd = next(x for x in lines if x.startswith("| two-wheeler | random |"))
    assert rnd.split("|")[6:8] == [" - ", " - "]
    assert "; at the end 4/4" in next(x for x in lines if x.startswith("| two-wheeler | normal |"))
    landscape = next(x for x in md.splitlines() if x.startswith("| two-wheeler | realistic | enum"))
    n_learning = sum(1 for s, *_ in _wheel_paths() if s != "random")
    assert f"| {n_learning} of {n_learning} learning trials |" in landscape


def test_table1_counts_censored_transitions(built):
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    quad = [t for t in summary["transitions"] if t["robot"] == "quadrupedal-4active"]
    normal = next(t for t in quad if t["strategy"] == "normal")
    # up to the paper's convergence (the first held entry): the fallback and its return after it
    # are not counted
    assert sorted(normal["per_trial"]) == [4, 4, 4, 5]
    # all moves are 1-step: every planned change differs in one module
    assert normal["size_counts"] == {"1": 17, "2": 0, "3": 0, "4": 0}
    acc = next(t for t in quad if t["strategy"] == "accelerated")
    assert acc["n_counted"] == 3 and acc["per_trial"] == [3, 3, 3]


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
    seen = []

    def record(morph, physics, config, limit, extra, periods, repeats, **kw):
        seen.append((morph.name, limit))
        raise RuntimeError("no physics in this test")

    old = ground_truth.compute_ground_truth
    ground_truth.compute_ground_truth = record
    try:
        report.write_report(sweep_dir, tmp_path / "r", landscape_limit=6561, log=lambda m: None)
    finally:
        ground_truth.compute_ground_truth = old
    assert seen and all(limit == 6561 for _, limit in seen), seen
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
    assert meta["config"] == {"period_s": 0.5, "settle_s": 0.5, "reward": "3d", "timestep": 0.005}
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
    quad = _quad_4active()
    velocity = _landscape(4, QUAD_OPT)
    cell = {"cell": 0, "robot": quad.name, "physics": "realistic", "strategy": "accelerated",
            "alpha": 0.1, "epsilon": 0.2, "q_init": "0.1 0 0", "trials": 0}  # fmt: skip
    accelerated = [(p, cn) for s, p, cn, *_ in _quad_paths() if s == "accelerated"]
    env = {"mjx_atron": "0.1.0", "python": "3.12", "platform": "cpu", "device": "cpu"}
    rng = np.random.default_rng(0)
    group = _write_group(tmp_path, quad, "realistic", [(0, p, "0.1 0 0") for p, _ in accelerated],
                         {0: cell}, velocity, env, rng)  # fmt: skip
    run_dir = tmp_path / "groups" / group
    _write_landscape(run_dir, quad.name, "realistic", velocity, QUAD_OPT)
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
    _write_landscape(sweep_dir, "two-wheeler", "realistic", wheel, WHEEL_OPT)
    csv_path, json_path = ground_truth.landscape_paths(sweep_dir, "two-wheeler", "realistic")
    meta = json.loads(json_path.read_text())
    meta.update(method="sampled uniformly, plus extras", controller_space=27)
    json_path.write_text(json.dumps(meta))
    seen = {}

    def record(morph, physics, config, limit, extra, periods, repeats, **kw):
        seen[(morph.name, physics)] = extra
        raise RuntimeError("no physics in this test")

    old, ground_truth.compute_ground_truth = ground_truth.compute_ground_truth, record
    try:
        out = report.write_report(sweep_dir, tmp_path / "r", landscape_limit=10, log=lambda m: None)
    finally:
        ground_truth.compute_ground_truth = old
    assert seen == {}  # the cache holds every controller the trials ended on
    rows = [ln for ln in csv_path.read_text().splitlines()[1:] if not ln.startswith("SRL")]
    csv_path.write_text("controller,mean_velocity,std_velocity,optimal\n" + "\n".join(rows) + "\n")
    ground_truth.compute_ground_truth = record
    try:
        out = report.write_report(
            sweep_dir, tmp_path / "r2", landscape_limit=10, log=lambda m: None
        )
    finally:
        ground_truth.compute_ground_truth = old
    assert list(seen) == [("two-wheeler", "realistic")] and "SRL" in seen[list(seen)[0]]
    md = (out / "report.md").read_text()
    assert "it lacks 1 controller(s) the trials ended on, e.g. SRL" in md


def test_a_cached_landscape_of_another_morphology_is_recomputed(tmp_path):
    """A cache whose JSON names another morphology than the group's is not used but recomputed,
    and the report says why; one that names the group's own morphology is read as it is.
    """
    sweep_dir, _ = make_sweep(tmp_path)
    for robot, morph in (("two-wheeler", get_robot("snake-4").to_dict()),
                         ("quadrupedal-4active", _quad_4active().to_dict())):  # fmt: skip
        json_path = ground_truth.landscape_paths(sweep_dir, robot, "realistic")[1]
        meta = json.loads(json_path.read_text())
        json_path.write_text(json.dumps({**meta, "morphology": morph}))
    seen = []

    def record(morph, physics, config, limit, extra, periods, repeats, **kw):
        seen.append((morph.name, physics))
        raise RuntimeError("no physics in this test")

    old, ground_truth.compute_ground_truth = ground_truth.compute_ground_truth, record
    try:
        out = report.write_report(sweep_dir, tmp_path / "r", log=lambda m: None)
    finally:
        ground_truth.compute_ground_truth = old
    assert seen == [("two-wheeler", "realistic")]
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
    velocity = _landscape(4, QUAD_OPT)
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


def test_the_second_stage_is_shown_with_its_noise(built):
    """A cached second stage sets the best (its mean, with its standard error) and the edge test;
    the groups without one say how to get one.
    """
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    refined = summary["landscapes"]["two-wheeler__ussr2008"]["refined"]
    (best, m, sd), (second, m2, sd2) = WHEEL_REFINED[:2]
    assert refined["best"] == best and refined["best_velocity"] == pytest.approx(m)
    assert refined["best_standard_error"] == pytest.approx(sd / np.sqrt(10))
    assert set(refined["tied_with_best"]) == {best, second}  # 0.0001 apart, SE 0.0003-0.0004
    assert summary["landscapes"]["two-wheeler__ussr2008"]["best_velocity"] == pytest.approx(m)
    assert summary["landscapes"]["two-wheeler__realistic"]["refined"] is None
    # the cut at 90% of 0.0302 lies 3 SE below SLR's mean and 67 SE above RRS's: outside the noise
    z = min((m2 - 0.9 * m) / (sd2 / np.sqrt(10)), (0.9 * m - 0.0129) / (0.0008 / np.sqrt(10)))
    assert refined["edge_z"] == pytest.approx(z, rel=1e-4) and refined["edge_outside_noise"]
    md = (out / "report.md").read_text()
    assert "**Second stage (the de-noised sets).**" in md
    row = next(x for x in md.splitlines() if x.startswith("| two-wheeler | ussr2008 | 3 (best 3"))
    assert f"`{best}` {m:.4f} ± {sd / np.sqrt(10):.4f} m/s" in row
    assert f"2: `{best}`, `{second}`" in row and f"{z:.1f} SE: outside the noise" in row


def test_a_second_stage_asked_for_runs_only_what_the_cache_lacks(tmp_path, monkeypatch):
    """with_second_stage: a cached second stage lacking a trial's final controller runs just it
    and rewrites the cache; one that holds all asked runs nothing; more runs asked run all.
    """
    wheel = get_robot("two-wheeler")
    _write_landscape(tmp_path, wheel.name, "realistic", _landscape(3, WHEEL_OPT), WHEEL_OPT)
    _write_refinement(tmp_path, wheel.name, "realistic", WHEEL_REFINED[:2], top_k=2)
    paths = ground_truth.landscape_paths(tmp_path, wheel.name, "realistic")
    land, _ = ground_truth.read_landscape_cache(*paths, 3)
    ran = []

    def evaluate(codes, repeats):  # 0.0300 m/s for every controller run now
        ran.append(sorted(code_to_letters(codes, 3).tolist()))
        return np.full((len(codes), repeats), 0.03) + 1e-4 * np.arange(repeats)

    def refine_landscape(morph, physics, periods, codes, mean, top_k, repeats, include,
                         tolerance, config, known=None, log=None):  # fmt: skip
        return refine(evaluate, codes, mean, top_k, repeats, include, tolerance, known), 1.0

    monkeypatch.setattr(ground_truth.ls, "refine_landscape", refine_landscape)
    note = ground_truth.with_second_stage(land, wheel, {}, ["RSS", "SLR"], 2, 10, lambda m: None)
    assert ran == [["RSS"]] and "second stage (3 controllers x 10 runs)" in note, note
    assert "RSS" in land.optimal_letters  # (0.0300 + its noise is within 10% of the best)
    again, meta = ground_truth.read_landscape_cache(*paths, 3)
    assert sorted(code_to_letters(again.refinement.codes, 3).tolist()) == ["RSS", "SLR", "SRL"]
    assert meta["refined"]["controllers"] == 3 and "RSS" in meta["optimal"]
    assert ground_truth.with_second_stage(again, wheel, {}, ["RSS"], 2, 10, print) == ""
    assert ground_truth.with_second_stage(again, wheel, {}, ["RSS"], 2, 20, print)
    assert ran[-1] == ["RSS", "SLR", "SRL"]  # 20 runs each asked: all of them anew
    assert ground_truth.with_second_stage(again, wheel, {}, [], 0, 10, print) == ""  # not asked


def test_the_claims_table_has_one_row_per_claim_with_a_verdict_per_preset(built):
    """Every claim of the paper, in order, with a verdict under each preset; its checks are the
    comparison's rows of its key; the claims this package cannot test say why.
    """
    _, out, _, _ = built
    summary = json.loads((out / "summary.json").read_text())
    table = {c["claim"]: c for c in summary["claims"]}
    assert [c["claim"] for c in summary["claims"]] == [c.key for c in claims.CLAIMS]
    assert all(set(c["physics"]) == {"realistic", "ussr2008"} for c in table.values())
    assert {r["claim"] for r in summary["paper_comparison"]} <= set(table)
    real = {k: c["physics"]["realistic"] for k, c in table.items()}
    # 7 of the 8 quadrupedal trials converge (Fisher exact against 20/20: P = 8/28)
    assert real[claims.QUAD4_CONVERGED]["ours"].startswith("7/8 ")
    assert real[claims.QUAD4_CONVERGED]["verdict"] == document.AGREES
    assert real[claims.QUAD4_FALLBACKS]["ours"] == "1 of 7 (1 fallback in all)"
    assert real[claims.QUAD4_OPTIMA]["verdict"] == document.AGREES  # the four planted optima
    assert table[claims.QUAD4_OPTIMA]["physics"]["ussr2008"]["verdict"] == document.NOT_COMPARABLE
    for key in (claims.SAME_GAITS, claims.HAND_DESIGNED, claims.SCALING, claims.PHYSICAL):
        assert table[key]["why_not"] and all(
            p["verdict"] == document.NOT_MEASURED for p in table[key]["physics"].values())
    md = (out / "report.md").read_text()
    claims_md = md[md.index("### The paper's claims") : md.index("### Every figure, beside ours")]
    assert "| verdict (realistic) |" in claims_md and "| verdict (ussr2008) |" in claims_md
    assert "not measured: it needs each robot's symmetry group" in claims_md
    assert claims.verdict([document.AGREES, document.INCONCLUSIVE]) == document.INCONCLUSIVE
    assert claims.verdict([document.AGREES, document.NOT_COMPARABLE,
                           document.DIFFERS]) == document.DIFFERS  # fmt: skip
    assert claims.verdict([document.AGREES] * 3) == document.AGREES and claims.verdict([]) == "-"
