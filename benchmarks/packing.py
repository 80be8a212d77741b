"""Several robots in one MJX world (packed) against each robot alone: speed and accuracy.

    python benchmarks/packing.py speed --batch 40 --steps 1400 [--out FILE.json] [--hlo DIR]
    python benchmarks/packing.py accuracy --steps 2800 [--out FILE.json]
    python benchmarks/packing.py solve --robots quadrupedal,two-wheeler,snake-4,bipedal [--out F]
    python benchmarks/packing.py solve-accuracy --robots ... --batch 40 --steps 2800 [--out F]

speed: wall time of `steps` bare physics steps (fixed motor commands) of `batch` worlds, for
every robot of the pack alone, one after another, and for the pack in one world (dense and
MJX-auto mass matrix), each after compilation; a small batch is bound by the kernels a step
launches, so the pack should cost about one robot's step, not the sum of all.
accuracy: each robot's centre of mass after `steps` steps of fixed motor commands alone and
in the pack (MJX, one world, float32), next to the solver's own error scale (6 against 50
Newton iterations, alone). The robots share a floor but never touch, so only the solver
couples them (one line search and one stopping test for the whole world).
solve: the pack's step with the library's dense factorizations, block by block
(small_cholesky.block_diagonal) with the library's and with small_cholesky's kernels, and
dense with the kernels; the first robot alone with the library's and the kernels.
solve-accuracy: the centres of mass after 200 and `steps` steps, block-wise with the kernels
against the library's dense path, beside 50 against 6 solver iterations (the solver's own error).
"""

import argparse
import contextlib
import dataclasses
import gzip
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import small_cholesky  # (beside this script: the experiment, not the product)

from mjx_atron.core.packed import PackedRobot
from mjx_atron.sim import model, physics
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.morphology import get_robot

PAPER_PACK = ["quadrupedal", "two-wheeler", "snake-4", "bipedal", "tripedal", "quadrupedal",
              "crawler", "walker"]  # fmt: skip


def robots(names, preset, packed: bool, jacobian: str = "dense"):
    """The packed MjModel of the robots (packed=True), else one MjModel per robot."""
    morphs = [get_robot(n) for n in names]
    if packed:
        xml = model.build_packed_mjcf(morphs, preset)
        if jacobian != "dense":
            xml = xml.replace(' jacobian="dense"', "")
        return mujoco.MjModel.from_xml_string(xml)
    return [mujoco.MjModel.from_xml_string(model.build_mjcf(m, preset)) for m in morphs]


def roots(m: mujoco.MjModel) -> list[int]:
    """Body id of every robot's root (a child of the world with a free joint)."""
    return [b for b in range(1, m.nbody) if m.body_parentid[b] == 0]


def commands(m: mujoco.MjModel, batch: int, seed: int = 0) -> np.ndarray:
    signs = np.random.default_rng(seed).choice([-1.0, 0.0, 1.0], (batch, m.nu))
    return signs * model.MOTOR_SPEED


def stepper(mx, n_steps):
    def one(d):
        return jax.lax.scan(lambda d, _: (mjx.step(mx, d), None), d, None, n_steps)[0]

    return jax.jit(jax.vmap(one))


def time_steps(m: mujoco.MjModel, batch: int, n_steps: int, hlo: Path | None = None):
    mx = physics.put_model(m)
    d0 = mjx.make_data(mx)
    ctrl = jnp.asarray(commands(m, batch))
    data = jax.vmap(lambda c: d0.replace(ctrl=c))(ctrl)
    run = stepper(mx, n_steps)
    t = time.perf_counter()
    compiled = run.lower(data).compile()
    compile_s = time.perf_counter() - t
    if hlo is not None:
        with gzip.open(hlo, "wt") as f:
            f.write(compiled.as_text())
    jax.block_until_ready(compiled(data))
    t = time.perf_counter()
    jax.block_until_ready(compiled(data))
    run_s = time.perf_counter() - t
    per_step = 1e3 * run_s / n_steps
    return {"nv": int(m.nv), "nu": int(m.nu), "batch": batch, "steps": n_steps, "run_s": run_s,
            "ms_per_step": per_step, "compile_s": compile_s}  # fmt: skip


