"""A trial whose physics blows up is frozen and marked; the other trials of its batch go on."""

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.model import build_robot
from mjx_atron.morphology import get_robot
from mjx_atron.runner import stack_params, trial_key
from mjx_atron.trial import Trial, TrialConfig, strategy_params


def test_one_diverging_trial_is_frozen_and_the_others_are_untouched():
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, "ussr2008"), TrialConfig(period_s=1.0, settle_s=0.2))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, 3)] * 3)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(3))
    init = jax.jit(jax.vmap(trial.init))
    step = jax.jit(jax.vmap(trial.step))
    state = init(keys, params)
    clean = state
    # Trial 1 is kicked to an absurd speed before its second period: its physics explodes.
    records, records_clean = [], []
    for t in range(4):
        if t == 1:
            qvel = state.data.qvel.at[1].set(jnp.full(state.data.qvel.shape[1], 1e7))
            state = state.replace(data=state.data.replace(qvel=qvel))
        state, rec = step(state, params)
        clean, rec_clean = step(clean, params)
        records.append(rec)
        records_clean.append(rec_clean)
    diverged = np.stack([np.asarray(r.diverged) for r in records], 1)
    reward = np.stack([np.asarray(r.reward) for r in records], 1)
    reward_clean = np.stack([np.asarray(r.reward) for r in records_clean], 1)
    np.testing.assert_array_equal(diverged[1], [False, True, True, True])
    assert int(state.diverged_at[1]) == 1
    assert np.isnan(reward[1, 1:]).all() and np.isfinite(reward[1, 0])
    # frozen where it was: the state before the bad period, finite
    assert np.isfinite(np.asarray(state.data.qpos[1])).all()
    # the other trials are bit-for-bit those of a batch without the kick
    assert not diverged[[0, 2]].any() and (np.asarray(state.diverged_at)[[0, 2]] == -1).all()
    np.testing.assert_array_equal(reward[[0, 2]], reward_clean[[0, 2]])
