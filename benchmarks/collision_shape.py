"""Collision shape of a hemisphere: contact fidelity against speed (the measurement behind the
default "dome" shape). Run: python benchmarks/collision_shape.py [--batch B] [--out FILE.json]

Fidelity: for fixed controllers, the velocity over periods 2-3 and the resting height of the
centre of mass, in native MuJoCo (deterministic, float64), compared with the 2008 24-gon dome.
Speed: MJX physics steps per second for a batch of trials on this machine's default JAX device.
"""

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.model import COLLISION_SHAPES, build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.native import NativeSim
from mjx_atron.sim.physics import put_model

# (robot, controller letters per module, description)
GAITS = [
    ("two-wheeler", "SLR", "wheels drive forward, axle held"),
    ("two-wheeler", "LLR", "wheels forward, axle turning"),
    ("quadrupedal", "RRLRSSSS", "ring modules swing the legs (a best gait)"),
    ("walker", "SLSRLLSSRLRS", "the best of 40 random controllers"),
]


def fidelity(robot_name, letters, shape, physics):
    robot = build_robot(get_robot(robot_name), physics, collision=shape)
    config = TrialConfig()
    action = np.array(["SRL".index(c) for c in letters])
    sim = NativeSim(robot, config).settle()
    rest = sim.data.subtree_com[0][2]
    c0 = sim.data.subtree_com[0].copy()
    v = []
    for _ in range(3):
        sim.run(action, config.period_steps(robot))
        c1 = sim.data.subtree_com[0].copy()
        v.append(np.linalg.norm(c1 - c0) / config.period_s)
        c0 = c1
    return float(np.mean(v[1:])), float(rest)


def speed(robot_name, shape, physics, batch, periods=1):
    robot = build_robot(get_robot(robot_name), physics, collision=shape)
    trial = Trial(robot, TrialConfig(period_s=2.0))
    mx = put_model(robot.mj_model)
    m = robot.n_modules

    def roll(d, a):
        return trial.run_physics(d, a, trial.period_steps)

    f = jax.jit(jax.vmap(roll))
    from mjx_atron.sim.mjx import mjx

    d0 = jax.vmap(lambda _: mjx.forward(mx, mjx.make_data(mx)))(jnp.arange(batch))
    a = jnp.ones((batch, m), jnp.int32)
    t = time.perf_counter()
    f = f.lower(d0, a).compile()
    compile_s = time.perf_counter() - t
    d = f(d0, a)
    jax.block_until_ready(d)
    t = time.perf_counter()
    for _ in range(periods):
        d = f(d, a)
    jax.block_until_ready(d)
    dt = time.perf_counter() - t
    ncon = int(mjx.make_data(mx)._impl.contact.dist.shape[0])
    return batch * periods * trial.period_steps / dt, compile_s, ncon


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--physics", default="realistic")
    p.add_argument("--out")
    args = p.parse_args()
    rows = []
    for shape in COLLISION_SHAPES:
        for robot_name, letters, what in GAITS:
            v, rest = fidelity(robot_name, letters, shape, args.physics)
            rows.append(
                {
                    "shape": shape,
                    "robot": robot_name,
                    "controller": letters,
                    "what": what,
                    "velocity": v,
                    "rest_com_z": rest,
                }
            )
    ref = {(r["robot"], r["controller"]): r for r in rows if r["shape"] == "dome"}
    for r in rows:
        base = ref[(r["robot"], r["controller"])]
        r["velocity_error"] = r["velocity"] / base["velocity"] - 1 if base["velocity"] else 0.0
        r["rest_error_mm"] = 1000 * (r["rest_com_z"] - base["rest_com_z"])
    speeds = []
    for shape in COLLISION_SHAPES:
        for robot_name in ("two-wheeler", "quadrupedal"):
            sps, comp, ncon = speed(robot_name, shape, args.physics, args.batch)
            speeds.append(
                {
                    "shape": shape,
                    "robot": robot_name,
                    "steps_per_s": sps,
                    "compile_s": comp,
                    "contact_slots": ncon,
                }
            )
    device = jax.devices()[0]
    result = {
        "device": f"{device.platform}:{device.device_kind}",
        "batch": args.batch,
        "physics": args.physics,
        "fidelity": rows,
        "speed": speeds,
    }
    print(f"device {result['device']}, batch {args.batch}, {args.physics} physics")
    print(
        f"{'shape':<12} {'robot':<12} {'controller':<13} {'v (m/s)':>8} {'dv':>7} "
        f"{'rest dz mm':>10}"
    )
    for r in rows:
        print(
            f"{r['shape']:<12} {r['robot']:<12} {r['controller']:<13} {r['velocity']:8.4f} "
            f"{100 * r['velocity_error']:6.1f}% {r['rest_error_mm']:10.2f}"
        )
    print(f"{'shape':<12} {'robot':<12} {'steps/s':>10} {'compile s':>9} {'contacts':>8}")
    for r in speeds:
        print(
            f"{r['shape']:<12} {r['robot']:<12} {r['steps_per_s']:10.0f} {r['compile_s']:9.1f} "
            f"{r['contact_slots']:8d}"
        )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