def speed(args):
    dev = jax.devices()[0]
    rows = []
    for i, ls in enumerate(args.ls):  # after the first: the pack (dense) and the first robot
        preset = dataclasses.replace(model.PRESETS[args.physics], ls_iterations=ls)
        names = args.robots if i == 0 else args.robots[:1]
        alone = robots(names, preset, False)
        total = 0.0
        for name, m in zip(names, alone, strict=True):
            r = time_steps(m, args.batch, args.steps) | {"what": name, "ls": ls}
            total += r["run_s"]
            rows.append(r)
            print(f"ls {ls} {name:<12} alone  {r['ms_per_step']:.3f} ms/step", flush=True)
        if i == 0:
            rows.append({"what": "all alone, one after another", "ls": ls, "run_s": total,
                         "ms_per_step": 1e3 * total / args.steps})  # fmt: skip
        for jac in ("dense", "auto") if i == 0 else ("dense",):
            m = robots(args.robots, preset, True, jac)
            hlo = Path(args.hlo) / f"packed-{jac}-ls{ls}.hlo.gz" if args.hlo else None
            r = time_steps(m, args.batch, args.steps, hlo) | {"what": f"packed {jac}", "ls": ls}
            rows.append(r)
            print(f"ls {ls} packed ({jac}) {r['ms_per_step']:.3f} ms/step, sum alone "
                  f"{1e3 * total / args.steps:.3f}, compile {r['compile_s']:.1f} s",
                  flush=True)  # fmt: skip
    return {"device": f"{dev.platform}:{dev.device_kind}", "rows": rows}


def com_after(m: mujoco.MjModel, ctrl: np.ndarray, n_steps: int) -> np.ndarray:
    """Centre of mass of every robot of m after n_steps (MJX, one world)."""
    mx = physics.put_model(m)
    d = mjx.make_data(mx).replace(ctrl=jnp.asarray(ctrl))
    d = stepper(mx, n_steps)(jax.tree.map(lambda x: x[None], d))
    d = jax.tree.map(lambda x: x[0], d)
    d = mjx.forward(mx, d)
    return np.asarray(d.subtree_com)[roots(m)]


def accuracy(args):
    preset = model.PRESETS[args.physics]
    fine = dataclasses.replace(preset, iterations=50, ls_iterations=50)
    packed = robots(args.robots, preset, True)
    ctrl = commands(packed, 1, args.seed)[0]
    start = mujoco.MjData(packed)
    mujoco.mj_forward(packed, start)
    com0 = start.subtree_com[roots(packed)]
    together = com_after(packed, ctrl, args.steps)
    rows, at = [], 0
    for r, name in enumerate(args.robots):
        m = robots([name], preset, False)[0]
        mf = robots([name], fine, False)[0]
        c = ctrl[at : at + m.nu]
        at += m.nu
        alone = com_after(m, c, args.steps)[0]
        alone_fine = com_after(mf, c, args.steps)[0]
        moved = np.linalg.norm(alone - com0[r])
        rows.append(
            {
                "robot": name,
                "moved_m": float(moved),
                "packed_vs_alone_m": float(np.linalg.norm(together[r] - alone)),
                "iterations_6_vs_50_m": float(np.linalg.norm(alone_fine - alone)),
            }
        )
        x = rows[-1]
        print(f"{name:<12} moved {moved:.4f} m; packed - alone {x['packed_vs_alone_m']:.2e} m; "
              f"6 - 50 iterations {x['iterations_6_vs_50_m']:.2e} m", flush=True)  # fmt: skip
    return {"device": jax.devices()[0].platform, "steps": args.steps, "rows": rows}


