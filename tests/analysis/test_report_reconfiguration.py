"""The self-reconfiguration section on synthetic groups with planted adaptation times."""

from types import SimpleNamespace

import numpy as np
import pytest

from mjx_atron.analysis.report.adaptation import adaptation_rows
from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.groups import Group
from mjx_atron.analysis.report.sections.reconfiguration import TITLE, reconfiguration_section
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study.progress import window_periods

P = 7.0
N = 300  # 35 minutes: the final window is minutes 25-35 (periods 215..299)
RAMP = [20, 40, 60, 80, 100, 120]  # the scratch trials reach 0.03 m/s after this many periods
CARRIED = [0, 5, 10, 15, 20, None]  # the carried ones after this many (None: never)


def _trial(i, **extra):
    return {"index": i, "strategy": "accelerated", "alpha": 0.1, "epsilon": 0.2,
            "q_init": None} | extra  # fmt: skip


def _ramp(reach):
    v = np.full(N, 0.03)
    if reach is None:
        return np.full(N, 0.01)
    v[:reach] = 0.01
    return v


def _groups():
    scratch = [_trial(i) for i in range(len(RAMP))]
    carried = [_trial(i, carry_from="walker@1750") for i in range(len(CARRIED))]
    s_reward = np.array([_ramp(r) * P for r in RAMP])
    c_reward = np.array([_ramp(r) * P for r in CARRIED])
    morph = get_robot("two-wheeler")

    def group(name, trials, reward):
        return Group(name=name, run=SimpleNamespace(reward=reward, trials=trials),
                     robot="two-wheeler", physics="realistic", morph=morph, n_periods=N,
                     period_s=P, window=(25, 35))  # fmt: skip

    return (group("two-wheeler__realistic__carried", carried, c_reward),
            group("two-wheeler__realistic", scratch, s_reward))


def test_adaptation_times_and_the_early_difference_are_the_planted_ones(tmp_path):
    carried, scratch = _groups()
    (row,) = adaptation_rows(carried, scratch, window_periods(N, P))
    assert row["pairs"] == 6 and row["level"] == pytest.approx(0.03)
    a, s = row["adaptation"]["carried"], row["adaptation"]["scratch"]
    assert (a["reached"], a["n"], s["reached"]) == (5, 6, 6)
    assert a["median_s"] == pytest.approx(np.median([d * P for d in CARRIED if d is not None]))
    assert s["median_s"] == pytest.approx(np.median(RAMP) * P)
    # early: the first 60 periods, carried minus scratch per pair
    early = [(_ramp(c)[:60] - _ramp(r)[:60]).mean() for c, r in zip(CARRIED, RAMP, strict=True)]
    assert row["early"]["difference"]["mean"] == pytest.approx(np.mean(early))
    assert "convergence" not in row  # (no landscape)

    ctx = ReportContext(None, [carried, scratch], [], [], N * P / 60, {}, [], tmp_path)
    doc = reconfiguration_section(ctx)
    assert doc.blocks[0] == ("h2", TITLE)
    assert (tmp_path / doc.figures[0]).is_file()
    (out,) = doc.summary["reconfiguration"]["rows"]
    assert out["verdict"].startswith("kept learning")
    assert "1 of 1 carried cells were not behind" in doc.blocks[-1][1]


def test_carried_learners_that_start_behind_are_said_to_be_behind(tmp_path):
    carried, scratch = _groups()
    carried.run.reward = np.full((len(CARRIED), N), 0.005 * P)
    ctx = ReportContext(None, [carried, scratch], [], [], N * P / 60, {}, [], tmp_path)
    (out,) = reconfiguration_section(ctx).summary["reconfiguration"]["rows"]
    assert out["verdict"].startswith("behind")
    assert out["adaptation"]["carried"]["reached"] == 0


def test_no_carried_group_no_section(tmp_path):
    _, scratch = _groups()
    ctx = ReportContext(None, [scratch], [], [], N * P / 60, {}, [], tmp_path)
    assert reconfiguration_section(ctx).blocks == []
