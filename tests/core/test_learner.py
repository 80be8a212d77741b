"""The batched JAX learner against the plain NumPy Algorithm 1, on the same rewards and draws."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_atron.core import learner
from mjx_atron.core.learner import strategy_params
from mjx_atron.core.reference import ReferenceModule, greedy_replay_mismatches, run_reference

N_MODULES = 4
N_PERIODS = 160

select = jax.jit(learner.select)
update = jax.jit(learner.update)


def reward_table(seed):
    """A fixed random velocity landscape over joint controllers, plus period noise."""
    rng = np.random.default_rng(seed)
    table = rng.uniform(0.0, 0.3, (3,) * N_MODULES)
    noise = rng.normal(0.0, 0.01, N_PERIODS)
    return lambda t, act: table[tuple(int(a) for a in act)] + noise[t]


def numpy_draws(seed):
    rng = np.random.default_rng(seed + 1000)
    return (
        rng.uniform(size=(N_PERIODS, N_MODULES)).astype(np.float32),
        rng.integers(0, 3, (N_PERIODS, N_MODULES)).astype(np.int32),
        rng.uniform(size=(N_PERIODS, N_MODULES, 3)).astype(np.float32),
    )


CASES = list(
    itertools.product(
        ["normal", "accelerated", "random"], [0.1, 1.0], [0.0, 0.2], [None, (0.1, 0.0, 0.0)]
    )
)


def match_reference(seed, strategy, alpha, epsilon, q_init, initial_phase="forced",
                    reward_scale=1.0):  # fmt: skip
    """The JAX learner's actions and Q against the NumPy reference's, period by period."""
    active = np.array([True, True, False, True])
    params = strategy_params(strategy, alpha, epsilon, N_MODULES, active, q_init,
                             initial_phase=initial_phase, reward_scale=reward_scale)  # fmt: skip
    state = learner.init(jax.random.key(seed), params)
    order = np.asarray(state.init_order)
    reward = reward_table(seed)
    draws = numpy_draws(seed)

    modules = [
        ReferenceModule(
            alpha,
            float(params.epsilon),
            bool(params.accelerate),
            order[i],
            None if q_init is None else q_init,
            active[i],
            initial_phase,
            reward_scale,
        )
        for i in range(N_MODULES)
    ]
    ref_actions, ref_q, ref_rewards = run_reference(reward, N_PERIODS, modules, draws)

    jax_actions, jax_q = [], []
    for t in range(N_PERIODS):
        d = learner.Draws(
            explore=jnp.asarray(draws[0][t]),
            random_action=jnp.asarray(draws[1][t]),
            tie=jnp.asarray(draws[2][t]),
        )
        act = np.asarray(select(state, params, d))
        r = np.float32(reward(t, act))
        state = update(state, params, jnp.asarray(act), r)
        jax_actions.append(act)
        jax_q.append(np.asarray(state.q))

    np.testing.assert_array_equal(np.asarray(jax_actions), ref_actions)
    np.testing.assert_allclose(np.asarray(jax_q), ref_q, rtol=2e-5, atol=1e-6)
    return ref_actions, ref_q


@pytest.mark.parametrize("strategy,alpha,epsilon,q_init", CASES)
def test_jax_learner_matches_numpy_reference(strategy, alpha, epsilon, q_init):
    seed = CASES.index((strategy, alpha, epsilon, q_init))
    match_reference(seed, strategy, alpha, epsilon, q_init)


UNTRIED_CASES = [("normal", 0.2, None), ("accelerated", 0.2, None), ("accelerated", 0.0, None),
                 ("accelerated", 0.2, (0.1, 0.0, 0.0))]  # fmt: skip


@pytest.mark.parametrize("strategy,epsilon,q_init", UNTRIED_CASES)
def test_untried_initial_phase_and_m_per_s_rewards_match_numpy_reference(strategy, epsilon,
                                                                         q_init):  # fmt: skip
    seed = 100 + UNTRIED_CASES.index((strategy, epsilon, q_init))
    actions, q = match_reference(seed, strategy, 0.1, epsilon, q_init, "untried", 1 / 7.0)
    if q_init is None:
        # every active module met each action once before any repeat unless it explored, and
        # rewards are learnt in m/s: the landscape's 0-0.3 m a period becomes 0-0.043
        assert np.isfinite(q[-1]).all() and q[-1].max() < 0.3 / 7 + 0.01
        assert np.isinf(q[0]).sum() == 2 * 3  # after one period: two untried actions a module


def test_initial_phase_tries_every_action_once_in_random_order():
    params = strategy_params("normal", 0.1, 0.2, 64)
    state = learner.init(jax.random.key(3), params)
    order = np.asarray(state.init_order)
    assert all(sorted(row) == [0, 1, 2] for row in order)
    assert len({tuple(row) for row in order}) == 6  # all six orders occur among 64 modules
    acts = []
    for t in range(3):
        a = select(state, params, learner.draw(jax.random.key(t), 64))
        state = update(state, params, a, jnp.float32(t + 1.0))
        acts.append(np.asarray(a))
    np.testing.assert_array_equal(np.stack(acts, 1), order)
    np.testing.assert_allclose(np.take_along_axis(np.asarray(state.q), order, 1), [[1, 2, 3]] * 64)


def test_exploration_rate_is_epsilon():
    params = strategy_params("normal", 0.1, 0.3, 20_000, q_init=(1.0, 0.0, 0.0))
    state = learner.init(jax.random.key(0), params)
    a = np.asarray(select(state, params, learner.draw(jax.random.key(1), 20_000)))
    # greedy is HomeStop; a random pick is HomeStop a third of the time
    assert abs((a != 0).mean() - 0.3 * 2 / 3) < 0.015


def test_acceleration_repeats_an_action_that_beat_every_estimate():
    params = strategy_params("accelerated", 0.1, 0.0, 1, q_init=(0.5, 0.2, 0.1))
    state = learner.init(jax.random.key(0), params)
    state = state.replace(action=jnp.array([2], jnp.int32), reward=jnp.float32(0.9))
    a = select(state, params, learner.draw(jax.random.key(1), 1))
    assert int(a[0]) == 2  # reward 0.9 > max Q 0.5: repeat LeftRotate
    params = strategy_params("normal", 0.1, 0.0, 1, q_init=(0.5, 0.2, 0.1))
    assert int(select(state, params, learner.draw(jax.random.key(1), 1))[0]) == 0


def test_greedy_replay_accepts_algorithm_1_and_rejects_other_actions():
    rng = np.random.default_rng(5)
    reward = reward_table(5)
    modules = [ReferenceModule(0.1, 0.0, True, rng.permutation(3)) for _ in range(N_MODULES)]
    no_explore = (
        np.ones((N_PERIODS, N_MODULES)),
        np.zeros((N_PERIODS, N_MODULES), int),
        rng.uniform(size=(N_PERIODS, N_MODULES, 3)),
    )
    actions, _, rewards = run_reference(reward, N_PERIODS, modules, no_explore)
    assert greedy_replay_mismatches(rewards, actions, 0.1, True) == []
    tampered = actions.copy()
    tampered[50, 1] = (tampered[50, 1] + 1) % 3
    bad = greedy_replay_mismatches(rewards, tampered, 0.1, True)
    assert bad and bad[0][:2] == (50, 1)
