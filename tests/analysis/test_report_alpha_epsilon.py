"""Section 8 (ALPHA x EPSILON) on the small synthetic sweep of settings_sweep, whose region,
disagreeing robot, wide CIs and missing landscape are planted: its maps' marks, the region and
the written answers, summary.csv's CI columns (no physics, no run folders).
"""

import csv
import math

import pytest
from settings_sweep import (
    ALPHAS,
    COMMON,
    DISAGREES,
    EPSILONS,
    GOOD,
    NEAR_REACHES,
    NEAR_SHORT,
    NO_LANDSCAPE,
    NO_LANDSCAPE_NOTE,
    PHYSICS,
    REGION,
    ROBOTS,
    WIDE_CONVERGED,
    WIDE_TIME,
    WIDE_VELOCITY,
    make_context,
)

from mjx_atron.analysis.report import writer
from mjx_atron.analysis.report.groups import CSV_FIELDS
from mjx_atron.analysis.report.heatmaps import WIDE_SHARE
from mjx_atron.analysis.report.sections.alpha_epsilon import alpha_epsilon_section
from mjx_atron.analysis.report.settings_region import RobotCells, compare_regions, physics_answer


def rc(setting) -> list[int]:
    """A setting's (row, column) on a map: ALPHA row, EPSILON column."""
    return [ALPHAS.index(setting[0]), EPSILONS.index(setting[1])]


def settings(xs) -> set:
    return {tuple(x) for x in xs}


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    """(the context, section 8 written from it, its summary.json entry)."""
    ctx = make_context(tmp_path_factory.mktemp("alpha-epsilon"))
    sec = alpha_epsilon_section(ctx)
    return ctx, sec, sec.summary["alpha_epsilon"]


def test_the_planted_region_common_settings_and_disagreeing_robot_are_found(section):
    """Per strategy: each robot's good settings are the planted ones (the CI test at its edge:
    a lower share whose CI reaches the best counts, the same share with a short CI does not), the
    region is the planted one, and without one the common settings and the robot that misses
    them.
    """
    _, _, found = section
    (ans,) = found["answers"]
    assert ans["physics"] == PHYSICS
    assert list(ans["left_out"]) == [NO_LANDSCAPE] and NO_LANDSCAPE_NOTE in ans["left_out"][
        NO_LANDSCAPE]
    for strategy, planted in GOOD.items():
        a = ans["strategies"][strategy]
        assert a["robots"] == list(ROBOTS) and len(a["settings"]) == len(ALPHAS) * len(EPSILONS)
        want = {r: set(planted[r]) for r in ROBOTS}
        if strategy == "normal":
            want["snake-4"].add(NEAR_REACHES)
            assert NEAR_SHORT not in settings(a["good"]["snake-4"])
        assert {r: settings(a["good"][r]) for r in ROBOTS} == want, strategy
        assert settings(a["region"]) == set(REGION[strategy]), strategy
        assert settings(a["common"]) == set(COMMON[strategy]), strategy
        assert [d["robot"] for d in a["disagree"]] == DISAGREES[strategy], strategy
    walker = ans["strategies"]["accelerated"]["disagree"][0]
    assert settings(walker["misses"]) == set(COMMON["accelerated"])
    assert walker["converged_on_common"] == [0.0, 0.0]
    # the paper's (0.1, 0.2): in normal's region; one grid step from accelerated's common settings
    normal, accel = ans["strategies"]["normal"]["paper"], ans["strategies"]["accelerated"]["paper"]
    assert normal["in_region"] and normal["steps"] == 0
    assert not accel["in_region"] and accel["against"] == "common" and accel["steps"] == 1
    assert settings(accel["nearest"]) == set(COMMON["accelerated"])
    assert ans["strategies"]["normal"]["epsilon_zero"]["good_for"] == {"walker": [0.01]}
    assert ans["acceleration"]["verdict"] == "vanishes"


def test_every_map_outlines_the_paper_setting_and_hatches_the_wide_cis(section):
    """Read back from the drawn artists: the paper's outline on the (0.1, 0.2) cell of every map,
    hatching exactly on the cells planted with wide CIs (and as summary.csv's CIs say), the
    triangles on the robot's good settings; a robot without a landscape says why its maps are
    empty.
    """
    ctx, _, found = section
    assert len(found["maps"]) == len(ROBOTS) * len(GOOD) + 1
    rows = {(c["robot"], c["strategy"], c["alpha"], c["epsilon"]): c for c in ctx.cell_rows}
    for m in found["maps"]:
        if m["robot"] == NO_LANDSCAPE:
            assert set(m["absent"]) == {"converged", "median_time", "velocity_share"}
            assert all(NO_LANDSCAPE_NOTE in why for why in m["absent"].values())
            assert all(mk["paper"] is None for mk in m["marks"].values())
            continue
        assert m["absent"] == {}
        for mk in m["marks"].values():
            assert mk["paper"] == rc((0.1, 0.2)), m["figure"]
        hatched = {k: mk["hatched"] for k, mk in m["marks"].items()}
        if (m["robot"], m["strategy"]) == ("two-wheeler", "normal"):
            assert hatched == {"converged": [rc(WIDE_CONVERGED)], "median_time": [rc(WIDE_TIME)],
                               "velocity_share": [rc(WIDE_VELOCITY)]}  # fmt: skip
        else:
            assert hatched == {"converged": [], "median_time": [], "velocity_share": []}, m
        for a in ALPHAS:
            for e in EPSILONS:
                row = rows[(m["robot"], m["strategy"], a, e)]
                wide = row["velocity_share_ci_hi"] - row["velocity_share_ci_lo"] > WIDE_SHARE
                assert (rc((a, e)) in hatched["velocity_share"]) == wide
                wide = row["converged_ci_hi"] - row["converged_ci_lo"] > WIDE_SHARE
                assert (rc((a, e)) in hatched["converged"]) == wide
        (ans,) = found["answers"]
        good = ans["strategies"][m["strategy"]]["good"][m["robot"]]
        assert m["marks"]["velocity_share"]["within_best"] == sorted(rc(s) for s in good)


