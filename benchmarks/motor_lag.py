"""How closely a loaded joint follows its command: lag and give-ups per preset and servo gain.

In C MuJoCo (NativeSim, the engine's own action rules), each robot runs a fixed set of seeded
random controllers (every module rotating or holding) for a few periods after the settle, with
the velocity servo at each gain kv (the torque limit stays MOTOR_TORQUE). Per preset and kv it
prints, over the steps where a joint is commanded full motor speed, the median and 95th
percentile of (commanded - actual) / commanded speed (once the command has been full for
SETTLE_RUN_S), and the share of rotations (module
periods with RightRotate or LeftRotate) that gave up (fell 1/4 turn behind). A run whose physics
went non-finite or past 100 rad/s is marked unstable. The servo torque is the one the implicit
integrator applies over a step, kv (control - speed after the step): the control is clipped so
that kv (control - speed before) is within MOTOR_TORQUE, which a stiff servo under load exceeds.
With --gaits it prints instead each named controller's speed (the mean over --headings random
headings of the periods after the first, as a landscape runs it) at each gain; with --trace, one
controller period by period from the spawn heading (gait_trace).

    python benchmarks/motor_lag.py --robots walker,quadrupedal --controllers 6 --periods 3
    python benchmarks/motor_lag.py --robots two-wheeler --gaits SLR,RLR,LLR,RRL --kv 10,30,50,100
    python benchmarks/motor_lag.py --robots two-wheeler --presets ussr2008 --trace SLR --kv 10,50
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim import actions
from mjx_atron.sim.model import MOTOR_SPEED, MOTOR_TORQUE, Robot, build_mjcf
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim
from mjx_atron.sim.presets import PRESETS

UNSTABLE_SPEED = 100.0  # rad/s or m/s: far past anything an ATRON module does
SETTLE_RUN_S = 0.2  # s of full command before a step's lag counts


def robot_with_kv(morph, physics: str, kv: float) -> Robot:
    """The robot of a preset with its servos' gain replaced by kv."""
    preset = dataclasses.replace(PRESETS[physics], motor_kv=kv)
    return Robot(morph=morph, preset=preset, mjcf=build_mjcf(morph, preset))


def controllers(n_modules: int, n: int, seed: int = 0) -> np.ndarray:
    """The n seeded random controllers (n, M), each with at least one rotating module."""
    rng = np.random.default_rng(seed)
    out = rng.integers(0, actions.N_ACTIONS, size=(n, n_modules))
    out[:, 0] = np.where(out[:, 0] == actions.HOME_STOP, actions.LEFT_ROTATE, out[:, 0])
    return out


def sustained(full: np.ndarray, dt: float) -> np.ndarray:
    """(steps, M) bool: commanded full speed on this step and every step of the SETTLE_RUN_S
    before it (so a joint starting from rest, or resuming after the brake, is not counted).
    """
    n = max(int(round(SETTLE_RUN_S / dt)), 1)
    run = np.zeros(full.shape[1], int)
    out = np.zeros_like(full)
    for i, row in enumerate(full):
        run = np.where(row, run + 1, 0)
        out[i] = run > n
    return out


def measure(robot: Robot, ctrls: np.ndarray, periods: int, config: TrialConfig | None = None):
    """(lags at full command, gave-up flags of the rotations, |servo torque| of every step and
    joint, stable) over every controller.
    """
    config = config or TrialConfig()
    lags, gave, torques, stable = [], [], [], True
    for action in ctrls:
        sim = NativeSim(robot, config).settle()
        for _ in range(periods):
            motor = []
            sim.run(action, config.period_steps(robot), motor=motor)
            cmd, ctrl, qvel = (np.array([m[k] for m in motor]) for k in range(3))
            torques.append(np.abs(robot.preset.motor_kv * (ctrl - qvel)).reshape(-1))
            speed = np.abs(sim.data.qvel)
            if not (np.isfinite(speed).all() and speed.max() < UNSTABLE_SPEED):
                stable = False
                break
            full = sustained(np.isclose(np.abs(cmd), MOTOR_SPEED), robot.preset.timestep)
            lags.append((cmd[full] - qvel[full]) / cmd[full])
            gave.append(sim.gave_up[action != actions.HOME_STOP])
        if not stable:
            break
    lags = np.concatenate(lags) if lags else np.zeros(0)
    gave = np.concatenate(gave) if gave else np.zeros(0, bool)
    torques = np.concatenate(torques) if torques else np.zeros(0)
    return lags, gave, torques, stable


