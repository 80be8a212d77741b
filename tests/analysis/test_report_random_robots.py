"""The many-robots section on synthetic groups of random robots with planted learners."""

from types import SimpleNamespace

import numpy as np
import pytest
from report_sweep import PERIOD_S, make_sweep

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.groups import Group
from mjx_atron.analysis.report.robot_sample import dependence, robot_rows, shape_features
from mjx_atron.analysis.report.sections.random_robots import (
    TITLE,
    random_robots_section,
    render_gallery,
)
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.random_morphology import grow
from mjx_atron.study.results import load_run

P = 7.0
N = 90  # 10.5 minutes: the final window is minutes 5.25-10.5


def test_shape_features_of_the_quadrupedal():
    f = shape_features(get_robot("quadrupedal").with_disabled(["y1", "y2", "y3", "y4"]), 0)
    # the ring x1-x2-x4-x3 with a leg below each: four modules joined to three, four leg ends
    assert f == {"modules": 8, "active_share": 0.5, "branching": 4, "limbs": 4,
                 "vertical_share": 0.5, "floor_modules": 4, "self_collision_pairs": 0}  # fmt: skip


def _robots(n):
    rng = np.random.default_rng(5)
    out = []
    while len(out) < n:
        m = grow(rng, int(rng.integers(4, 9)), 0.0)
        if m is not None and m.n_modules not in [x.n_modules for x in out][-2:]:
            out.append(m)
    return out


def _group(i, morph, learns: bool):
    rng = np.random.default_rng(i)
    trials, reward = [], []
    for k in range(10):
        for strategy in ("random", "accelerated"):
            level = 0.03 if strategy == "accelerated" and learns else 0.01
            trials.append({"index": k, "strategy": strategy, "alpha": 0.1, "epsilon": 0.2})
            reward.append((level + rng.normal(0, 0.001, N)) * P)
    run = SimpleNamespace(reward=np.array(reward), trials=trials)
    name = f"r{i}"
    return Group(name=f"{name}__realistic", run=run, robot=name, physics="realistic",
                 morph=morph, n_periods=N, period_s=P, window=(5.25, 10.5))


def test_the_section_counts_the_planted_learners_after_correction(tmp_path):
    robots = _robots(12)
    # the planted learners: the robots of 6 modules or more
    learns = [m.n_modules >= 6 for m in robots]
    groups = [_group(i, m, ok) for i, (m, ok) in enumerate(zip(robots, learns, strict=True))]
    rows = robot_rows(groups, (5.25, 10.5), lambda g: 0)
    assert len(rows) == 12 and {r["strategy"] for r in rows} == {"accelerated"}
    for r, ok in zip(rows, learns, strict=True):
        assert r["significant"] == ok
        assert r["ratio"] == pytest.approx(3.0 if ok else 1.0, rel=0.05)
    dep = dependence(rows)
    assert dep["modules"]["rho"] > 0.7 and dep["modules"]["p"] < 0.01

    ctx = ReportContext(None, groups, [], [], N * P / 60, {}, [], tmp_path)
    doc = random_robots_section(ctx)
    assert doc.blocks[0] == ("h2", TITLE)
    assert (tmp_path / doc.figures[0]).is_file()
    s = doc.summary["robots"]["strategies"]["accelerated"]
    assert s["significant"] == sum(learns) and s["robots"] == 12
    expected = "holds for most" if sum(learns) >= 6 else "does not hold"
    assert s["verdict"].startswith(expected)


def test_fewer_than_ten_robots_no_section(tmp_path):
    groups = [_group(i, m, True) for i, m in enumerate(_robots(4))]
    ctx = ReportContext(None, groups, [], [], N * P / 60, {}, [], tmp_path)
    assert random_robots_section(ctx).blocks == []


@pytest.mark.slow
def test_the_gallery_renders_a_trials_gif_from_its_run_folder(tmp_path):
    # a run folder of report_sweep's synthetic sweep: its recorded actions replayed in C MuJoCo
    sweep_dir, _ = make_sweep(tmp_path)
    run = load_run(sweep_dir, robot="two-wheeler", physics="realistic")
    g = SimpleNamespace(run=run)
    render_gallery(g, 1, tmp_path / "t.gif", minutes=PERIOD_S / 60)  # one period
    data = (tmp_path / "t.gif").read_bytes()
    assert data[:6] == b"GIF89a" and data.count(b"\x21\xf9\x04") > 10  # frames (their headers)