def test_the_written_answers_name_the_region_the_disagreeing_robot_and_epsilon_zero(section):
    _, sec, found = section
    text = [b[1] for b in sec.blocks if b[0] == "p"]
    (ans,) = found["answers"]
    assert all(line in text for line in ans["text"])
    joined = "\n".join(ans["text"])
    assert ("**normal (realistic): a morphology-independent region of 2 of 9 settings** "
            "(ALPHA, EPSILON): (0.1, 0.2), (1, 0.2).") in joined  # fmt: skip
    assert "**accelerated (realistic): no morphology-independent region**" in joined
    (line,) = [ln for ln in ans["text"] if ln.startswith("Disagreeing (accelerated")]
    assert line.startswith("Disagreeing (accelerated, realistic): walker (its best (0.01, 0)")
    assert "misses 2 of the 2 common settings" in line and "0% of its trials converged" in line
    assert not any(ln.startswith("Disagreeing (normal") for ln in ans["text"])
    assert ("The paper's setting (0.1, 0.2) (accelerated, realistic) is 1 grid step from the "
            "common settings (nearest: (1, 0.2), (1, 0.4))") in joined  # fmt: skip
    assert "EPSILON = 0 (normal, realistic) is good enough (within its CI of the best) for " \
           "walker (ALPHA 0.01); not in the region." in joined
    assert "Acceleration (realistic): normal has a region of 2 settings, accelerated none." in text
    assert f"{NO_LANDSCAPE}: no landscape ({NO_LANDSCAPE_NOTE})" in joined


def test_too_small_a_sweep_says_what_it_lacks(section):
    """One robot with a grid, or robots sharing one setting: no region, and the text says why."""
    ctx, _, _ = section
    cells = {r: {(c["alpha"], c["epsilon"]): c for c in ctx.cell_rows
                 if c["robot"] == r and c["strategy"] == "normal"} for r in ROBOTS}  # fmt: skip
    wheel = RobotCells("two-wheeler", PHYSICS, "normal", cells["two-wheeler"])
    one = physics_answer(PHYSICS, [wheel], {})
    a = one["strategies"]["normal"]
    assert "region" not in a and a["missing"].startswith(
        "1 robot with a landscape and an ALPHA x EPSILON grid (two-wheeler), 9 settings")
    assert one["text"][0].startswith("**normal (realistic): too little for an answer**")
    assert one["text"][-1].startswith("Acceleration (realistic): the sweep has one learning")
    apart = [RobotCells(r, PHYSICS, "normal", {s: c for s, c in cells[r].items() if s == own})
             for r, own in zip(ROBOTS[:2], [(0.1, 0.2), (1.0, 0.2)], strict=True)]
    a = physics_answer(PHYSICS, apart, {})["strategies"]["normal"]
    assert "0 settings that all of them ran" in a["missing"]
    assert a["not_shared"] == [[0.1, 0.2], [1.0, 0.2]]


def test_summary_csv_has_each_cells_cis(section, tmp_path):
    ctx, _, _ = section
    path = tmp_path / "summary.csv"
    writer._write_summary_csv(path, ctx.cell_rows)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cis = [("converged_fraction", "converged_ci"), ("convergence_s_median",
           "convergence_s_median_ci"), ("velocity_share", "velocity_share_ci")]  # fmt: skip
    assert list(rows[0]) == CSV_FIELDS
    assert {f"{ci}_{end}" for _, ci in cis for end in ("lo", "hi")} <= set(rows[0])
    checked = 0
    for r in rows:
        if r["robot"] == NO_LANDSCAPE:
            assert r["velocity_share"] == r["converged_fraction"] == ""
            continue
        assert float(r["velocity_share"]) == pytest.approx(float(r["velocity_mean"]) / 0.03)
        for value, ci in cis:
            if r[value] in ("", "nan") or not math.isfinite(float(r[value])):
                continue
            lo, hi = float(r[f"{ci}_lo"]), float(r[f"{ci}_hi"])
            assert lo <= float(r[value]) + 1e-12 and float(r[value]) <= hi + 1e-12, (r, value)
            checked += 1
    assert checked > 100


@pytest.mark.parametrize(
    "normal,accelerated,verdict,shift",
    [
        ([], [], "neither", None),
        ([(0, 0)], [(0, 0)], "same", [0.0, 0.0]),
        ([(0, 0)], [(0, 0), (1, 0)], "widens", [0.5, 0.0]),
        ([(0, 0), (0, 1)], [(0, 1)], "narrows", [0.0, 0.5]),
        ([(0, 0)], [(1, 1)], "moves", [1.0, 1.0]),
        ([], [(1, 1)], "appears", None),
    ],
)
def test_acceleration_widening_narrowing_and_moving_the_region(normal, accelerated, verdict,
                                                               shift):  # fmt: skip
    c = compare_regions(normal, accelerated, [0, 1], [0, 1])
    assert c["verdict"] == verdict and c["centre_shift_steps"] == shift
    assert c["shared"] == len(set(normal) & set(accelerated))
