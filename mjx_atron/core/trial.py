"""One learning trial as pure functions: init(key, params) -> state, step(state, params)."""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp

from mjx_atron.core import fault_schedule, learner, reward_path
from mjx_atron.core.defaults import PERIOD_S, REWARD, REWARD_MODES, SETTLE_S
from mjx_atron.core.pytree import dataclass
from mjx_atron.sim import actions
from mjx_atron.sim.engines import ENGINES
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.model import Robot
from mjx_atron.sim.physics import physics_of


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    """What fixes array shapes and the compiled program (static); a change means a new compile."""

    period_s: float = PERIOD_S
    settle_s: float = SETTLE_S
    reward: str = REWARD  # one of REWARD_MODES
    engine: str = "jax"  # one of engine.ENGINES
    contacts: int = 0  # warp: contacts a world may hold (0: from the model, engine.budget_for)
    rows: int = 0  # warp: constraint rows a world may hold (0: from the model)
    # each module its own learner clock (faults bring them too): for learners carried over from
    # another morphology, whose modules are of different ages (study/reconfiguration.py)
    module_clocks: bool = False

    def period_steps(self, robot: Robot) -> int:
        return int(round(self.period_s / robot.preset.timestep))

    def settle_steps(self, robot: Robot) -> int:
        return int(round(self.settle_s / robot.preset.timestep))


@dataclass
class Motor:
    """What each module's motor carries over a tracker period's boundary when its own periods
    start late (a reward path, reward_path.py): the action it executes and that period's clock.
    """

    action: jax.Array  # (M,) int32
    base: jax.Array  # (M,) the home angle its period started from (actions.period_base)
    gave_up: jax.Array  # (M,) bool (actions.motor_command)


@dataclass
class TrialState:
    data: mjx.Data
    learner: learner.LearnerState
    key: jax.Array  # the trial's learner stream; period t draws from fold_in(key, t)
    com: jax.Array  # (3,) centre of mass at the start of the current period
    diverged_at: jax.Array  # () int32: the period whose physics went bad, -1 while sane
    motor: Motor | None = None  # with a reward path only


NOISE_STREAM = 3  # the tracker's noise in period t: fold_in(fold_in(key, t), NOISE_STREAM)


@dataclass
class PeriodRecord:
    reward: jax.Array  # () metres moved by the centre of mass during the period
    action: jax.Array  # (M,) int32
    q: jax.Array  # (M, 3) after the update
    com: jax.Array  # (3,) centre of mass at the end of the period
    diverged: jax.Array  # () bool: the trial is frozen (reward NaN) from its divergence on
    usage: jax.Array  # (2,) int32: the period's peak (contacts of the batch, rows of a world)


# Physics counted as diverged: non-finite, or beyond these (an ATRON robot moves ~0.1 m/s).
DIVERGED_SPEED = 1e3  # rad/s or m/s, any generalized velocity
DIVERGED_DISTANCE = 1e3  # m from the origin


def freeze(diverged_at: jax.Array, sane: jax.Array, period: jax.Array):
    """(frozen, diverged_at) after a period: a trial is frozen from the period whose physics went
    bad (diverged_at, -1 while sane) on.
    """
    frozen = (diverged_at >= 0) | ~sane
    return frozen, jnp.where(diverged_at >= 0, diverged_at, jnp.where(frozen, period, -1))