def gait_speed(
    robot: Robot, letters: str, headings: int, periods: int, seed: int = 1, sim=NativeSim
) -> float:
    """m/s of one fixed controller: the mean over random headings of its periods after the
    first (the transient), from the settled robot turned about the vertical; `sim` makes the
    simulation from (robot, config) (motor_clutch.py's model has a loop of its own).
    """
    config = TrialConfig()
    action = np.array([actions.ACTION_LETTERS.index(c) for c in letters])
    speeds = []
    for yaw in np.random.default_rng(seed).uniform(0, 2 * math.pi, headings):
        one = sim(robot, config).facing(yaw).settle()
        for p in range(periods):
            start = one.data.subtree_com[0].copy()
            one.run(action, config.period_steps(robot))
            if p:
                speeds.append(np.linalg.norm(one.data.subtree_com[0] - start) / config.period_s)
    return float(np.mean(speeds))


def gait_trace(robot: Robot, letters: str, periods: int) -> list[str]:
    """Per period of one controller from the spawn heading: distance moved, each joint's travel,
    the give-ups, each rotating joint's median lag at full command, and the range of the root
    body's quaternion w (a robot that turns over sweeps it).
    """
    config = TrialConfig()
    action = np.array([actions.ACTION_LETTERS.index(c) for c in letters])
    sim = NativeSim(robot, config).settle()
    lines = []
    for p in range(periods):
        qpos, motor = [], []
        start = sim.data.subtree_com[0].copy()
        sim.run(action, config.period_steps(robot), record=qpos, motor=motor)
        q = np.array(qpos)
        joints = q[:, robot.joint_qpos]
        cmd, speed = np.array([m[0] for m in motor]), np.array([m[2] for m in motor])
        lags = []
        for k in range(len(action)):
            full = np.abs(cmd[:, k]) >= 0.5 * MOTOR_SPEED
            if full.any():
                lags.append(f"{np.median(1 - speed[full, k] / cmd[full, k]):.1%}")
        moved = np.linalg.norm(sim.data.subtree_com[0] - start)
        lines.append(f"period {p}: moved {moved:.3f} m, joint travel "
                     f"{np.round(joints[-1] - joints[0], 2).tolist()} rad, gave up "
                     f"{int(sim.gave_up.sum())}, lag {', '.join(lags) or '-'}, root quaternion w "
                     f"{q[:, 3].min():.2f} to {q[:, 3].max():.2f}")  # fmt: skip
    return lines


def gaits_table(args) -> None:
    gaits = args.gaits.split(",")
    print(f"| preset | robot | kv (N m s/rad) | {' | '.join(gaits)} (m/s) |")
    print("| --- | --- | --- |" + " --- |" * len(gaits))
    for physics in args.presets.split(","):
        for name in args.robots.split(","):
            morph = get_robot(name)
            for kv in (float(k) for k in args.kv.split(",")):
                robot = robot_with_kv(morph, physics, kv)
                speeds = [gait_speed(robot, g, args.headings, args.periods) for g in gaits]
                print(f"| {physics} | {name} | {kv:g} | "
                      + " | ".join(f"{v:.4f}" for v in speeds) + " |", flush=True)  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="walker,quadrupedal")
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--kv", default="10,30,100,300")
    parser.add_argument("--controllers", type=int, default=6)
    parser.add_argument("--periods", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gaits", default="", help="controllers (letters) whose speed to print")
    parser.add_argument("--headings", type=int, default=4)
    parser.add_argument("--trace", default="", help="one controller, period by period")
    args = parser.parse_args(argv)
    if args.trace:
        for physics in args.presets.split(","):
            for name in args.robots.split(","):
                for kv in (float(k) for k in args.kv.split(",")):
                    robot = robot_with_kv(get_robot(name), physics, kv)
                    print(f"{physics} {name} kv {kv:g} {args.trace}:")
                    for line in gait_trace(robot, args.trace, args.periods):
                        print("  " + line, flush=True)
        return
    if args.gaits:
        gaits_table(args)
        return
    print("| preset | robot | kv (N m s/rad) | lag median | lag p95 | rotations given up | "
          "torque p99 (N m) | steps over 3.3 N m | stable | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for physics in args.presets.split(","):
        for name in args.robots.split(","):
            morph = get_robot(name)
            ctrls = controllers(morph.n_modules, args.controllers, args.seed)
            for kv in (float(k) for k in args.kv.split(",")):
                start = time.perf_counter()
                lags, gave, torque, stable = measure(robot_with_kv(morph, physics, kv), ctrls,
                                             args.periods)  # fmt: skip
                med, p95 = (np.percentile(lags, [50, 95]) if lags.size else (np.nan, np.nan))
                share = f"{gave.mean():.1%} of {gave.size}" if gave.size else "-"
                print(f"| {physics} | {name} | {kv:g} | {med:.1%} | {p95:.1%} | {share} | "
                      f"{np.percentile(torque, 99):.2f} | "
                      f"{(torque > 1.1 * MOTOR_TORQUE).mean():.2%} | "
                      f"{'yes' if stable else 'NO'} | {time.perf_counter() - start:.0f} |",
                      flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
