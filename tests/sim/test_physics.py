"""The MJX model against native MuJoCo, every shipped robot settling, and what each action does."""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim import actions
from mjx_atron.sim.actions import HOME_STOP, LEFT_ROTATE, RIGHT_ROTATE
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.model import MOTOR_SPEED, build_robot
from mjx_atron.sim.morphology import get_robot, parse_morphology, robot_names
from mjx_atron.sim.native import NativeSim, native_rollout
from mjx_atron.sim.physics import put_model

ROBOTS = robot_names()


def mjx_rollout(trial: Trial, period_actions):
    """The batched engine's physics (settle, then one row of actions per period), one trial."""

    @jax.jit
    def roll(acts):
        d = mjx.forward(trial.mx, mjx.make_data(trial.mx))
        d = trial.run_physics(d, jnp.zeros(trial.n_modules, jnp.int32), trial.settle_steps)

        def period(d, a):
            base = actions.period_base(jnp, d.qpos[trial._qpos])

            def body(c, i):
                d, g = c
                d, g = trial.physics_step(d, a, i * trial.dt, base, g)
                return (d, g), d.qpos

            init = (d, jnp.zeros(trial.n_modules, bool))
            (d, _), qs = jax.lax.scan(body, init, jnp.arange(trial.period_steps))
            return d, (qs, d.subtree_com[0])

        _, (qs, com) = jax.lax.scan(period, d, acts)
        return qs.reshape(-1, qs.shape[-1]), com

    qs, com = roll(jnp.asarray(period_actions, jnp.int32))
    return np.asarray(qs), np.asarray(com)


@pytest.mark.parametrize(
    "robot,physics,horizon_s,atol",
    [("two-wheeler", "realistic", 3.5, 1e-3), ("quadrupedal", "ussr2008", 2.0, 1e-3)],
)
@pytest.mark.slow
def test_mjx_matches_native_mujoco(robot, physics, horizon_s, atol):
    model = build_robot(get_robot(robot), physics)
    config = TrialConfig(period_s=3.5, settle_s=0.3)
    rng = np.random.default_rng(0)
    acts = rng.integers(1, 3, (1, model.n_modules))  # every module rotating
    q_native, com_native = native_rollout(model, config, acts)
    q_mjx, com_mjx = mjx_rollout(Trial(model, config), acts)
    n = int(round(horizon_s / model.preset.timestep))  # contact chaos grows past a few seconds
    q_native, q_mjx = q_native[:n], q_mjx[:n]
    assert np.isfinite(q_mjx).all()
    moved = np.abs(q_native[:, model.joint_qpos]).max(axis=0)
    assert moved.min() > 1.0  # every joint really turned during the comparison
    # float32 MJX against float64 C MuJoCo, through contact switching: metre-scale positions
    # agree to a millimetre, joint angles to milliradians, orientation (quaternion) to 1e-2.
    j = model.joint_qpos
    np.testing.assert_allclose(q_mjx[:, :3], q_native[:, :3], atol=atol)
    np.testing.assert_allclose(q_mjx[:, 3:7], q_native[:, 3:7], atol=10 * atol)
    np.testing.assert_allclose(q_mjx[:, j], q_native[:, j], atol=2 * atol)
    if n == config.period_steps(model):
        np.testing.assert_allclose(com_mjx, com_native, atol=atol)
    assert np.median(np.abs(q_mjx - q_native)) < 1e-4


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("physics", ["realistic", "ussr2008"])
def test_every_robot_builds_and_settles(name, physics):
    robot = build_robot(get_robot(name), physics)
    put_model(robot.mj_model)  # the MJX model builds too
    sim = NativeSim(robot, TrialConfig(settle_s=6.0)).settle()  # snake-4 tips over: ~4.5 s
    d = sim.data
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert np.abs(d.qvel).max() < 0.01, "at rest"
    lowest = d.geom_xpos[robot.hemisphere_geoms][:, 2].min()
    assert lowest > 0.0, "every hemisphere above the floor"
    np.testing.assert_allclose(d.qpos[robot.joint_qpos], 0.0, atol=0.02)  # joints held at home


