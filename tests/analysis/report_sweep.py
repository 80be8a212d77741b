"""The synthetic sweep folder the report tests read, with its right answers (no physics runs).

The folder has the layout sweep.py writes (sweep.json, cells.csv, groups/ROBOT__PHYSICS run
folders written by results.RunWriter) plus cached landscapes, so write_report never simulates.
Each trial's Q is built so that its preferred controller follows a planned path: it enters the
optimal set at a known period, with blips that censoring must ignore and one fallback that it
must not (the paper's convergence allows it and counts it; the stricter one waits for the return
after it). The random trials' preferred controllers enter the optimal set too, while what they
run (and are rewarded for) stays slow: they must get no convergence.
"""

import json
from dataclasses import dataclass

import numpy as np

from mjx_atron.analysis import report
from mjx_atron.analysis.stats import code_to_letters, letters_to_code
from mjx_atron.sim.morphology import get_robot, parse_morphology
from mjx_atron.study import ground_truth
from mjx_atron.study.group import module_rows
from mjx_atron.study.refine import Refinement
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


def planted_landscape(k: int, optimal) -> dict:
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


def write_landscape(sweep_dir, robot, physics, velocity: dict, optimal) -> None:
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


def write_refinement(sweep_dir, robot, physics, rows, top_k) -> None:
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


def quad_paths():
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


def wheel_paths():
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


def write_group(sweep_dir, morph, physics, trials, cells_of, velocity, env, rng):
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


def quad_4active():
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
    quad = quad_4active()
    wheel = get_robot("two-wheeler")
    cells, expected, groups = [], {}, {}

    def cell(robot, physics, strategy, alpha, epsilon, q_init, trials):
        cells.append(
            {"cell": len(cells), "robot": robot, "physics": physics, "strategy": strategy,
             "alpha": alpha, "epsilon": epsilon, "q_init": q_init, "trials": trials,
             "group": f"{robot}__{physics}"}
        )  # fmt: skip
        return len(cells) - 1

    quad_v = planted_landscape(4, QUAD_OPT)
    write_landscape(sweep_dir, quad.name, "realistic", quad_v, QUAD_OPT)
    qt = quad_paths()
    c_norm = cell(quad.name, "realistic", "normal", 0.1, 0.2, "0.1 0 0", 4)
    c_acc = cell(quad.name, "realistic", "accelerated", 0.1, 0.2, "0.1 0 0", 4)
    rows = [(c_norm if s == "normal" else c_acc, p, "0.1 0 0") for s, p, *_ in qt]
    by = {c["cell"]: c for c in cells}
    g = write_group(sweep_dir, quad, "realistic", rows, by, quad_v, env, rng)
    groups[g] = [c_norm, c_acc]
    for i, (s, _, cn, ntr, at_end, fallbacks) in enumerate(qt):
        cid = c_norm if s == "normal" else c_acc
        index = sum(1 for x in rows[:i] if x[0] == cid)
        expected[(g, cid, index)] = Expected(_time(cn), ntr, _time(at_end), fallbacks)

    wheel_v = planted_landscape(3, WHEEL_OPT)
    for physics in ("realistic", "ussr2008"):
        write_landscape(sweep_dir, wheel.name, physics, wheel_v, WHEEL_OPT)
        if physics == "ussr2008":
            write_refinement(sweep_dir, wheel.name, physics, WHEEL_REFINED, top_k=3)
        wt = wheel_paths()
        ids = {}
        for s, a, e, *_ in wt:
            if (s, a) not in ids:
                ids[(s, a)] = cell(wheel.name, physics, s, a, e, "", 0)
        for s, a, *_ in wt:
            cells[ids[(s, a)]]["trials"] += 1
        rows = [(ids[(s, a)], p, "", run) for s, a, _, p, _, run in wt]
        by = {c["cell"]: c for c in cells}
        g = write_group(sweep_dir, wheel, physics, rows, by, wheel_v, env, rng)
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


def report_asking_landscapes(sweep_dir, out, **kwargs):
    """The report of sweep_dir into out with every landscape computation refused (no physics
    in these tests) and recorded: (report folder, the (robot, physics, limit, extra) of each
    landscape the report asked to compute, in order).
    """
    asked = []

    def record(morph, physics, config, limit, extra, periods, repeats, **kw):
        asked.append((morph.name, physics, limit, extra))
        raise RuntimeError("no physics in this test")

    old, ground_truth.compute_ground_truth = ground_truth.compute_ground_truth, record
    try:
        return report.write_report(sweep_dir, out, log=lambda m: None, **kwargs), asked
    finally:
        ground_truth.compute_ground_truth = old
