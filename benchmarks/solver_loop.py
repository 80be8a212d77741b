"""Fixed-trip solver loop vs MJX's while loop, batch invariance, native MuJoCo baseline.

    python benchmarks/solver_loop.py --out DIR [--parts native,fixed,invariance,stock,cmdbuf]

Writes DIR/solver-loop.json (one row per measurement) and prints a table as it goes.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.batch import solver_loop
from mjx_atron.core.learner import strategy_params
from mjx_atron.core.trial import Trial
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.study import bench


def invariance(robot_name: str, batches, steps: int = 200) -> list[dict]:
    """The same trial state at different positions and batch sizes: bitwise equal after steps?"""
    robot = build_robot(get_robot(robot_name), "realistic")
    tr = Trial(robot)
    p = strategy_params("accelerated", 0.1, 0.2, robot.n_modules)
    d0 = jax.jit(tr.init)(jax.random.key(0), p).data
    f = jax.jit(jax.vmap(lambda d, a: tr.run_physics(d, a, steps)))
    rng = np.random.default_rng(0)
    probe = rng.integers(0, 3, robot.n_modules)
    ref, rows = None, []
    for b in batches:
        acts = rng.integers(0, 3, (b, robot.n_modules))
        where = sorted({0, b // 2, b - 1})
        acts[where] = probe
        db = jax.tree.map(lambda x, b=b: jnp.broadcast_to(x, (b,) + x.shape), d0)
        q = np.asarray(f(db, jnp.asarray(acts, jnp.int32)).qpos)
        again = np.asarray(f(db, jnp.asarray(acts, jnp.int32)).qpos)
        ref = q[0] if ref is None else ref
        rows.append(
            {
                "part": "invariance",
                "robot": robot_name,
                "batch": b,
                "positions": where,
                "same_on_rerun": bool(np.array_equal(q, again)),
                "same_within_batch": bool(all(np.array_equal(q[0], q[i]) for i in where)),
                "same_as_batch1": bool(np.array_equal(q[0], ref)),
                "max_diff_vs_batch1": float(np.abs(q[0] - ref).max()),
            }
        )
        print(rows[-1], flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--parts", default="native,fixed,invariance,stock,cmdbuf")
    ap.add_argument("--robot", default="quadrupedal")
    ap.add_argument("--batches", default="1,64,512,4096")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "solver-loop.json")
    rows = json.load(open(path)) if os.path.exists(path) else []
    parts = a.parts.split(",")
    batches = [int(b) for b in a.batches.split(",")]

    def add(row):
        rows.append(row)
        json.dump(rows, open(path, "w"), indent=1)
        print(bench.format_row(row) if "engine" in row else row, flush=True)

    print(bench.environment(), flush=True)
    print(bench.HEADER, flush=True)
    if "native" in parts:
        for r in ("two-wheeler", "quadrupedal", "walker"):
            add(bench.native_throughput(r, "realistic", 256, 1400) | {"part": "native"})
    if "fixed" in parts:
        solver_loop.install(True)
        for b in batches:
            add(bench.mjx_throughput(a.robot, "realistic", b) | {"part": "fixed"})
    if "invariance" in parts:
        solver_loop.install(True)
        for row in invariance(a.robot, [1, 7, 64, 1000]):
            add(row)
    if "stock" in parts:
        solver_loop.install(False)
        for b in (batches[0], batches[1], batches[-1]):
            add(bench.mjx_throughput(a.robot, "realistic", b) | {"part": "stock"})
        solver_loop.install(True)
    if "cmdbuf" in parts:
        env = dict(os.environ)
        env["XLA_FLAGS"] = (
            env.get("XLA_FLAGS", "") + " --xla_gpu_enable_command_buffer="
            "FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
            " --xla_gpu_graph_min_graph_size=1"
        )
        code = (
            "import json,sys; from mjx_atron.study import bench; "
            f"r=bench.mjx_throughput('{a.robot}','realistic',{batches[1]}); "
            "print('ROW'+json.dumps(r))"
        )
        t = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        line = [x for x in out.stdout.splitlines() if x.startswith("ROW")]
        if line:
            add(json.loads(line[0][3:]) | {"part": "cmdbuf"})
        else:
            print("cmdbuf failed", out.returncode, out.stderr[-2000:], time.perf_counter() - t)


if __name__ == "__main__":
    main()
