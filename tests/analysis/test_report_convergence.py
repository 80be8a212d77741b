"""The report's convergence by both rules, its second stages and the paper's claims table, on the
synthetic sweep of report_sweep (no physics runs).
"""

import csv
import json

import numpy as np
import pytest
from report_sweep import (
    PERIOD_S,
    QUAD_NORMAL_CONV,
    WHEEL_OPT,
    WHEEL_REFINED,
    make_sweep,
    planted_landscape,
    wheel_paths,
    write_landscape,
    write_refinement,
)

from mjx_atron.analysis import report
from mjx_atron.analysis.report import claims, document, groups
from mjx_atron.analysis.stats import code_to_letters
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study import ground_truth
from mjx_atron.study.refine import refine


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
    n_learning = sum(1 for s, *_ in wheel_paths() if s != "random")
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
    write_landscape(tmp_path, wheel.name, "realistic", planted_landscape(3, WHEEL_OPT), WHEEL_OPT)
    write_refinement(tmp_path, wheel.name, "realistic", WHEEL_REFINED[:2], top_k=2)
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


def test_a_diverged_trial_is_counted_apart_not_averaged_into_its_cell(tmp_path, monkeypatch):
    sweep_dir, _ = make_sweep(tmp_path)
    group = sorted((sweep_dir / "groups").iterdir())[0]
    reward = np.load(group / "reward.npy")
    reward[0, 5:] = np.nan  # trial 0 diverged in period 5: frozen, NaN rewards from there
    np.save(group / "reward.npy", reward)
    diverged = np.zeros(reward.shape, bool)
    diverged[0, 5:] = True
    np.save(group / "diverged.npy", diverged)
    with open(group / "trials.csv", newline="") as f:
        cell = int(next(csv.DictReader(f))["cell"])

    def no_physics(*a, **k):
        raise AssertionError("the report must use the cached landscapes")

    monkeypatch.setattr(ground_truth, "compute_ground_truth", no_physics)
    out = report.write_report(sweep_dir, tmp_path / "report", log=lambda *_: None)
    with open(out / "summary.csv", newline="") as f:
        row = next(r for r in csv.DictReader(f) if int(r["cell"]) == cell)
    assert int(row["n_diverged"]) == 1
    assert np.isfinite(float(row["velocity_mean"])) and np.isfinite(float(row["velocity_share"]))
