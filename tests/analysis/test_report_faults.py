"""The fault section on a synthetic group with a planted drop and planted recovery times."""

from types import SimpleNamespace

import numpy as np
import pytest

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.fault_recovery import fault_rows, fault_window
from mjx_atron.analysis.report.groups import Group
from mjx_atron.analysis.report.sections.faults import TITLE, faults_section
from mjx_atron.sim.morphology import get_robot

P = 7.0
N = 300
HELD = ("wheel1:held:700:700",)  # periods 100..199
LOST = ("axle:reward-lost:700:700",)  # planted with no effect at all
DELAYS = [0, 5, 10, 20, 30, 40, 50, None]  # periods after the window to recover; None: never


def _trials_and_reward():
    rng = np.random.default_rng(3)
    trials, reward = [], []

    def add(i, faults, v):
        t = {"index": i, "strategy": "normal", "alpha": 0.1, "epsilon": 0.2, "q_init": None}
        trials.append(t | ({"faults": faults} if faults else {}))
        reward.append(v * P)

    for i, d in enumerate(DELAYS):
        free = 0.03 + rng.normal(0, 0.0003, N)
        held = free.copy()
        held[100 : 200 + (N if d is None else d)] -= 0.02
        add(i, (), free)
        add(i, HELD, held)
        add(i, LOST, free.copy())
    return trials, np.array(reward)


def _group(trials, reward):
    run = SimpleNamespace(reward=reward, trials=trials)
    return Group(name="two-wheeler__realistic", run=run, robot="two-wheeler", physics="realistic",
                 morph=get_robot("two-wheeler"), n_periods=N, period_s=P, window=(50, 60))


def test_the_window_is_the_periods_the_faults_cover():
    assert (fault_window(HELD, P).p0, fault_window(HELD, P).p1) == (100, 200)
    w = fault_window(("x1:reset:701",), P)
    assert (w.p0, w.p1) == (101, 101)  # an instant: no during phase
    w = fault_window(("x1:held:14:7", "x2:limp:20:30"), P)
    assert (w.p0, w.p1) == (2, 8)


def test_the_section_finds_the_planted_drop_and_recovery_times(tmp_path):
    trials, reward = _trials_and_reward()
    rows = {r["faults"]: r for r in fault_rows(reward, trials, P)}
    held, lost = rows[HELD[0]], rows[LOST[0]]
    assert held["pairs"] == lost["pairs"] == len(DELAYS)
    assert held["before"]["difference"]["mean"] == pytest.approx(0.0, abs=1e-12)
    assert held["during"]["difference"]["mean"] == pytest.approx(-0.02, abs=1e-9)
    planted_after = np.mean([-0.02 * min(60 if d is None else d, 60) / 60 for d in DELAYS])
    assert held["after"]["difference"]["mean"] == pytest.approx(planted_after, abs=1e-9)
    assert held["after"]["difference"]["ci_hi"] < 0
    rec = held["recovery"]["fault"]
    assert (rec["recovered"], rec["n"]) == (7, 8)
    assert rec["median_s"] == pytest.approx(np.median([d * P for d in DELAYS if d is not None]))
    assert held["recovery"]["paired"]["median_s"] == 0.0  # an undisturbed trial: at once
    assert lost["after"]["difference"]["mean"] == 0.0
    assert lost["recovery"]["fault"]["recovered"] == 8

    ctx = ReportContext(None, [_group(trials, reward)], [], [], 300 * P / 60, {}, [], tmp_path)
    doc = faults_section(ctx)
    assert doc.blocks[0] == ("h2", TITLE)
    assert (tmp_path / doc.figures[0]).is_file()
    verdicts = {r["faults"]: r["verdict"] for r in doc.summary["faults"]["rows"]}
    assert verdicts[HELD[0]].startswith("not adapted") and verdicts[LOST[0]].startswith("adapted")
    assert "1 of 2 fault cells adapted" in doc.blocks[-1][1]


def test_no_faults_no_section(tmp_path):
    trials, reward = _trials_and_reward()
    keep = [i for i, t in enumerate(trials) if not t.get("faults")]
    g = _group([trials[i] for i in keep], reward[keep])
    doc = faults_section(ReportContext(None, [g], [], [], 35.0, {}, [], tmp_path))
    assert doc.blocks == [] and doc.summary == {}
