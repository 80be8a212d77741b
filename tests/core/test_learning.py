"""End to end on the batched engine: learning beats random on the two-wheeler, and epsilon = 0
trials follow Algorithm 1 exactly when replayed from their recorded rewards.
"""

import jax
import numpy as np
import pytest
from scipy import stats

from mjx_atron.batch.runner import BatchRunner, plan_chunks
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.reference import greedy_replay_mismatches
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot

# 42 learning periods, as 5 minutes of the paper's 7 s periods would be, at half their physics
# (the suite's costliest test on a 2-core CPU); at 3.5 s learning still beats random 2:1, P < 0.001.
# The 2008 simulator's physics: its 10 ms steps are half the realistic preset's count, 180-187 s ->
# 111-118 s alone on the 2-core CPU (benchmarks/NOTES.md, 2026-12-18 19:29 session)
MINUTES, PERIOD_S, PHYSICS = 2.5, 3.5, "ussr2008"
# (strategy, epsilon, trials): one batch, one compiled program, parameters varying per trial
CELLS = [("accelerated", 0.2, 8), ("random", 1.0, 8), ("accelerated", 0.0, 2), ("normal", 0.0, 2)]


def run_batch():
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, PHYSICS), TrialConfig(period_s=PERIOD_S))
    specs = [(s, e) for s, e, n in CELLS for _ in range(n)]
    params = stack_params([strategy_params(s, 0.1, e, morph.n_modules) for s, e in specs])
    keys = jax.vmap(lambda i: trial_key(7, i))(np.arange(len(specs)))
    n_periods = int(MINUTES * 60 / PERIOD_S)
    n_chunks, chunk = plan_chunks(n_periods, 12)
    records = []
    BatchRunner(trial, chunk).run(keys, params, n_chunks, lambda c, r, p: records.append(r))
    reward = np.concatenate([r.reward for r in records], axis=1)[:, :n_periods]
    action = np.concatenate([r.action for r in records], axis=1)[:, :n_periods]
    return specs, reward, action


@pytest.mark.slow
def test_learning_beats_random_and_greedy_trials_replay_exactly():
    specs, reward, action = run_batch()
    assert np.isfinite(reward).all() and (reward >= 0).all()
    strategies = np.array([s for s, _ in specs])
    last = reward[:, -int(70 / PERIOD_S) :].mean(axis=1) / PERIOD_S  # m/s over the last 70 s
    learned, rand = last[strategies == "accelerated"][:8], last[strategies == "random"]
    assert learned.mean() > 1.5 * rand.mean(), (learned, rand)
    assert stats.ttest_ind(learned, rand, equal_var=False, alternative="greater").pvalue < 0.01

    for i, (strategy, epsilon) in enumerate(specs):
        bad = greedy_replay_mismatches(reward[i], action[i], 0.1, strategy == "accelerated")
        if epsilon == 0.0:
            assert bad == [], (i, bad[:3])
        elif strategy == "random":
            assert len(bad) > 5  # the replay check does catch actions Algorithm 1 would not take
