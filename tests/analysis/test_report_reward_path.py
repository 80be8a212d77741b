"""The reward-path section on a synthetic group with planted levels and a planted landscape."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.groups import Group
from mjx_atron.analysis.report.reward_levels import reward_path_rows
from mjx_atron.analysis.report.sections.reward_path import TITLE, reward_path_section
from mjx_atron.sim.morphology import get_robot

P = 7.0
# noise sd (m a period) -> (window velocity, trials converged of 10, convergence time s)
PLANTED = {0.0: (0.03, 10, 100.0), 0.01: (0.025, 8, 200.0), 0.05: (0.015, 2, 400.0)}


def _group(delay_cell: bool = True):
    recs, specs = [], []
    levels = [(0.0, n) for n in PLANTED] + ([(0.1, 0.0)] if delay_cell else [])
    for delay, noise in levels:
        v, k, time_s = PLANTED[noise]
        for i in range(10):
            done = i < k
            recs.append({"strategy": "normal", "alpha": 0.1, "epsilon": 0.2, "q_init": None,
                         "index": i, "velocity": v + 0.001 * (i % 3), "converged": done,
                         "convergence_time_s": time_s + i if done else math.nan})  # fmt: skip
            spec = {"index": i, "strategy": "normal"}
            if delay or noise:
                spec |= {"reward_delay": delay, "reward_noise": noise}
            specs.append(spec)
    land = SimpleNamespace(mean_velocity=np.array([0.03, 0.03, 0.02, 0.01]),
                           optimal=np.array([True, True, False, False]), best=("SLR", 0.03))
    g = Group(name="two-wheeler__realistic", run=SimpleNamespace(trials=specs), robot="two-wheeler",
              physics="realistic", morph=get_robot("two-wheeler"), n_periods=514, period_s=P,
              window=(50, 60), land=land)  # fmt: skip
    g.trials = recs
    return g


def test_levels_against_the_baseline_and_the_noise_the_gaits_blur_at(tmp_path):
    rows = {(r["delay_s"], r["noise_m"]): r for r in reward_path_rows(_group())}
    assert set(rows) == {(0.0, 0.0), (0.0, 0.01), (0.0, 0.05), (0.1, 0.0)}
    assert rows[(0.0, 0.01)]["difference"] == pytest.approx(-0.005)
    assert rows[(0.0, 0.05)]["difference"] == pytest.approx(-0.015)
    assert rows[(0.1, 0.0)]["difference"] == pytest.approx(0.0)
    assert (rows[(0.0, 0.05)]["converged"], rows[(0.0, 0.05)]["learners"]) == (2, 10)
    assert rows[(0.0, 0.01)]["median_time_s"] == pytest.approx(203.5)  # 200..207
    # by hand: gap 0.01 m/s x 7 s = 0.07 m; sqrt(2 x 0.1 / 1.9) = 0.32444; 0.07 / (2 x 0.32444)
    assert rows[(0.0, 0.0)]["gap_m"] == pytest.approx(0.07)
    assert rows[(0.0, 0.0)]["noise_limit_m"] == pytest.approx(0.10788, rel=1e-4)
    # 8/10 converged still overlaps 10/10 (Wilson), 2/10 does not: lost from 0.05
    assert all(r["noise_lost_m"] == 0.05 for r in rows.values())
    ctx = ReportContext(None, [_group()], [], [], 60.0, {}, [], tmp_path)
    doc = reward_path_section(ctx)
    assert doc.blocks[0] == ("h2", TITLE)
    assert "2 of 3 delay or noise cells" in doc.blocks[-1][1]  # 0.01, 0.05 slower; delay: same time
    assert len(doc.summary["reward_path"]["rows"]) == 4


def test_no_reward_path_no_section(tmp_path):
    g = _group(delay_cell=False)
    keep = [i for i, t in enumerate(g.run.trials) if "reward_noise" not in t]
    g.trials = [g.trials[i] for i in keep]
    g.run = SimpleNamespace(trials=[g.run.trials[i] for i in keep])
    doc = reward_path_section(ReportContext(None, [g], [], [], 60.0, {}, [], tmp_path))
    assert doc.blocks == [] and doc.summary == {}
