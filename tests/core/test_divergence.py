"""A trial whose physics blows up is frozen and marked; the other trials of its batch go on."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_atron.batch.runner import BatchRunner
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot


@pytest.mark.slow
def test_one_diverging_trial_is_frozen_and_the_others_are_untouched(ussr2008_run_program):
    # the runner's own programs, those of the ussr2008 groups of tests/test_reliability.py's
    # sweep (robot, preset, period, chunk of 3 periods, 8 lanes): often cached
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, "ussr2008"), TrialConfig(period_s=1.0))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, 3)] * 8)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(8))
    runner = BatchRunner(trial, 3, 8)
    keys, params = runner.put(keys, 0), runner.put(params, 0)  # committed, as the runner's are
    init, chunk, _ = runner.programs(keys, params)
    state, clean = init(keys, params), init(keys, params)  # two buffers: chunk donates its state
    # Trial 1 is kicked to an absurd speed before its fourth period: its physics explodes.
    records, records_clean = [], []
    for c in range(2):
        if c == 1:
            qvel = state.data.qvel.at[1].set(jnp.full(state.data.qvel.shape[1], 1e7))
            state = state.replace(data=state.data.replace(qvel=qvel))
        state, rec = chunk(state, params)
        clean, rec_clean = chunk(clean, params)
        records.append(jax.device_get(rec))
        records_clean.append(jax.device_get(rec_clean))
    diverged = np.concatenate([r.diverged for r in records], 1)
    reward = np.concatenate([r.reward for r in records], 1)
    reward_clean = np.concatenate([r.reward for r in records_clean], 1)
    np.testing.assert_array_equal(diverged[1], [False] * 3 + [True] * 3)
    assert int(state.diverged_at[1]) == 3
    assert np.isnan(reward[1, 3:]).all() and np.isfinite(reward[1, :3]).all()
    # frozen where it was: the state before the bad period, finite
    assert np.isfinite(np.asarray(state.data.qpos[1])).all()
    # the other trials are bit-for-bit those of a batch without the kick
    others = np.arange(8) != 1
    assert not diverged[others].any() and (np.asarray(state.diverged_at)[others] == -1).all()
    np.testing.assert_array_equal(reward[others], reward_clean[others])
    assert np.isfinite(reward[others]).all()