class Trial:
    """The pure trial functions for one robot and config (closures over the static model)."""

    def __init__(self, robot: Robot, config: TrialConfig = TrialConfig()):
        if config.reward not in REWARD_MODES:
            raise ValueError(f"unknown reward {config.reward!r}; choose from {REWARD_MODES}")
        if config.engine not in ENGINES:
            raise ValueError(f"unknown engine {config.engine!r}; choose from {ENGINES}")
        self.robot = robot
        self.config = config
        self.engine = physics_of(robot, config)
        self.mx = self.engine.put_model(robot.mj_model)
        self.worlds = 1  # trials in the batch that a program of this trial is traced for
        self.n_modules = robot.n_modules
        self.period_steps = config.period_steps(robot)
        self.settle_steps = config.settle_steps(robot)
        self.dt = robot.preset.timestep
        self._qpos = jnp.asarray(robot.joint_qpos)
        self._dof = jnp.asarray(robot.joint_dof)
        self._damp = robot.preset.linear_velocity_factor < 1.0
        self._geoms = jnp.asarray(robot.hemisphere_geoms)
        self._mask = jnp.asarray(robot.hemisphere_dof_mask, jnp.float32)
        self._root_xyz = jnp.asarray(robot.root_xyz_qpos)
        self._root_of_geom = jnp.asarray(
            robot.mj_model.body_rootid[robot.mj_model.geom_bodyid[robot.hemisphere_geoms]]
        )

    def sized(self, worlds: int) -> Trial:
        """The trial for programs that batch `worlds` trials (warp's contact pool is the
        batch's); itself where the engine does not depend on it.
        """
        if self.engine.budget is None or worlds == self.worlds:
            return self
        other = copy.copy(self)
        other.worlds = worlds
        return other

    def fingerprint(self) -> str:
        """Everything the trial's programs are traced from besides the code (programs.py)."""
        sized = () if self.engine.budget is None else (self.worlds,)
        return repr((type(self).__name__, self.robot, self.config, *sized))

    # -- physics -----------------------------------------------------------------------------

    def linear_damping(self, d: mjx.Data) -> jax.Array:
        """Generalized force of the 2008 damping: -c v at every hemisphere's centre of mass."""
        points = d.geom_xpos[self._geoms]  # (H, 3)
        offset = points - d.subtree_com[self._root_of_geom]
        cdof = d.cdof  # (nv, 6): [angular; linear] at the subtree centre of mass
        jacp = cdof[None, :, 3:] + jnp.cross(cdof[None, :, :3], offset[:, None, :])  # (H, nv, 3)
        jacp = jacp * self._mask[..., None]
        vel = jnp.einsum("hvk,v->hk", jacp, d.qvel)
        return -self.robot.damping_coefficient * jnp.einsum("hvk,hk->v", jacp, vel)

    def physics_step(self, d: mjx.Data, action, elapsed, base, gave_up, broken=None):
        """One physics step of the motors' rules; broken: the motor faults now in force,
        (hold, target, limp) of fault_schedule.motor_faults, or None.
        """
        q = d.qpos[self._qpos]
        cmd, gave_up = actions.motor_command(
            jnp, action, q, elapsed, self.config.period_s, base, gave_up
        )
        mx = self.mx
        if broken is not None:
            hold, target, limp = broken
            cmd = jnp.where(hold, actions.go_to(jnp, q + actions.wrap(jnp, target - q), q), cmd)
            mx = self.limp_model(limp)
        ctrl = actions.servo_ctrl(jnp, cmd, d.qvel[self._dof], self.robot.preset.motor_kv)
        d = d.replace(ctrl=ctrl)
        if self._damp:
            d = d.replace(qfrc_applied=self.linear_damping(d))
        return mjx.step(mx, d), gave_up

    def limp_model(self, limp: jax.Array):
        """The model with the servos of the `limp` modules ((M,) bool) switched off: no force
        and no velocity derivative for the implicit integrator, so the joint turns freely
        (a servo commanded to the joint's speed would still damp it, implicitly).
        """
        off = limp[:, None]
        return self.mx.replace(actuator_gainprm=jnp.where(off, 0.0, self.mx.actuator_gainprm),
                               actuator_biasprm=jnp.where(off, 0.0, self.mx.actuator_biasprm))

    def run_physics(self, d: mjx.Data, action, n_steps: int, trace_every: int = 0,
                    usage: bool = False):  # fmt: skip
        """Run n_steps physics steps of one period's actions. Returns d, or (d, qpos trace) with
        the qpos after every trace_every-th step, (n_steps // trace_every, nq), if trace_every;
        with usage=True (d, peak budget use of the steps, engine.usage) instead.
        """
        base = actions.period_base(jnp, d.qpos[self._qpos])
        gave_up = jnp.zeros(self.n_modules, bool)
        peak = jnp.zeros(2, jnp.int32)

        def body(carry, i):
            d, gave_up, peak = carry
            d, gave_up = self.physics_step(d, action, i * self.dt, base, gave_up)
            if usage:
                peak = jnp.maximum(peak, self.engine.usage(d))
            return (d, gave_up, peak), (d.qpos if trace_every else None)

        (d, _, peak), qpos = jax.lax.scan(body, (d, gave_up, peak), jnp.arange(n_steps))
        if usage:
            return d, peak
        if not trace_every:
            return d
        return d, qpos[trace_every - 1 :: trace_every]

    def run_planned(self, d: mjx.Data, action, params, period, motor, trace_every: int = 0):
        """One period's physics for trials with faults or a reward path: the motor faults act
        on every step, and each module's period starts its reward delay late (until then it
        executes `motor`'s action on `motor`'s clock). Returns (d, peak budget use, the Motor
        at the period's end, qpos trace or None: see run_physics).
        """
        m, n = self.n_modules, self.period_steps
        late = params.path is not None
        delay = params.path.delay if late else jnp.zeros(m, jnp.int32)
        if motor is None:  # (no delay: every module's period starts now)
            motor = Motor(action, jnp.zeros(m, jnp.float32), jnp.zeros(m, bool))
        first = period * n

        def body(carry, i):
            d, base, gave_up, peak = carry
            started, elapsed = reward_path.period_clock(i, delay, n)
            begins = i == delay
            base = jnp.where(begins, actions.period_base(jnp, d.qpos[self._qpos]), base)
            gave_up = jnp.where(begins, False, gave_up)
            act = jnp.where(started, action, motor.action)
            broken = None
            if params.faults is not None:
                broken = fault_schedule.motor_faults(params.faults, first + i, m)
            d, gave_up = self.physics_step(d, act, elapsed * self.dt, base, gave_up, broken)
            peak = jnp.maximum(peak, self.engine.usage(d))
            return (d, base, gave_up, peak), (d.qpos if trace_every else None)

        carry = (d, motor.base, motor.gave_up, jnp.zeros(2, jnp.int32))
        (d, base, gave_up, peak), qpos = jax.lax.scan(body, carry, jnp.arange(n))
        trace = qpos[trace_every - 1 :: trace_every] if trace_every else None
        return d, peak, Motor(action, base, gave_up), trace

    def com(self, d: mjx.Data) -> jax.Array:
        return d.subtree_com[0]

    def distance(self, start, end) -> jax.Array:
        delta = end - start
        if self.config.reward == "horizontal":
            delta = delta[:2]
        return jnp.linalg.norm(delta)

    # -- the trial ---------------------------------------------------------------------------

    def init(self, key: jax.Array, params: learner.LearnerParams, trace_every: int = 0):
        """The robot as assembled, settled for settle_s with every module holding home.
        With trace_every > 0 returns (state, qpos trace of the settling, see run_physics).
        """
        out = self.settled(trace_every)
        state = self.start(out[0] if trace_every else out, key, params)
        return (state, out[1]) if trace_every else state

    def start(self, d: mjx.Data, key: jax.Array, params: learner.LearnerParams) -> TrialState:
        """The trial about to learn from the settled robot `d` (what init adds to the physics)."""
        k_learn, k_order = jax.random.split(key)
        motor = None
        if params.path is not None:  # at rest: every module holding home since the settle
            m = self.n_modules
            base = actions.period_base(jnp, d.qpos[self._qpos])
            motor = Motor(jnp.full(m, actions.HOME_STOP, jnp.int32), base, jnp.zeros(m, bool))
        return TrialState(
            data=d,
            learner=learner.init(k_order, params,
                                 per_module=params.faults is not None or self.config.module_clocks),
            key=k_learn,
            com=self.com(d),
            diverged_at=jnp.array(-1, jnp.int32),
            motor=motor,
        )

    def settled(self, trace_every: int = 0):
        """The model as assembled after settle_s with every module holding home: its data, or
        (data, qpos trace) with trace_every > 0 (see run_physics).
        """
        d = self.engine.make_data(self.robot.mj_model, self.mx, self.worlds)
        d = d.replace(qpos=jnp.asarray(self.robot.mj_model.qpos0, d.qpos.dtype))
        d = mjx.forward(self.mx, d)
        hold = jnp.zeros(self.n_modules, jnp.int32)
        return self.run_physics(d, hold, self.settle_steps, trace_every)

    def sane(self, d: mjx.Data) -> jax.Array:
        """False where the physics went non-finite or exploded."""
        finite = jnp.isfinite(d.qpos).all() & jnp.isfinite(d.qvel).all()
        fast = jnp.abs(d.qvel).max() > DIVERGED_SPEED
        far = jnp.abs(d.qpos[self._root_xyz]).max() > DIVERGED_DISTANCE
        return finite & ~fast & ~far

    def step(self, state: TrialState, params: learner.LearnerParams, trace_every: int = 0):
        """One learning period: choose, run the physics, reward, learn. Returns (state, record),
        or (state, record, qpos trace) when trace_every > 0 (see run_physics).
        """
        ls = state.learner
        period_key = jax.random.fold_in(state.key, ls.period)
        draws = learner.draw(period_key, self.n_modules)
        planned = params.faults is not None or params.path is not None
        lost, motor = None, state.motor
        if params.faults is not None:
            delay = params.path.delay if params.path is not None else 0
            starts = ls.period * self.period_steps + delay + jnp.zeros(self.n_modules, jnp.int32)
            reset, lost = fault_schedule.learner_faults(params.faults, starts,
                                                        self.period_steps, self.n_modules)
            ls = learner.forget(ls, params, reset)
        action = learner.select(ls, params, draws)
        if planned:
            d, used, motor, trace = self.run_planned(state.data, action, params, ls.period,
                                                     motor, trace_every)  # fmt: skip
            motor = motor if params.path is not None else None  # (only a late period carries)
            out = (d, trace)
        elif trace_every:
            out = self.run_physics(state.data, action, self.period_steps, trace_every)
            d, used = out[0], jnp.zeros(2, jnp.int32)
        else:
            d, used = self.run_physics(state.data, action, self.period_steps, usage=True)
        com = self.com(d)
        reward = self.distance(state.com, com)
        heard = reward  # what the modules learn from: the tracker's reading of it
        if params.path is not None:
            noise = jax.random.normal(jax.random.fold_in(period_key, NOISE_STREAM))
            heard = reward + params.path.noise_sd * noise
        new_ls = learner.update(ls, params, action, heard, lost)
        # A trial whose physics went bad is frozen where it was before the bad period: no more
        # learning, NaN rewards, and the period recorded; the other trials of a batch go on.
        frozen, diverged_at = freeze(state.diverged_at, self.sane(d), ls.period)
        keep = lambda old, new: jnp.where(frozen, old, new)  # noqa: E731
        d = self.engine.keep(frozen, state.data, d)
        old = state.learner
        new_ls = jax.tree.map(keep, old, new_ls).replace(period=old.period + 1)
        com = keep(state.com, com)
        motor = None if motor is None else jax.tree.map(keep, state.motor, motor)
        reward = jnp.where(frozen, jnp.nan, reward)
        record = PeriodRecord(reward=reward, action=action, q=new_ls.q, com=com, diverged=frozen,
                              usage=used)  # fmt: skip
        state = state.replace(data=d, learner=new_ls, com=com, diverged_at=diverged_at,
                              motor=motor)  # fmt: skip
        return (state, record, out[1]) if trace_every else (state, record)
