"""The growing-size section on synthetic millipede groups with planted settling and changes."""

from types import SimpleNamespace

import numpy as np
import pytest

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.groups import Group
from mjx_atron.analysis.report.scaling import action_changes, settle_period, trend
from mjx_atron.analysis.report.sections.scaling import TITLE, scaling_section
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.progress import window_periods

P = 7.0
N = 514  # 60 minutes: the final window is minutes 50-60 (86 periods)
SIZES = [1, 2, 3, 4]
SETTLE = {1: 40, 2: 80, 3: 120, 4: 160}  # planted: the accelerated trials settle later as N grows


def test_settling_is_the_last_entry_into_the_band_held_to_the_end():
    v = np.full(200, 0.03)
    v[:50] = 0.01
    # a 10-period mean holding k periods of 0.01 is 0.03 - 0.002 k: within 15% (0.0045) for
    # k <= 2, so the first window in the band starts at period 48
    assert settle_period(v, 0.03, 40) == 48
    v[120:125] = 0.0  # a late dip: a window holding 2 of its periods is 0.006 low, out of band;
    # the last such starts at 123 (it holds 123 and 124): settled at 124 where that is at most
    # n - 2W (W = 38: 124), not where it is held too briefly (W = 40: 120)
    assert settle_period(v, 0.03, 38) == 124
    assert settle_period(v, 0.03, 40) is None
    assert settle_period(np.full(200, 0.01), 0.0, 40) is None  # no level to settle at
    a = np.zeros((1, 4, 3), int)
    a[0, 2, :2] = 1  # two modules change into period 2 and back in period 3
    np.testing.assert_array_equal(action_changes(a, np.array([0, 0, 1, 1], bool)), [2.0])
    t = trend([5, 10, 15, 20], [10, 20, 30, 40])
    assert t["slope"] == pytest.approx(2.0) and t["ci"][0] == pytest.approx(2.0)


def _group(n):
    morph = get_robot(f"millipede-{n}")
    rng = np.random.default_rng(n)
    trials, reward, action = [], [], []
    for i in range(8):
        for strategy in ("random", "accelerated"):
            v = np.full(N, 0.01) + rng.normal(0, 1e-4, N)
            a = np.zeros((N, morph.n_modules), np.int8)
            if strategy == "accelerated":
                v[SETTLE[n] + i :] = 0.03 + rng.normal(0, 1e-4, N - SETTLE[n] - i)
                a[1::2, :n] = 1  # n modules change every period
            trials.append({"index": i, "strategy": strategy, "alpha": 0.1, "epsilon": 0.2})
            reward.append(v * P)
            action.append(a)
    run = SimpleNamespace(reward=np.array(reward), trials=trials, action=np.array(action))
    return Group(name=f"millipede-{n}__realistic", run=run, robot=f"millipede-{n}",
                 physics="realistic", morph=morph, n_periods=N, period_s=P, window=(50, 60))


def test_the_section_finds_the_planted_trend(tmp_path):
    groups = [_group(n) for n in SIZES]
    ctx = ReportContext(None, groups, [], [], 60.0, {}, [], tmp_path)
    doc = scaling_section(ctx)
    assert doc.blocks[0] == ("h2", TITLE)
    assert all((tmp_path / f).is_file() for f in doc.figures) and len(doc.figures) == 2
    summary = doc.summary["scaling"]["physics"]["realistic"]
    rows = {(r["robot"], r["strategy"]): r for r in summary["rows"]}
    for n in SIZES:
        acc = rows[(f"millipede-{n}", "accelerated")]
        assert acc["settled"] == 8 and acc["modules"] == 5 * n
        # trial i steps up at SETTLE + i; its first window in the band starts 2 periods earlier
        assert acc["settle_median_s"] == pytest.approx((SETTLE[n] + 3.5 - 2) * P)
        assert acc["ratio"] == pytest.approx(3.0, rel=0.01)
        assert acc["changes"] == pytest.approx(n)
    t = summary["trends"]["accelerated"]
    # 40 periods more for 5 modules more: 56 s a module
    assert t["settle_median_s"]["slope"] == pytest.approx(40 * P / 5)
    assert t["verdict"].startswith("slows as robots grow")
    assert t["changes"]["slope"] == pytest.approx(0.2)


def test_fewer_than_three_sizes_no_section(tmp_path):
    ctx = ReportContext(None, [_group(1), _group(2)], [], [], 60.0, {}, [], tmp_path)
    assert scaling_section(ctx).blocks == []
    assert window_periods(N, P).sum() == 86
