"""A prototype of the 2008 motor (a velocity constraint, force-limited to 3 N m) as a slip clutch.

Each module's hinge becomes two: the module's joint (its name, axis and position) turns a light
rotor body, and the child body hangs on the rotor by a second hinge, `<module>/clutch`, with
frictionloss = MOTOR_TORQUE and no actuator. The rotor follows the speed command through a joint
equality constraint `<module>/drive` (a velocity constraint without a force bound, solved with
the contacts: ClutchSim sets its target each step), and the clutch's friction constraint holds
the child to the rotor with at most 3 N m: below that the child turns at the commanded speed,
above it the clutch slips. The module's angle for the action rules is the rotor's plus the
clutch's, its speed the sum of the two speeds (ClutchSim, otherwise NativeSim's loop).

Choices (`--check` and `--lag` give the numbers): both rows are MuJoCo soft constraints with
impedance IMPEDANCE (solimp dmin = dmax, MuJoCo's largest) and time constant 2 dt (solref
"2dt 1", the smallest MuJoCo allows: the speed error is removed in about a step). Their
regularisation scales with the inverse inertia the rows see, so a rotor of 1e-6 kg m^2 alone
lets the child creep under load; the rotor's joint gets an armature ROTOR_ARMATURE (about its
axis only: the body itself stays ROTOR_MASS, ROTOR_INERTIA), which leaves a slip of 0.2-0.4%
of the command per N m. The Newton solver needs CLUTCH_ITERATIONS and CLUTCH_LS_ITERATIONS
instead of the presets' 6 and 6 (with 6 the first step of a rotation flings the walker apart;
it converges in 2-6 iterations a step on average).

Not kept: the rotor on a stiff velocity actuator (`clutch:kv<gain>`). The implicit integrator
applies the actuator's damping after the constraint solve, which sees only the explicit servo
force, so with a light rotor the clutch never holds and with the armature it chatters (its
torque reversing sign step after step at the limit) on the robots.

It reuses motor_lag.py: `--gaits` is its gait_speed (the mean over --headings random headings of
the periods after the first) with each motor (`all`: every controller with a rotating module),
`--lag` its lag/give-up table of seeded random controllers (motor_lag.measure for the servo, the
same statistics here for the clutch, whose torque is its friction row's force: the torque it
transmits), `--cost` the steps a second and the time of mj_step alone, `--trace` one controller
period by period, and `--check` validates the clutch model (it compiles, one turn per period
unloaded, holds below 3 N m and slips above). Motors:
`kv<gain>` (today's clipped velocity servo, motor_lag.robot_with_kv) or `clutch`, with options
(make_robot).

    python benchmarks/motor_clutch.py --check
    python benchmarks/motor_clutch.py --gaits all --motors kv10,kv50,clutch --by-controller
    python benchmarks/motor_clutch.py --lag --robots walker,quadrupedal --motors kv10,clutch \
        --controllers 8 --periods 3
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
import time
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import motor_lag  # noqa: E402

from mjx_atron.core.trial import TrialConfig  # noqa: E402
from mjx_atron.sim import actions  # noqa: E402
from mjx_atron.sim.model import MOTOR_SPEED, MOTOR_TORQUE, Robot, build_mjcf  # noqa: E402
from mjx_atron.sim.morphology import get_robot, parse_morphology  # noqa: E402
from mjx_atron.sim.native import NativeSim, native_linear_damping  # noqa: E402
from mjx_atron.sim.presets import PRESETS  # noqa: E402

ROTOR_MASS = 1e-3  # kg
ROTOR_INERTIA = 1e-6  # kg m^2, each principal axis of the rotor body
ROTOR_ARMATURE = 1e-3  # kg m^2 on the rotor's joint (about its axis only)
IMPEDANCE = 0.9999  # solimp of the drive and clutch rows (dmin = dmax: MuJoCo's largest)
CLUTCH_ITERATIONS = 50  # the Newton solver's iterations, for the clutch model
CLUTCH_LS_ITERATIONS = 50  # and its line search's
SLIP_SHARE = 0.999  # a clutch at this share of MOTOR_TORQUE or more counts as slipping

_HINGE = re.compile(r'^(\s*)<joint name="([^"]+)" type="hinge" pos="0 0 0" axis="([^"]+)"/>$')
_LS = re.compile(r'ls_iterations="\d+"')
_IT = re.compile(r'(?<=\s)iterations="\d+"')
_FRICTION = mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
_EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY


def solver(text: str, iterations: int | None, ls_iterations: int | None) -> str:
    """The MJCF text with other Newton (and line-search) iteration counts, where given."""
    if iterations is not None:
        text = _IT.sub(f'iterations="{iterations}"', text, count=1)
    if ls_iterations is not None:
        text = _LS.sub(f'ls_iterations="{ls_iterations}"', text, count=1)
    return text


def timeconst(preset) -> float:
    """The drive's and the clutch's time constant: 2 dt, the smallest MuJoCo allows."""
    return 2 * preset.timestep


def clutch_mjcf(morph, preset, armature=ROTOR_ARMATURE, impedance=IMPEDANCE,
                iterations=CLUTCH_ITERATIONS, ls_iterations=CLUTCH_LS_ITERATIONS,
                drive_kv: float | None = None) -> str:  # fmt: skip
    """build_mjcf's text with each module's hinge turned into a rotor (the module's joint, driven
    by the equality `<module>/drive`, or with drive_kv by its velocity actuator of that gain,
    unclipped) and a clutch joint carrying the rest of the body.
    """
    ref = f'"{timeconst(preset):g} 1"'
    imp = f'"{impedance:g} {impedance:g} 0.001 0.5 2"'
    out, closes, depth, names = [], [], 0, []
    for line in build_mjcf(morph, preset).splitlines():
        stripped = line.strip()
        if stripped.startswith("<body "):
            depth += 1
        elif stripped == "</body>":
            if closes and closes[-1] == depth:  # the clutch body closes inside the rotor's
                out.append(line)
                closes.pop()
            depth -= 1
        hinge = _HINGE.match(line)
        if not hinge:
            out.append(line)
            continue
        indent, name, axis = hinge.groups()
        names.append(name)
        inertia = " ".join([f"{ROTOR_INERTIA:g}"] * 3)
        out += [
            f'{indent}<joint name="{name}" type="hinge" pos="0 0 0" axis="{axis}" '
            f'armature="{armature:g}"/>',
            f'{indent}<inertial pos="0 0 0" mass="{ROTOR_MASS:g}" diaginertia="{inertia}"/>',
            f'{indent}<body name="{name}/clutch" pos="0 0 0">',
            f'{indent}  <joint name="{name}/clutch" type="hinge" pos="0 0 0" axis="{axis}" '
            f'frictionloss="{MOTOR_TORQUE:g}" solreffriction={ref} solimpfriction={imp}/>',
        ]
        closes.append(depth)
    assert not closes and sorted(names) == sorted(m.name for m in morph.modules), names
    text = "\n".join(out) + "\n"
    if drive_kv is not None:
        text = re.sub(r'(<velocity name="[^"]+" joint="[^"]+" kv=")[^"]+"', rf'\g<1>{drive_kv:g}"',
                      text)  # fmt: skip
        return solver(text, iterations, ls_iterations)
    text = re.sub(r"\n  <actuator>\n.*?\n  </actuator>", "", text, flags=re.S)
    drives = [f'    <joint name="{n}/drive" joint1="{n}" polycoef="0 0 0 0 0" solref={ref} '
              f"solimp={imp}/>" for n in names]  # fmt: skip
    equality = "\n  <equality>\n" + "\n".join(drives) + "\n  </equality>"
    text = text.replace("\n  </worldbody>", "\n  </worldbody>" + equality, 1)
    return solver(text, iterations, ls_iterations)


class ClutchRobot(Robot):
    """A Robot whose mjcf is clutch_mjcf's: joint_qpos/joint_dof are the rotors'."""

    @cached_property
    def clutch_ids(self) -> np.ndarray:
        m = self.mj_model
        names = [f"{self.prefix}{mod.name}/clutch" for mod in self.morph.modules]
        return np.asarray([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names])

    @cached_property
    def clutch_qpos(self) -> np.ndarray:
        return np.asarray(self.mj_model.jnt_qposadr[self.clutch_ids], np.int32)

    @cached_property
    def clutch_dof(self) -> np.ndarray:
        return np.asarray(self.mj_model.jnt_dofadr[self.clutch_ids], np.int32)

    @cached_property
    def drive_ids(self) -> np.ndarray:
        m = self.mj_model
        names = [f"{self.prefix}{mod.name}/drive" for mod in self.morph.modules]
        if m.neq == 0:  # driven by velocity actuators
            return np.zeros(0, int)
        return np.asarray([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, n) for n in names])


def clutch_robot(morph, physics: str, **kw) -> ClutchRobot:
    preset = PRESETS[physics]
    return ClutchRobot(morph=morph, preset=preset, mjcf=clutch_mjcf(morph, preset, **kw))


def servo_robot(morph, physics: str, kv: float, iterations=None, ls_iterations=None) -> Robot:
    """motor_lag.robot_with_kv, optionally with other solver iteration counts."""
    robot = motor_lag.robot_with_kv(morph, physics, kv)
    if iterations is None and ls_iterations is None:
        return robot
    text = solver(robot.mjcf, iterations, ls_iterations)
    return Robot(morph=morph, preset=robot.preset, mjcf=text)


def make_robot(morph, physics: str, motor: str) -> Robot:
    """A robot with the motor `motor`: `kv<gain>` (today's clipped servo) or `clutch`, followed
    by options `:it<N>`, `:ls<N>` (Newton and line-search iterations) and for the clutch
    `:kv<gain>` (its rotor on an unclipped velocity actuator of that gain instead of the equality
    drive), `:arm<x>` (the rotor's armature) and `:imp<d>` (the rows' impedance), e.g.
    `clutch:kv1000:arm0`.
    """
    kind, *options = motor.split(":")
    opts = {}
    for opt in options:
        key = re.match(r"[a-z]+", opt).group()
        if key not in ("it", "ls", "kv", "arm", "imp"):
            raise ValueError(f"motor {motor!r}: unknown option {opt!r}")
        opts[key] = float(opt[len(key) :])
    it = int(opts["it"]) if "it" in opts else None
    ls = int(opts["ls"]) if "ls" in opts else None
    if kind == "clutch":
        return clutch_robot(morph, physics, iterations=it or CLUTCH_ITERATIONS,
                            ls_iterations=ls or CLUTCH_LS_ITERATIONS, drive_kv=opts.get("kv"),
                            armature=opts.get("arm", ROTOR_ARMATURE),
                            impedance=opts.get("imp", IMPEDANCE))  # fmt: skip
    if kind.startswith("kv") and not set(opts) - {"it", "ls"}:
        return servo_robot(morph, physics, float(kind[2:]), it, ls)
    raise ValueError(f"unknown motor {motor!r}: kv<gain>[:it<N>][:ls<N>] or clutch[:options]")


def clutch_torque(robot: ClutchRobot, data) -> np.ndarray:
    """(M,) the torque each clutch transmitted over the last step (its friction row's force)."""
    return _rows(data, _FRICTION, robot.clutch_dof)


def drive_torque(robot: ClutchRobot, model, data) -> np.ndarray:
    """(M,) the torque each rotor's drive applied over the last step (parent on rotor): the
    equality row's force, or the servo's kv (control - speed after the step).
    """
    if model.neq == 0:
        dof = model.jnt_dofadr[model.actuator_trnid[:, 0]]
        return model.actuator_gainprm[:, 0] * (data.ctrl - data.qvel[dof])
    return _rows(data, _EQUALITY, robot.drive_ids)


def _rows(data, kind, ids) -> np.ndarray:
    """(len(ids),) the force of the constraint row of type kind on each id (0 where none)."""
    mask = data.efc_type == kind
    force = np.zeros(len(ids))
    if not mask.any() or not len(ids):
        return force
    row_ids = data.efc_id[mask]
    where = np.full(max(row_ids.max(), ids.max()) + 1, -1)
    where[ids] = np.arange(len(ids))
    k = where[row_ids]
    force[k[k >= 0]] = data.efc_force[mask][k >= 0]
    return force


class ClutchSim(NativeSim):
    """NativeSim for a ClutchRobot: the same action rules on the module angle (rotor + clutch).

    Before each step the drive's target angle is set so that its reference acceleration is
    B (command - rotor speed): aref = -B v - K imp (q - target), target = q + B cmd / (K imp),
    with B = 2 / (d tc), K = 1 / (d tc)^2 and imp = d (solref "tc 1", solimp dmin = dmax = d).
    """

    def __init__(self, robot, config):
        super().__init__(robot, config)
        self.iterations = []  # the Newton solver's iterations each step (largest island)

    def drive(self, cmd) -> None:
        """Set the rotors' drive (equality targets, or the servo's control) for command cmd."""
        robot, model, data = self.robot, self.model, self.data
        if model.neq == 0:
            data.ctrl[:] = cmd
            return
        q0 = model.qpos0[robot.joint_qpos]
        lead = 2 * timeconst(robot.preset)  # B / (K imp) with dampratio 1
        model.eq_data[robot.drive_ids, 0] = data.qpos[robot.joint_qpos] - q0 + lead * cmd

    def module_angle(self) -> np.ndarray:
        r = self.robot
        return self.data.qpos[r.joint_qpos] + self.data.qpos[r.clutch_qpos]

    def module_speed(self) -> np.ndarray:
        r = self.robot
        return self.data.qvel[r.joint_dof] + self.data.qvel[r.clutch_dof]

    def run(self, action, n_steps, record=None, motor=None):
        """As NativeSim.run; motor gets (speed command, clutch torque, module speed after the
        step, drive torque), (M,) each, every step.
        """
        robot, model, data = self.robot, self.model, self.data
        dt = robot.preset.timestep
        base = actions.period_base(np, self.module_angle())
        gave_up = np.zeros(robot.n_modules, bool)
        for i in range(n_steps):
            cmd, gave_up = actions.motor_command(
                np, np.asarray(action), self.module_angle(), i * dt, self.config.period_s, base,
                gave_up,
            )  # fmt: skip
            self.drive(cmd)
            if robot.preset.linear_velocity_factor < 1.0:
                data.qfrc_applied[:] = native_linear_damping(robot, model, data)
            mujoco.mj_step(model, data)
            self.iterations.append(int(data.solver_niter[: max(data.nisland, 1)].max()))
            if record is not None:
                record.append(data.qpos.copy())
            if motor is not None:
                motor.append((cmd, clutch_torque(robot, data), self.module_speed(),
                              drive_torque(robot, model, data)))  # fmt: skip
        self.gave_up = gave_up
        return self


def make_sim(robot, config):
    return (ClutchSim if isinstance(robot, ClutchRobot) else NativeSim)(robot, config)


def gait_speed(robot, letters: str, headings: int, periods: int) -> float:
    """motor_lag.gait_speed, run by ClutchSim where the robot has clutches."""
    return motor_lag.gait_speed(robot, letters, headings, periods, sim=make_sim)


def measure(robot, ctrls: np.ndarray, periods: int):
    """motor_lag.measure's statistics (lags at full command, give-up flags, |torque|, stable) and
    for the clutch extras: |drive torque|, the Newton iterations of each step, and the share of
    slipping steps (at the limit the step before too) whose clutch torque reversed sign since
    (a clutch that chatters rather than slips); the servo's from motor_lag.measure itself.
    """
    if not isinstance(robot, ClutchRobot):
        return (*motor_lag.measure(robot, ctrls, periods), {})
    config = TrialConfig()
    lags, gave, torques, drives, iterations, stable = [], [], [], [], [], True
    held = reversed_ = 0
    for action in ctrls:
        sim = ClutchSim(robot, config).settle()
        sim.iterations = []  # the periods' only
        for _ in range(periods):
            motor = []
            sim.run(action, config.period_steps(robot), motor=motor)
            cmd, torque, speed, drive = (np.array([m[k] for m in motor]) for k in range(4))
            torques.append(np.abs(torque).reshape(-1))
            drives.append(np.abs(drive).reshape(-1))
            limit = np.abs(torque) >= SLIP_SHARE * MOTOR_TORQUE
            both = limit[1:] & limit[:-1]
            held += both.sum()
            reversed_ += (both & (np.sign(torque[1:]) != np.sign(torque[:-1]))).sum()
            qvel = np.abs(sim.data.qvel)
            if not (np.isfinite(qvel).all() and qvel.max() < motor_lag.UNSTABLE_SPEED):
                stable = False
                break
            full = motor_lag.sustained(np.isclose(np.abs(cmd), MOTOR_SPEED), robot.preset.timestep)
            lags.append((cmd[full] - speed[full]) / cmd[full])
            gave.append(sim.gave_up[action != actions.HOME_STOP])
        iterations += sim.iterations
        if not stable:
            break
    cat = lambda xs, dtype=float: np.concatenate(xs) if xs else np.zeros(0, dtype)  # noqa: E731
    extras = dict(drive=cat(drives), iterations=np.array(iterations),
                  reversals=reversed_ / held if held else 0.0)  # fmt: skip
    return cat(lags), cat(gave, bool), cat(torques), stable, extras


def clutch_trace(robot, letters: str, periods: int) -> list[str]:
    """Per period from the spawn heading: distance, each module's travel and its clutch's slip,
    the give-ups, and the range of the root's quaternion w (a robot turning over sweeps it).
    """
    config = TrialConfig()
    action = np.array([actions.ACTION_LETTERS.index(c) for c in letters])
    sim = make_sim(robot, config).settle()
    clutch = isinstance(robot, ClutchRobot)
    lines = []
    for p in range(periods):
        qpos = []
        start = sim.data.subtree_com[0].copy()
        sim.run(action, config.period_steps(robot), record=qpos)
        q = np.array(qpos)
        angle = q[:, robot.joint_qpos] + (q[:, robot.clutch_qpos] if clutch else 0.0)
        slip = (q[-1, robot.clutch_qpos] - q[0, robot.clutch_qpos]) if clutch else None
        moved = np.linalg.norm(sim.data.subtree_com[0] - start)
        lines.append(f"period {p}: moved {moved:.3f} m, module travel "
                     f"{np.round(angle[-1] - angle[0], 2).tolist()} rad"
                     + (f", clutch slip {np.round(slip, 2).tolist()} rad" if clutch else "")
                     + f", gave up {int(sim.gave_up.sum())}, root quaternion w "
                     f"{q[:, 3].min():.2f} to {q[:, 3].max():.2f}")  # fmt: skip
    return lines


# -- validation ---------------------------------------------------------------------------------

ONE_MODULE = {"name": "one", "modules": [{"name": "m", "lattice": [0, 0, 0], "axis": "+x"}],
              "connections": []}  # fmt: skip


def _free_floating(robot):
    """The robot 1 m up in zero gravity (as tests/sim/test_physics.py's floating module)."""
    robot.mj_model.opt.gravity[:] = 0.0
    robot.mj_model.qpos0[2] += 1.0
    return robot


def check_unloaded(physics: str) -> list[str]:
    """One module and the two-wheeler floating in zero gravity: each rotation one full turn per
    period, a quarter turn in about 1.5 s, HomeStop stays home.
    """
    lines = []
    config = TrialConfig()
    for morph, letters in ((parse_morphology(ONE_MODULE), "L"), (parse_morphology(ONE_MODULE), "R"),
                           (get_robot("two-wheeler"), "LRS")):  # fmt: skip
        robot = _free_floating(clutch_robot(morph, physics))
        sim = ClutchSim(robot, config)
        qpos = []
        action = np.array([actions.ACTION_LETTERS.index(c) for c in letters])
        sim.run(action, config.period_steps(robot), record=qpos)
        q = np.array(qpos)
        angle = q[:, robot.joint_qpos] + q[:, robot.clutch_qpos]
        quarter = [np.argmax(np.abs(a) >= math.pi / 2) * robot.preset.timestep for a in angle.T]
        lines.append(f"{physics} {morph.name} {letters}: turns "
                     f"{np.round(angle[-1] / (2 * math.pi), 3).tolist()}, quarter turn at "
                     f"{np.round(quarter, 2).tolist()} s, clutch slip "
                     f"{np.round(q[-1, robot.clutch_qpos], 4).tolist()} rad")  # fmt: skip
    return lines


def check_hold(physics: str, motor: str, loads=(0.0, 1.0, 2.0, 2.9, 3.5)) -> str:
    """The two-wheeler's body held still in zero gravity, every module commanded full speed
    with a brake torque `load` on its child: the child's speed over the second second (share of
    the command) and the clutch's torque. A velocity constraint with a 3 N m limit keeps 1.0
    below 3 N m and slips above.
    """
    morph = get_robot("two-wheeler")
    out = []
    for load in loads:
        robot = make_robot(morph, physics, motor)
        text = robot.mjcf.replace('<freejoint name="root"/>', "")
        robot = type(robot)(morph=morph, preset=robot.preset, mjcf=text)
        model = robot.mj_model
        model.opt.gravity[:] = 0.0
        data = mujoco.MjData(model)
        clutch = isinstance(robot, ClutchRobot)
        child = model.jnt_bodyid[robot.clutch_ids if clutch else robot.joint_ids]
        axes = robot.clutch_ids if clutch else robot.joint_ids
        sim = make_sim(robot, TrialConfig())
        sim.data = data
        n = int(round(1.0 / robot.preset.timestep))
        speeds, torques = [], []
        for i in range(2 * n):
            data.xfrc_applied[child, 3:] = -load * data.xaxis[axes]
            motor_log = []
            _constant_speed(sim, motor_log)
            if i >= n:
                speeds.append(motor_log[0][2])
                torques.append(motor_log[0][1])
        speed = np.mean(speeds) / MOTOR_SPEED
        out.append(f"{load:g} N m: speed {speed:.3f}, torque {np.mean(np.abs(torques)):.2f}")
    return f"{physics} {motor}: " + "; ".join(out)


def _constant_speed(sim, motor_log) -> None:
    """One step of sim with every module commanded MOTOR_SPEED (no action rules)."""
    robot, model, data = sim.robot, sim.model, sim.data
    cmd = np.full(robot.n_modules, MOTOR_SPEED)
    if isinstance(robot, ClutchRobot):
        sim.drive(cmd)
        mujoco.mj_step(model, data)
        speed = data.qvel[robot.joint_dof] + data.qvel[robot.clutch_dof]
        motor_log.append((cmd, clutch_torque(robot, data), speed))
    else:
        kv = robot.preset.motor_kv
        data.ctrl[:] = actions.servo_ctrl(np, cmd, data.qvel[robot.joint_dof], kv)
        mujoco.mj_step(model, data)
        speed = data.qvel[robot.joint_dof]
        motor_log.append((cmd, kv * (data.ctrl - speed), speed))


def check(args) -> None:
    for physics in args.presets.split(","):
        for name in ("two-wheeler", "walker", "quadrupedal"):
            model = clutch_robot(get_robot(name), physics).mj_model
            print(f"{physics} {name}: compiles, nq {model.nq}, nv {model.nv}, "
                  f"neq {model.neq}, nu {model.nu}")  # fmt: skip
        for line in check_unloaded(physics):
            print(line, flush=True)
        preset = PRESETS[physics]
        for motor in ("clutch", f"clutch:it{preset.iterations}:ls{preset.ls_iterations}",
                      "clutch:arm0", "clutch:arm1e-4", "clutch:arm1e-2", "clutch:imp0.99",
                      "clutch:kv1000:arm0", "clutch:kv10000", "kv10", "kv50"):  # fmt: skip
            print(check_hold(physics, motor), flush=True)


# -- tables ------------------------------------------------------------------------------------


def gait_names(spec: str, n_modules: int) -> list[str]:
    """Controllers named by letters, or `all`: every one with at least one rotating module."""
    if spec != "all":
        return spec.split(",")
    codes = range(1, actions.N_ACTIONS**n_modules)
    return [actions.code_to_letters(c, n_modules) for c in codes]


def gaits_table(args, rows: list[dict]) -> None:
    """Each controller's speed with each motor: one row per preset, robot and motor, or with
    --by-controller one row per robot and controller (a column per preset and motor).
    """
    speed, seconds = {}, {}
    runs = [(p, n, m) for p in args.presets.split(",") for n in args.robots.split(",")
            for m in args.motors.split(",")]  # fmt: skip
    for physics, name, motor in runs:
        morph = get_robot(name)
        robot = make_robot(morph, physics, motor)
        for g in gait_names(args.gaits, morph.n_modules):
            start = time.perf_counter()
            speed[physics, name, motor, g] = gait_speed(robot, g, args.headings, args.periods)
            seconds[physics, name, motor, g] = time.perf_counter() - start
            rows.append(dict(table="gait", preset=physics, robot=name, motor=motor, controller=g,
                             headings=args.headings, periods=args.periods,
                             speed_m_s=f"{speed[physics, name, motor, g]:.5f}",
                             seconds=f"{seconds[physics, name, motor, g]:.2f}"))  # fmt: skip
        print(f"{physics} {name} {motor}: done", file=sys.stderr, flush=True)
    if args.by_controller:
        cols = [(p, m) for p in args.presets.split(",") for m in args.motors.split(",")]
        print("| robot | controller | " + " | ".join(f"{p} {m}" for p, m in cols) + " (m/s) |")
        print("| --- | --- |" + " --- |" * len(cols))
        for name in args.robots.split(","):
            for g in gait_names(args.gaits, get_robot(name).n_modules):
                cells = [speed[p, name, m, g] for p, m in cols]
                print(f"| {name} | {g} | " + " | ".join(f"{v:.4f}" for v in cells) + " |")
            best = [max((speed[p, name, m, g], g) for (p2, n2, m2, g) in speed
                        if (p2, n2, m2) == (p, name, m)) for p, m in cols]  # fmt: skip
            print(f"| {name} | best | " + " | ".join(f"{g} {v:.4f}" for v, g in best) + " |")
            secs = [sum(v for k, v in seconds.items() if k[:3] == (p, name, m)) for p, m in cols]
            print(f"| {name} | seconds | " + " | ".join(f"{v:.0f}" for v in secs) + " |")
        return
    gaits = None
    for physics, name, motor in runs:
        names = gait_names(args.gaits, get_robot(name).n_modules)
        if names != gaits:
            gaits = names
            print(f"| preset | robot | motor | {' | '.join(gaits)} (m/s) | seconds |")
            print("| --- | --- | --- |" + " --- |" * len(gaits) + " --- |")
        cells = " | ".join(f"{speed[physics, name, motor, g]:.4f}" for g in gaits)
        secs = sum(seconds[physics, name, motor, g] for g in gaits)
        print(f"| {physics} | {name} | {motor} | {cells} | {secs:.0f} |")


def cases(args):
    """(preset, robot name, its seeded random controllers, motor, the robot with that motor) for
    every preset, robot and motor the options name, in that order.
    """
    for physics in args.presets.split(","):
        for name in args.robots.split(","):
            morph = get_robot(name)
            ctrls = motor_lag.controllers(morph.n_modules, args.controllers, args.seed)
            for motor in args.motors.split(","):
                yield physics, name, ctrls, motor, make_robot(morph, physics, motor)


def lag_table(args, rows: list[dict]) -> None:
    print("| preset | robot | motor | lag median | lag p95 | rotations given up | "
          "torque p99 (N m) | steps over 3.3 N m | clutch slipping | drive torque p99 (N m) | "
          "slip reversals | Newton iterations mean, max | stable | seconds |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for physics, name, ctrls, motor, robot in cases(args):
        start = time.perf_counter()
        lags, gave, torque, stable, extras = measure(robot, ctrls, args.periods)
        drive, its = extras.get("drive", np.zeros(0)), extras.get("iterations")
        seconds = time.perf_counter() - start
        med, p95 = np.percentile(lags, [50, 95]) if lags.size else (np.nan, np.nan)
        share = f"{gave.mean():.1%} of {gave.size}" if gave.size else "-"
        clutch = isinstance(robot, ClutchRobot)
        slipping = (torque >= SLIP_SHARE * MOTOR_TORQUE).mean() if clutch else np.nan
        drive99 = np.percentile(drive, 99) if drive.size else np.nan
        over = (torque > 1.1 * MOTOR_TORQUE).mean()
        print(f"| {physics} | {name} | {motor} | {med:.1%} | {p95:.1%} | {share} | "
              f"{np.percentile(torque, 99):.2f} | {over:.2%} | "
              + (f"{slipping:.2%} | {drive99:.2f} | {extras['reversals']:.1%} | "
                 f"{its.mean():.1f}, {its.max()}" if clutch else "- | - | - | -")
              + f" | {'yes' if stable else 'NO'} | {seconds:.0f} |",
              flush=True)  # fmt: skip
        rows.append(dict(table="lag", preset=physics, robot=name, motor=motor,
                         controllers=args.controllers, periods=args.periods,
                         lag_median=f"{med:.4f}", lag_p95=f"{p95:.4f}",
                         gave_up=f"{gave.mean():.4f}" if gave.size else "",
                         rotations=gave.size,
                         torque_p99=f"{np.percentile(torque, 99):.3f}",
                         torque_max=f"{torque.max():.3f}", over_3_3=f"{over:.4f}",
                         slipping="" if not clutch else f"{slipping:.4f}",
                         drive_torque_p99="" if not clutch else f"{drive99:.3f}",
                         reversals="" if not clutch else f"{extras['reversals']:.4f}",
                         iterations_mean="" if not clutch else f"{its.mean():.2f}",
                         iterations_max="" if not clutch else its.max(),
                         stable=stable, seconds=f"{seconds:.1f}"))  # fmt: skip


def cost_table(args, rows: list[dict]) -> None:
    """The cost of each motor: steps a second of the whole loop (action rules, the ussr2008
    damping, no logging) and the microseconds of one of its steps, over the first --controllers
    seeded random controllers for --periods periods after the settle.
    """
    print("| preset | robot | motor | nv | loop steps/s | a loop step (us) | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for physics, name, ctrls, motor, robot in cases(args):
        config = TrialConfig()
        steps, loop = 0, 0.0
        for action in ctrls:
            sim = make_sim(robot, config).settle()
            n = args.periods * config.period_steps(robot)
            start = time.perf_counter()
            sim.run(action, n)
            loop += time.perf_counter() - start
            steps += n
        print(f"| {physics} | {name} | {motor} | {robot.mj_model.nv} | "
              f"{steps / loop:,.0f} | {1e6 * loop / steps:.1f} | {loop:.1f} |",
              flush=True)  # fmt: skip
        rows.append(dict(table="cost", preset=physics, robot=name, motor=motor,
                         controllers=args.controllers, periods=args.periods,
                         steps_per_s=f"{steps / loop:.0f}",
                         step_us=f"{1e6 * loop / steps:.2f}",
                         seconds=f"{loop:.2f}"))  # fmt: skip


CSV_FIELDS = ("table", "preset", "robot", "motor", "controller", "headings", "periods",
              "speed_m_s", "controllers", "lag_median", "lag_p95", "gave_up", "rotations",
              "torque_p99", "torque_max", "over_3_3", "slipping", "drive_torque_p99",
              "reversals", "iterations_mean", "iterations_max", "stable", "steps_per_s",
              "step_us", "seconds")  # fmt: skip


def write_csv(path: str, rows: list[dict]) -> None:
    """Append rows (gait and lag rows share CSV_FIELDS, blank where not theirs)."""
    new = not Path(path).exists()
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS, restval="")
        if new:
            writer.writeheader()
        writer.writerows(rows)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="two-wheeler")
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--motors", default="kv10,kv50,clutch",
                        help="kv<gain> or clutch, each optionally :ls<N>")  # fmt: skip
    parser.add_argument("--gaits", default="", help="controllers (letters) whose speed to print")
    parser.add_argument("--headings", type=int, default=6)
    parser.add_argument("--by-controller", action="store_true", help="--gaits: a row each")
    parser.add_argument("--periods", type=int, default=4)
    parser.add_argument("--lag", action="store_true", help="the lag/give-up table instead")
    parser.add_argument("--controllers", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trace", default="", help="one controller, period by period")
    parser.add_argument("--check", action="store_true", help="validate the clutch model")
    parser.add_argument("--cost", action="store_true", help="steps/s of the loop instead")
    parser.add_argument("--csv", default="", help="append the rows to this CSV")
    args = parser.parse_args(argv)
    rows: list[dict] = []
    if args.check:
        check(args)
    elif args.trace:
        for physics, name, _, motor, robot in cases(args):
            print(f"{physics} {name} {motor} {args.trace}:")
            for line in clutch_trace(robot, args.trace, args.periods):
                print("  " + line, flush=True)
    elif args.lag:
        lag_table(args, rows)
    elif args.cost:
        cost_table(args, rows)
    elif args.gaits:
        gaits_table(args, rows)
    else:
        parser.error("one of --gaits, --lag, --cost, --trace, --check")
    if args.csv and rows:
        write_csv(args.csv, rows)


if __name__ == "__main__":
    main()
