"""The robot in C MuJoCo (float64), driven by the same action rules as the batched engine:
the slow, obvious reference the MJX engines are tested against.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjx_atron.sim import actions


def native_linear_damping(robot, model, data) -> np.ndarray:
    """The 2008 damping as a generalized force: -c v at each hemisphere's centre of mass."""
    force = np.zeros(model.nv)
    jacp = np.zeros((3, model.nv))
    for g in robot.hemisphere_geoms:
        mujoco.mj_jac(model, data, jacp, None, data.geom_xpos[g], model.geom_bodyid[g])
        force -= robot.damping_coefficient * jacp.T @ (jacp @ data.qvel)
    return force


class NativeSim:
    """The robot in C MuJoCo (float64), driven by the same action rules as the batched engine."""

    def __init__(self, robot, config):
        self.robot, self.config = robot, config
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)

    def facing(self, yaw: float):
        """The robot at its spawn pose turned by yaw about the vertical, as a landscape run
        starts (before its settle).
        """
        q0 = self.model.qpos0
        self.data.qpos[:] = q0
        turn = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        mujoco.mju_mulQuat(self.data.qpos[3:7], turn, q0[3:7])
        mujoco.mj_forward(self.model, self.data)
        return self

    def run(self, action, n_steps, record=None, motor=None):
        """Execute one period's (or the settle phase's) actions for n_steps physics steps.

        record: a list to append qpos to after every step; motor: one to append each step's
        (speed command, servo control, joint speed after the step) to, (M,) each: the implicit
        integrator's servo torque over the step is kv (control - speed after). The give-up
        flags at the end are left in self.gave_up.
        """
        robot, model, data = self.robot, self.model, self.data
        qadr, dadr = robot.joint_qpos, robot.joint_dof
        dt = robot.preset.timestep
        base = actions.period_base(np, data.qpos[qadr])
        gave_up = np.zeros(robot.n_modules, bool)
        for i in range(n_steps):
            cmd, gave_up = actions.motor_command(
                np, np.asarray(action), data.qpos[qadr], i * dt, self.config.period_s, base, gave_up
            )
            data.ctrl[:] = actions.servo_ctrl(np, cmd, data.qvel[dadr], robot.preset.motor_kv)
            if robot.preset.linear_velocity_factor < 1.0:
                data.qfrc_applied[:] = native_linear_damping(robot, model, data)
            mujoco.mj_step(model, data)
            if record is not None:
                record.append(data.qpos.copy())
            if motor is not None:
                motor.append((cmd, data.ctrl.copy(), data.qvel[dadr].copy()))
        self.gave_up = gave_up
        return self

    def settle(self):
        return self.run(np.zeros(self.robot.n_modules, int), self.config.settle_steps(self.robot))


def native_rollout(robot, config, period_actions, settle=True):
    """Settle, then run one row of period_actions (P, M) per period in C MuJoCo.

    Returns qpos after every step of the periods (P * steps, nq) and the centre of mass at the end
    of each period (P, 3).
    """
    sim = NativeSim(robot, config)
    if settle:
        sim.settle()
    qpos, com = [], []
    for action in np.asarray(period_actions):
        sim.run(action, config.period_steps(robot), qpos)
        com.append(sim.data.subtree_com[0].copy())
    return np.asarray(qpos), np.asarray(com)
