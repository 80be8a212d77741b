"""Faults as trial parameters: their text, their schedule in steps and periods, the learner's
reset and lost rewards against the NumPy Algorithm 1 and against hand-computed cases.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_atron.core import fault_schedule, learner
from mjx_atron.core.faults import Fault, FaultError, check_faults, parse_fault
from mjx_atron.core.learner import strategy_params
from mjx_atron.core.reference import ReferenceModule, run_reference

select = jax.jit(learner.select)
update = jax.jit(learner.update)
forget = jax.jit(learner.forget)
motor_faults = jax.jit(fault_schedule.motor_faults, static_argnums=2)
learner_faults = jax.jit(fault_schedule.learner_faults, static_argnums=(2, 3))


def test_fault_text_round_trips_and_bad_text_is_one_line():
    for text in ("y2:held:3500:1750", "wheel1:limp:0:7", "x1:stuck:14:7:-90", "axle:reset:21",
                 "axle:reward-lost:10.5:3.5"):  # fmt: skip
        assert parse_fault(text).text() == text
    assert parse_fault("x1:stuck:14:7:-90") == Fault("x1", "stuck", 14.0, 7.0, -90.0)
    assert parse_fault("axle:reset:21:0") == Fault("axle", "reset", 21.0)
    for bad, says in [("y2:held:3500", "MODULE:held:START:DURATION"),
                      ("y2:broken:1:2", "unknown kind"), ("y2:held:-1:2", ">= 0"),
                      ("y2:held:1:0", "DURATION must be > 0"), ("y2:stuck:1:2", "ANGLE"),
                      ("y2:stuck:1:2:up", "ANGLE must be"), ("y2:reset:1:5", "an instant"),
                      ("y2:limp:1:2:30", "MODULE:limp:START:DURATION"),
                      ("y2", "write it as")]:  # fmt: skip
        with pytest.raises(FaultError, match=says) as e:
            parse_fault(bad)
        assert "\n" not in str(e.value)
    with pytest.raises(FaultError, match="no module named 'y9'"):
        check_faults(["y9:held:1:2"], ["y1", "y2"])


def schedule(texts, names=("m0", "m1", "m2"), slots=4):
    return fault_schedule.schedule(check_faults(texts, names), names, 0.005, slots)


def test_motor_faults_hold_stick_and_go_limp_inside_their_windows_only():
    s = schedule(["m0:held:1:2", "m1:stuck:1:2:90", "m1:limp:2:1"])  # steps [200, 600), [400, 600)
    for step, hold, limp in [(199, [0, 0, 0], [0, 0, 0]), (200, [1, 1, 0], [0, 0, 0]),
                             (399, [1, 1, 0], [0, 0, 0]), (400, [1, 0, 0], [0, 1, 0]),
                             (599, [1, 0, 0], [0, 1, 0]), (600, [0, 0, 0], [0, 0, 0])]:  # fmt: skip
        h, target, lm = (np.asarray(x) for x in motor_faults(s, jnp.int32(step), 3))
        np.testing.assert_array_equal(h, np.array(hold, bool), err_msg=f"step {step}")
        np.testing.assert_array_equal(lm, np.array(limp, bool), err_msg=f"step {step}")
        if h[1]:
            assert target[1] == pytest.approx(math.pi / 2)
        if h[0]:
            assert target[0] == 0.0  # held: at home


def test_learner_faults_fall_on_each_modules_own_period_boundaries():
    # 7 s periods of 1400 steps; m2 hears every reward 0.2 s (40 steps) late
    s = schedule(["m0:reward-lost:14.1:7", "m2:reward-lost:14.1:7", "m1:reset:15"])
    delay = np.array([0, 0, 40], np.int32)
    lost, reset = np.zeros((5, 3), bool), np.zeros((5, 3), bool)
    for p in range(5):
        r, lo = learner_faults(s, jnp.asarray(p * 1400 + delay), 1400, 3)
        reset[p], lost[p] = np.asarray(r), np.asarray(lo)
    # m0's rewards arrive at 7, 14, 21, 28 s: only 21 s is in [14.1, 21.1); m2's at 7.2, 14.2,
    # 21.2 s: only 14.2 s. m1 forgets at its first period start at or after 15 s: 21 s.
    np.testing.assert_array_equal(lost, [[0, 0, 0], [0, 0, 1], [1, 0, 0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(reset, [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0]])


def run_jax(params, rewards, key=0, reset=None, lost=None, per_module=True):
    """The batched learner over given rewards (greedy draws), with resets and lost rewards."""
    n = params.active.shape[0]
    state = learner.init(jax.random.key(key), params, per_module=per_module)
    order = np.asarray(state.init_order)
    actions, qs = [], []
    for t, r in enumerate(rewards):
        if reset is not None:
            state = forget(state, params, jnp.asarray(reset[t]))
        d = learner.Draws(jnp.ones(n), jnp.zeros(n, jnp.int32), jnp.full((n, 3), 0.5))
        a = select(state, params, d)
        gone = None if lost is None else jnp.asarray(lost[t])
        state = update(state, params, a, jnp.float32(r), gone)
        actions.append(np.asarray(a))
        qs.append(np.asarray(state.q))
    return np.array(actions), np.array(qs), order


def test_lost_reward_leaves_the_module_q_unchanged_while_others_learn():
    # Hand-computed: Q starts at [0.1, 0, 0] (greedy HomeStop), ALPHA 0.5, a reward of 0.3 every
    # period; m0's rewards of periods 1 and 2 are lost. m1: 0.1 -> 0.2 -> 0.25 -> 0.275 -> 0.2875.
    params = strategy_params("normal", 0.5, 0.0, 2, q_init=(0.1, 0.0, 0.0))
    lost = np.zeros((4, 2), bool)
    lost[1:3, 0] = True
    actions, qs, _ = run_jax(params, [0.3] * 4, lost=lost)
    assert (actions == 0).all()
    np.testing.assert_allclose(qs[:, 0, 0], [0.2, 0.2, 0.2, 0.25], rtol=1e-6)
    np.testing.assert_allclose(qs[:, 1, 0], [0.2, 0.25, 0.275, 0.2875], rtol=1e-6)
    np.testing.assert_array_equal(qs[:, :, 1:], 0.0)


def test_reset_returns_q_to_its_initial_value_and_replays_the_initial_phase():
    params = strategy_params("normal", 0.5, 0.0, 2)
    reset = np.zeros((8, 2), bool)
    reset[4, 1] = True  # m1 forgets before choosing in period 4
    rewards = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    actions, qs, order = run_jax(params, rewards, key=3, reset=reset)
    np.testing.assert_array_equal(actions[:3].T, order)  # both: every action once
    np.testing.assert_array_equal(actions[4:7, 1], order[1])  # m1 again, from its period 4
    # m1's Q just after the reset's first update: 0 but the one action tried (0.5), then the
    # initial phase writes each action's first reward: 0.5, 0.6, 0.7 in m1's order
    np.testing.assert_allclose(np.sort(qs[4, 1]), [0.0, 0.0, 0.5])
    np.testing.assert_allclose(qs[6, 1][order[1]], [0.5, 0.6, 0.7], rtol=1e-6)
    # m0 never forgot: its Q after period 6 is the EMA from its initial phase, not 0.5..0.7
    assert qs[6, 0].max() > 0.5


@pytest.mark.parametrize("strategy,q_init", [("accelerated", None), ("normal", (0.1, 0.0, 0.0))])
def test_faulted_learner_matches_numpy_reference(strategy, q_init):
    n, t_max = 4, 60
    rng = np.random.default_rng(11)
    table = rng.uniform(0.0, 0.3, (3,) * n)
    reward = lambda t, act: table[tuple(int(a) for a in act)]  # noqa: E731
    draws = (rng.uniform(size=(t_max, n)).astype(np.float32),
             rng.integers(0, 3, (t_max, n)).astype(np.int32),
             rng.uniform(size=(t_max, n, 3)).astype(np.float32))  # fmt: skip
    reset, lost = np.zeros((t_max, n), bool), np.zeros((t_max, n), bool)
    reset[20, 1] = reset[1, 2] = reset[41, 3] = True
    lost[1:3, 0] = lost[10:25, 2] = lost[30:33, 1] = True  # (m0: in its initial phase)
    active = np.array([True, True, True, False])
    params = strategy_params(strategy, 0.2, 0.2, n, active, q_init)
    state = learner.init(jax.random.key(5), params, per_module=True)
    order = np.asarray(state.init_order)
    modules = [ReferenceModule(0.2, 0.2, strategy == "accelerated", order[i], q_init, active[i])
               for i in range(n)]  # fmt: skip
    ref_actions, ref_q, _ = run_reference(reward, t_max, modules, draws, reset, lost)
    acts, qs = [], []
    for t in range(t_max):
        state = forget(state, params, jnp.asarray(reset[t]))
        d = learner.Draws(*(jnp.asarray(x[t]) for x in draws))
        a = np.asarray(select(state, params, d))
        r = np.float32(reward(t, a))
        state = update(state, params, jnp.asarray(a), r, jnp.asarray(lost[t]))
        acts.append(a)
        qs.append(np.asarray(state.q))
    np.testing.assert_array_equal(np.array(acts), ref_actions)
    np.testing.assert_allclose(np.array(qs), ref_q, rtol=2e-5, atol=1e-6)


def test_per_module_clocks_without_faults_are_the_papers_learner():
    params = strategy_params("accelerated", 0.1, 0.2, 3)
    rewards = np.random.default_rng(2).uniform(0, 0.3, 30)
    one = run_jax(params, rewards, per_module=False)
    each = run_jax(params, rewards, per_module=True)
    for a, b in zip(one, each, strict=True):
        np.testing.assert_array_equal(a, b)
