"""The warp engine's levers on a GPU: CUDA-graph mode and XLA's graph size, at a small and a large
batch, for one robot: steps/s of the runner's compiled chunk (compile apart), one table.

    python benchmarks/warp_variants.py [ROBOT] [BATCHES] [PERIOD_S]

Each variant is a `engine.WarpPhysics` with one setting changed; everything else is the product's
trial and runner.
"""

from __future__ import annotations

import sys
import time

import jax
import numpy as np

from mjx_atron.batch.runner import BatchRunner
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim import physics as engine
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import get_robot


def variant(graph_mode: str | None, options: dict):
    class Variant(engine.WarpPhysics):
        compiler_options = options

        def put_model(self, mj_model):
            import warp

            mx = engine.put_model(mj_model, impl="warp")
            opt = mx.opt._impl.replace(warn_overflow=0)
            if graph_mode is not None:
                opt = opt.replace(graph_mode=getattr(warp.JaxCallableGraphMode, graph_mode))
            return mx.replace(opt=mx.opt.replace(_impl=opt))

    return Variant


def measure(robot: str, batch: int, period_s: float, physics_cls, calls: int = 3) -> dict:
    morph = get_robot(robot)
    engine.PHYSICS["warp"] = physics_cls
    trial = Trial(build_robot(morph, "realistic"), TrialConfig(period_s=period_s, engine="warp"))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, trial.n_modules)] * batch)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(batch))
    runner = BatchRunner(trial, 1)
    t = time.perf_counter()
    prog = runner.run(keys, params, calls, lambda c, r, p: None)
    steps = batch * trial.period_steps
    return {"compile_s": prog.compile_s, "wall_s": time.perf_counter() - t,
            "steps_per_s": steps / min(prog.chunk_times[1:]),
            "step_us": 1e6 * min(prog.chunk_times[1:]) / trial.period_steps}  # fmt: skip


def main() -> int:
    robot = sys.argv[1] if len(sys.argv) > 1 else "quadrupedal"
    batches = [int(b) for b in (sys.argv[2] if len(sys.argv) > 2 else "40,4096").split(",")]
    period_s = float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
    variants = {
        "WARP graphs, min graph 1 (default)": variant(None, {"xla_gpu_graph_min_graph_size": 1}),
        "WARP graphs, XLA defaults": variant(None, {}),
        "WARP_STAGED, min graph 1": variant("WARP_STAGED", {"xla_gpu_graph_min_graph_size": 1}),
        "JAX graphs, min graph 1": variant("JAX", {"xla_gpu_graph_min_graph_size": 1}),
    }
    print(f"{robot}, {period_s:g} s chunks, {jax.devices()[0].device_kind}")
    print(f"{'variant':<38} {'batch':>6} {'steps/s':>12} {'us/step':>9} {'compile s':>9}")
    for name, cls in variants.items():
        for b in batches:
            try:
                r = measure(robot, b, period_s, cls)
                print(f"{name:<38} {b:>6} {r['steps_per_s']:>12,.0f} {r['step_us']:>9.1f} "
                      f"{r['compile_s']:>9.1f}", flush=True)  # fmt: skip
            except Exception as e:  # a variant that does not run is a finding, not a stop
                print(f"{name:<38} {b:>6} failed: {type(e).__name__}: {str(e)[:120]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
