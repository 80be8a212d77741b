"""Faults and the reward path in MJX trials of the two-wheeler: an empty schedule is the paper's
trial bit for bit, a held wheel holds, a lost reward leaves Q alone, a late reward starts a
module's period late.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_atron.batch.runner import BatchRunner
from mjx_atron.core import fault_schedule, faults
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.reward_path import reward_path
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot

GREEDY_RIGHT = dict(q_init=(0.0, 0.1, 0.0))  # epsilon 0: every module RightRotate, in any lane


@pytest.mark.slow
def test_held_lost_and_late_modules_in_one_program(run_program):
    # conftest's RUN programs (two-wheeler, 1 s periods, chunks of 3, 8 lanes): the paper's trial
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, "realistic"), TrialConfig(period_s=1.0))
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(8))
    runner = BatchRunner(trial, 3, 8)
    keys = runner.put(keys, 0)  # (as conftest put them: the programs compiled for them)
    plain = runner.put(stack_params([strategy_params("accelerated", 0.1, 0.2, 3)] * 8), 0)
    init, chunk, _ = runner.programs(keys, plain)
    state0 = init(keys, plain)
    settled = jax.tree.map(jnp.copy, state0.data)  # (the chunk program takes state0's buffers)
    _, paper = chunk(state0, plain)

    names, dt = morph.names, trial.dt
    on_time = reward_path(morph, "axle", 0.0, 0.0, dt)
    lanes = [([], on_time, {})] * 3 + [
        ([], reward_path(morph, "axle", 0.0, 0.01, dt), {}),  # 3: the tracker's error, 1 cm
        (["wheel1:held:0:0.8"], on_time, GREEDY_RIGHT),  # 4
        ([], on_time, GREEDY_RIGHT),  # 5: the control of 4, 6 and 7
        # 6: wheel1 misses the rewards of 1, 2 and 3 s, wheel2 is limp throughout
        (["wheel1:reward-lost:0:3.5", "wheel2:limp:0:3"], on_time, GREEDY_RIGHT),
        ([], reward_path(morph, "axle", 0.1, 0.0, dt), GREEDY_RIGHT),  # 7: 0.1 s a hop
    ]
    params = stack_params([
        strategy_params("normal" if q else "accelerated", 0.1, 0.0 if q else 0.2, 3,
                        faults=fault_schedule.schedule(faults.check_faults(f, names), names, dt, 2),
                        path=path, **q)
        for f, path, q in lanes
    ])  # fmt: skip
    state = jax.jit(jax.vmap(trial.start))(settled, keys, params)
    step = jax.jit(jax.vmap(lambda s, p: trial.step(s, p, trace_every=10)))
    records, traces = [], []
    for _ in range(3):
        state, record, trace = step(state, params)
        records.append(jax.device_get(record))
        traces.append(np.asarray(trace))
    # lanes 0-2: no fault, no delay: the paper's trial, bit for bit
    for field in ("reward", "action", "q", "com"):
        got = np.stack([getattr(r, field) for r in records], axis=1)[:3]
        np.testing.assert_array_equal(got, np.asarray(getattr(paper, field))[:3], err_msg=field)
    # lane 3: the same physics as the paper's trial in period 0; its Q of the initial phase is
    # the reward the tracker misread, where the paper's is the reward itself
    r0, a0 = records[0].reward, records[0].action
    assert r0[3] == paper.reward[3, 0]
    taken = np.take_along_axis(records[0].q, a0[..., None], axis=-1)[..., 0]  # (lanes, modules)
    np.testing.assert_array_equal(taken[:3], np.repeat(r0[:3, None], 3, axis=1))
    assert 0 < abs(taken[3, 0] - r0[3]) < 0.05 and (taken[3] == taken[3, 0]).all()

    wheel1, axle = (trial.robot.joint_qpos[morph.index(n)] for n in ("wheel1", "axle"))
    q0 = traces[0][:, :, wheel1]  # (lanes, samples every 50 ms) of period 0
    assert np.abs(q0[4, :16]).max() < 0.01  # held at home through [0, 0.8) s
    assert np.abs(q0[5, :16]).max() > 0.2  # while the same wheel unheld turns
    # lost rewards: wheel1's Q never moves from its initial value; the axle's does
    q = np.stack([r.q for r in records], axis=1)  # (lanes, periods, modules, 3)
    np.testing.assert_array_equal(q[6, :, 1], np.tile([0.0, 0.1, 0.0], (3, 1)).astype(np.float32))
    assert (q[6, :, 0] != np.float32([0.0, 0.1, 0.0])).any()
    # limp: wheel2's servo gives no force (at the last step, 2.995 s); unbroken it does
    force = np.asarray(state.data.actuator_force)
    assert force[6, 2] == 0 and force[5, 2] != 0
    # 0.1 s a hop from the axle: the axle turns from the start, the wheels (1 hop) hold home
    # for their first 20 steps (samples after steps 10 and 20) and then turn
    late = traces[0][7]
    assert np.abs(late[:2, wheel1]).max() < 0.005 and abs(late[3, wheel1]) > 0.02
    assert abs(late[0, axle]) > 0.02 and abs(q0[5, 0]) > 0.02