VARIANTS = {  # MJCF edits of the packed world, to see where its step's time goes
    "base": [],
    "newton1": [('iterations="6" ls_iterations="6"', 'iterations="1" ls_iterations="1"')],
    "cg": [('solver="Newton"', 'solver="CG"')],
    "nocontact": [('<flag eulerdamp="disable"/>', '<flag eulerdamp="disable" contact="disable"/>')],
}


def variants(args):
    """The packed world's step under VARIANTS, at each of args.batches."""
    dev = jax.devices()[0]
    preset = model.PRESETS[args.physics]
    xml = model.build_packed_mjcf([get_robot(n) for n in args.robots], preset)
    rows = []
    for name in args.variants:
        text = xml
        for old, new in VARIANTS[name]:
            assert old in text, old
            text = text.replace(old, new)
        m = mujoco.MjModel.from_xml_string(text)
        for batch in args.batches:
            r = time_steps(m, batch, args.steps) | {"what": f"packed {name}"}
            rows.append(r)
            print(f"packed {name:<10} batch {batch:>5}: {r['ms_per_step']:.3f} ms/step "
                  f"(compile {r['compile_s']:.1f} s)", flush=True)  # fmt: skip
    return {"device": f"{dev.platform}:{dev.device_kind}", "rows": rows}


def block_layout(world):
    """The world's dofs as one diagonal block per member (small_cholesky.BlockLayout)."""
    m = world.mj_model
    root_of_dof = m.body_rootid[m.dof_bodyid]
    blocks = [np.flatnonzero(root_of_dof == b) for b in world.root_bodies]
    return small_cholesky.BlockLayout.of(m.nv, blocks)


SOLVES = {  # name: (packed world?, route through small_cholesky?, blocks?, small kernels?)
    "packed library": (True, False, False, False),
    "packed blocks": (True, True, True, False),
    "packed blocks+small": (True, True, True, True),
    "alone library": (False, False, False, False),
    "alone small": (False, True, False, True),
    "packed small": (True, True, False, True),
}


def solve(args):
    """The step's time with each way of factoring and solving (SOLVES)."""
    dev = jax.devices()[0]
    world = PackedRobot.build([model.build_robot(get_robot(n), args.physics) for n in args.robots])
    alone = robots(args.robots[:1], model.PRESETS[args.physics], False)[0]
    rows = []
    result = {"device": f"{dev.platform}:{dev.device_kind}", "robots": args.robots, "rows": rows}
    for name, (is_packed, on, blocks, small) in SOLVES.items():
        m = world.mj_model if is_packed else alone
        small_cholesky.install(on, small=small)
        ctx = (
            small_cholesky.block_diagonal(block_layout(world))
            if blocks
            else contextlib.nullcontext()
        )
        try:
            with ctx:
                r = time_steps(m, args.batch, args.steps) | {"what": name}
        except Exception as e:  # a kernel the compiler refuses: say so, go on
            r = {"what": name, "error": f"{type(e).__name__}: {str(e)[:300]}"}
            print(f"{name:<20} failed: {r['error']}", flush=True)
        else:
            print(f"{name:<20} {r['ms_per_step']:.3f} ms/step (nv {r['nv']}, batch {args.batch}, "
                  f"compile {r['compile_s']:.1f} s)", flush=True)  # fmt: skip
        rows.append(r)
        if args.out:  # row by row: a call cut short keeps what it measured
            Path(args.out).write_text(json.dumps(result | {"date": time.strftime("%Y-%m-%d")}))
    small_cholesky.install(False, small=False)
    return result


def com_batch(m: mujoco.MjModel, ctrl: np.ndarray, n_steps: int) -> np.ndarray:
    """(batch, robots, 3) centres of mass after n_steps, one world per row of ctrl (MJX)."""
    mx = physics.put_model(m)
    d0 = mjx.make_data(mx)
    data = jax.vmap(lambda c: d0.replace(ctrl=c))(jnp.asarray(ctrl))
    d = jax.jit(jax.vmap(lambda d: mjx.forward(mx, d)))(stepper(mx, n_steps)(data))
    return np.asarray(d.subtree_com)[:, roots(m)]


