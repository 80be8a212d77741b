"""Several small batches on one GPU at once: processes, threads, or one after another?

    python benchmarks/concurrency.py --out DIR [--robot quadrupedal] [--batch 40]
        [--processes 1,2,4,8] [--threads 1,2,4] [--calls 2] [--engine jax|warp]

A paper-sized sweep group (30-40 trials) is latency-bound on a GPU: a batched step costs about
1 ms whatever the batch. This measures whether independent groups overlap when run at the same
time, as N processes (each its own CUDA context) or N Python threads in one process (one
jax client), against one alone. Writes DIR/concurrency.json and prints a table.
"""

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

CHILD_ENV = {"XLA_PYTHON_CLIENT_PREALLOCATE": "false"}


def child(args):
    """One process: compile, one warm call, signal ready, wait for go, then time the calls."""
    from mjx_atron.batch.configure import configure

    configure()
    import jax

    from mjx_atron.batch.runner import BatchRunner
    from mjx_atron.core.learner import stack_params, strategy_params, trial_key
    from mjx_atron.core.trial import Trial, TrialConfig
    from mjx_atron.sim.model import build_robot
    from mjx_atron.sim.morphology import get_robot

    morph = get_robot(args.robot)
    trial = Trial(build_robot(morph, args.physics), TrialConfig(engine=args.engine))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * args.batch)
    keys = jax.vmap(lambda i: trial_key(args.seed, i))(jax.numpy.arange(args.batch))
    runner = BatchRunner(trial, 1)
    init, chunk, _ = runner.programs(keys, params, 0)
    if args.hlo:  # the optimized program, to count the kernels a step launches (offline)
        import gzip

        with gzip.open(args.hlo, "wt") as f:
            # (an exported program's CompiledProgram wraps the jax Compiled)
            f.write(getattr(chunk, "compiled", chunk).as_text())
    state = init(keys, params)
    state, rec = chunk(state, params)
    jax.block_until_ready(rec)
    Path(args.ready).touch()
    while not Path(args.go).exists():
        time.sleep(0.001)
    t0 = time.time()
    for _ in range(args.calls):
        state, rec = chunk(state, params)
        jax.device_get(rec)
    t1 = time.time()
    steps = args.calls * args.batch * trial.period_steps
    print("ROW" + json.dumps({"start": t0, "end": t1, "steps": steps,
                              "compile_s": runner.compile_s}), flush=True)  # fmt: skip


def processes(args, n: int, tmp: Path) -> dict:
    """Start n child processes, released at once; aggregate steps over the span of all of them."""
    go = tmp / f"go-{n}"
    procs = []
    for i in range(n):
        ready = tmp / f"ready-{n}-{i}"
        cmd = [sys.executable, __file__, "--child", "--robot", args.robot, "--physics",
               args.physics, "--batch", str(args.batch), "--calls", str(args.calls),
               "--seed", str(i), "--ready", str(ready), "--go", str(go),
               "--engine", args.engine]  # fmt: skip
        if n == 1:
            cmd += ["--hlo", str(tmp.parent / f"chunk-{args.robot}-{args.batch}.hlo.gz")]
        env = dict(os.environ, **CHILD_ENV)
        procs.append((ready, subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)))
    while not all(r.exists() for r, _ in procs):
        if any(p.poll() is not None for _, p in procs):
            break
        time.sleep(0.05)
    go.touch()
    rows = []
    for _, p in procs:
        out, _ = p.communicate(timeout=600)
        rows += [json.loads(x[3:]) for x in out.splitlines() if x.startswith("ROW")]
    if len(rows) < n:
        return {"mode": "processes", "n": n, "failed": n - len(rows)}
    span = max(r["end"] for r in rows) - min(r["start"] for r in rows)
    steps = sum(r["steps"] for r in rows)
    alone = [r["end"] - r["start"] for r in rows]
    return {"mode": "processes", "n": n, "batch": args.batch, "span_s": span,
            "each_s": alone, "steps": steps, "steps_per_s": steps / span,
            "compile_s": [r["compile_s"] for r in rows]}  # fmt: skip


def threads(args, n: int) -> dict:
    """Drive n Python threads in this process, each driving its own batch through one executable."""
    import jax

    from mjx_atron.batch.runner import BatchRunner
    from mjx_atron.core.learner import stack_params, strategy_params, trial_key
    from mjx_atron.core.trial import Trial, TrialConfig
    from mjx_atron.sim.model import build_robot
    from mjx_atron.sim.morphology import get_robot

    morph = get_robot(args.robot)
    trial = Trial(build_robot(morph, args.physics), TrialConfig(engine=args.engine))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * args.batch)
    runner = BatchRunner(trial, 1)
    states = []
    for i in range(n):
        keys = jax.vmap(lambda j, i=i: trial_key(i, j))(jax.numpy.arange(args.batch))
        init, chunk, _ = runner.programs(keys, params, 0)
        s, rec = chunk(init(keys, params), params)
        jax.block_until_ready(rec)
        states.append(s)

    def drive(i):
        s = states[i]
        for _ in range(args.calls):
            s, rec = chunk(s, params)
            jax.device_get(rec)

    t0 = time.perf_counter()
    ts = [threading.Thread(target=drive, args=(i,)) for i in range(n)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    span = time.perf_counter() - t0
    steps = n * args.calls * args.batch * trial.period_steps
    return {"mode": "threads", "n": n, "batch": args.batch, "span_s": span, "steps": steps,
            "steps_per_s": steps / span, "compile_s": runner.compile_s}  # fmt: skip


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=".")
    ap.add_argument("--robot", default="quadrupedal")
    ap.add_argument("--physics", default="realistic")
    ap.add_argument("--batch", type=int, default=40)
    ap.add_argument("--calls", type=int, default=2)
    ap.add_argument("--engine", default="jax", help="jax or warp")
    ap.add_argument("--processes", default="1,2,4,8")
    ap.add_argument("--threads", default="1,2,4")
    ap.add_argument("--child", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ready")
    ap.add_argument("--go")
    ap.add_argument("--hlo")
    args = ap.parse_args()
    if args.child:
        return child(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "barriers"
    tmp.mkdir(exist_ok=True)
    rows = []
    for n in [int(x) for x in args.processes.split(",") if x]:
        rows.append(dict(processes(args, n, tmp), engine=args.engine))
        print(rows[-1], flush=True)
        (out / "concurrency.json").write_text(json.dumps(rows, indent=1))
    if args.threads:
        from mjx_atron.batch.configure import configure

        configure()
        for n in [int(x) for x in args.threads.split(",") if x]:
            rows.append(dict(threads(args, n), engine=args.engine))
            print(rows[-1], flush=True)
            (out / "concurrency.json").write_text(json.dumps(rows, indent=1))
    base = {r["mode"]: r["steps_per_s"] for r in rows if r.get("n") == 1 and "steps_per_s" in r}
    print(f"\n{args.robot} {args.physics}, {args.engine} engine, batch {args.batch} each")
    print(f"{'mode':<10} {'n':>3} {'steps/s':>12} {'vs n=1':>7}")
    for r in rows:
        if "steps_per_s" in r:
            ratio = r["steps_per_s"] / base.get(r["mode"], r["steps_per_s"])
            print(f"{r['mode']:<10} {r['n']:>3} {r['steps_per_s']:>12,.0f} {ratio:>7.2f}")
        else:
            print(f"{r['mode']:<10} {r['n']:>3} failed")


if __name__ == "__main__":
    main()