ONE_MODULE = {
    "name": "one",
    "modules": [{"name": "m", "lattice": [0, 0, 0], "axis": "+z"}],
    "connections": [],
}


def floating_module():
    """A single module in zero gravity: its motor turns it against inertia alone (unloaded)."""
    robot = build_robot(parse_morphology(ONE_MODULE))
    robot.mj_model.opt.gravity[:] = 0.0
    robot.mj_model.qpos0[2] = 1.0
    return robot


@pytest.mark.parametrize("action,turns", [(RIGHT_ROTATE, -1), (LEFT_ROTATE, 1), (HOME_STOP, 0)])
def test_rotation_makes_one_turn_per_period_unloaded(action, turns):
    robot = floating_module()
    config = TrialConfig()
    sim = NativeSim(robot, config)
    trace = []
    sim.run(np.array([action]), config.period_steps(robot), trace)
    q = np.asarray(trace)[:, robot.joint_qpos[0]]
    # relative turn of the two hemispheres
    assert q[-1] == pytest.approx(2 * math.pi * turns, abs=0.05)
    if turns:
        steps_per_s = 1 / robot.preset.timestep
        # full speed early on: a quarter turn takes about 1.5 s at one turn per 6 s
        quarter = np.argmax(np.abs(q) >= math.pi / 2) / steps_per_s
        assert quarter == pytest.approx(1.5, abs=0.15)
        # in step with the rhythm: never more than 1/8 turn (+ a little braking) ahead
        t = np.arange(1, len(q) + 1) / steps_per_s
        target = 2 * math.pi * np.minimum(t / config.period_s, 1.0)
        assert (np.abs(q) - target).max() < 2 * math.pi / 8 + 0.05


def test_home_stop_returns_home_by_the_shortest_path():
    robot = floating_module()
    sim = NativeSim(robot, TrialConfig())
    sim.data.qpos[robot.joint_qpos[0]] = 2 * math.pi + 2.5  # 2.5 rad past a home angle
    mujoco.mj_forward(sim.model, sim.data)
    trace = []
    sim.run(np.array([HOME_STOP]), 700, trace)
    q = np.asarray(trace)[:, robot.joint_qpos[0]]
    assert q[-1] == pytest.approx(2 * math.pi, abs=0.01)  # back by -2.5, not on by +3.78
    assert np.all(np.diff(q) <= 1e-6)


def test_rhythm_rules():
    cmd = lambda q, t, gave=False: actions.motor_command(  # noqa: E731
        np, np.array([LEFT_ROTATE]), np.array([q]), t, 7.0, np.array([0.0]), np.array([gave])
    )
    on_time = 2 * math.pi * 3.5 / 7
    c, g = cmd(on_time, 3.5)
    assert c[0] == pytest.approx(MOTOR_SPEED) and not g[0]
    c, g = cmd(on_time + 2 * math.pi / 8 + 0.01, 3.5)  # more than 1/8 turn ahead: wait
    assert c[0] == 0.0 and not g[0]
    c, g = cmd(on_time - 2 * math.pi / 4 - 0.01, 3.5)  # more than 1/4 turn behind: give up
    assert g[0] and c[0] < 0  # heading home by the shortest path (backwards from ~1.56 rad)
    c, g = cmd(1.0, 3.5, gave=True)  # once given up, stay given up this period
    assert g[0] and c[0] < 0
    c, g = cmd(on_time + 0.3, 3.5, gave=True)  # past half a turn, home is the next home angle
    assert g[0] and c[0] > 0
    c, g = cmd(2 * math.pi + 0.01, 6.5)  # the turn is complete: hold at the new home angle
    assert c[0] < 0 and abs(c[0]) < 0.1