def solve_accuracy(args):
    """How far the packed world's robots end up from the library's dense factorization when
    factored block by block with small_cholesky's kernels (SOLVES "packed blocks+small"), at a
    short horizon and at args.steps, next to the solver's own error (50 against 6 iterations).
    """
    dev = jax.devices()[0]
    world = PackedRobot.build([model.build_robot(get_robot(n), args.physics) for n in args.robots])
    m = world.mj_model
    ctrl = commands(m, args.batch, args.seed)
    fine = mujoco.MjModel.from_xml_string(world.mjcf.replace(
        'iterations="6" ls_iterations="6"', 'iterations="50" ls_iterations="50"'))  # fmt: skip
    ways = {"library": (m, False, False), "blocks+small": (m, True, True),
            "library, 50 iterations": (fine, False, False)}  # fmt: skip
    rows = []
    for steps in (args.short, args.steps):
        com = {}
        for name, (mm, on, blocks) in ways.items():
            small_cholesky.install(on, small=on)
            ctx = small_cholesky.block_diagonal(block_layout(world)) if blocks else (
                contextlib.nullcontext())  # fmt: skip
            with ctx:
                com[name] = com_batch(mm, ctrl, steps)
        small_cholesky.install(False, small=False)
        start = com_batch(m, ctrl, 0)
        for r, robot in enumerate(args.robots):
            moved = np.linalg.norm(com["library"][:, r] - start[:, r], axis=-1)
            row = {"robot": robot, "steps": steps, "median_moved_m": float(np.median(moved))}
            for name in ("blocks+small", "library, 50 iterations"):
                gap = np.linalg.norm(com[name][:, r] - com["library"][:, r], axis=-1)
                row[f"{name}: median gap m"] = float(np.median(gap))
                row[f"{name}: max gap m"] = float(gap.max())
            rows.append(row)
            print(f"{steps:>5} steps {robot:<12} moved {row['median_moved_m']:.4f} m; "
                  f"blocks+small - library: median {row['blocks+small: median gap m']:.2e}, "
                  f"max {row['blocks+small: max gap m']:.2e} m; 50 - 6 iterations: median "
                  f"{row['library, 50 iterations: median gap m']:.2e} m", flush=True)  # fmt: skip
    return {"device": f"{dev.platform}:{dev.device_kind}", "robots": args.robots,
            "batch": args.batch, "rows": rows}  # fmt: skip


def main():
    p = argparse.ArgumentParser()
    p.add_argument("part", choices=("speed", "accuracy", "variants", "solve", "solve-accuracy"))
    p.add_argument("--variants", type=lambda s: s.split(","), default=list(VARIANTS))
    p.add_argument("--batches", type=lambda s: [int(x) for x in s.split(",")], default=[1, 40])
    p.add_argument("--robots", type=lambda s: s.split(","), default=PAPER_PACK)
    p.add_argument("--physics", default="realistic")
    p.add_argument("--batch", type=int, default=40)
    p.add_argument("--steps", type=int, default=1400)
    p.add_argument("--ls", type=lambda s: [int(x) for x in s.split(",")], default=[6])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--short", type=int, default=200, help="solve-accuracy's short horizon")
    p.add_argument("--hlo", help="folder for the packed programs' optimized HLO")
    p.add_argument("--out")
    args = p.parse_args()
    parts = {"speed": speed, "accuracy": accuracy, "variants": variants, "solve": solve,
             "solve-accuracy": solve_accuracy}  # fmt: skip
    result = parts[args.part](args)
    result |= {"date": time.strftime("%Y-%m-%d"), "physics": args.physics}
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
