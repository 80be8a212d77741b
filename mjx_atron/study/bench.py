"""Throughput benchmarks: the batched engine against native MuJoCo on all host cores."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time

import jax
import mujoco
import numpy as np
from mujoco import rollout

from mjx_atron.batch.runner import BatchRunner
from mjx_atron.core.learner import stack_params, strategy_params, trial_key
from mjx_atron.core.strategies import DEFAULT_STRATEGY, PARAMETERS
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.model import MOTOR_SPEED, build_robot
from mjx_atron.sim.morphology import get_robot
from mjx_atron.sim.presets import DEFAULT_PRESET
from mjx_atron.study.results import environment as run_environment

TRIAL_HOURS = 3600.0  # simulated seconds in a trial-hour
PERIOD_S = TrialConfig.period_s  # the default learning period: the paper's 7 s


def device_name() -> str:
    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', d.platform)} x{jax.device_count()}"


def mjx_throughput(
    robot: str,
    physics: str,
    batch: int,
    periods: int = 1,
    calls: int = 2,
    overhead: bool = False,
    period_s: float = PERIOD_S,
    engine: str = "jax",
):
    """Steps/s of the runner's compiled chunk of `periods` periods of period_s (the last of
    `calls` calls), compile apart. With overhead=True also the bare physics (see
    physics_only_seconds) of the same steps, and the share of the chunk's wall time outside it.
    """
    morph = get_robot(robot)
    trial = Trial(build_robot(morph, physics), TrialConfig(period_s=period_s, engine=engine))
    keys, params = _batch(trial, batch)
    runner = BatchRunner(trial, periods)
    progress = runner.run(keys, params, calls, lambda c, r, p: None)
    run_s = progress.chunk_times[-1]
    steps = batch * periods * trial.period_steps
    sim_s = steps * trial.dt
    extra = {}
    if overhead:
        init = runner.programs(keys, params, 0)[0]  # compiled for the chunks already
        settled = init(keys, params).data
        physics_s = physics_only_seconds(trial, settled, periods * trial.period_steps, calls)
        extra = {"physics_only_s": physics_s, "overhead_share": 1.0 - physics_s / run_s}
    return extra | runner.trial.sized(batch).engine.describe(batch) | {
        "engine": f"{engine}-{jax.default_backend()}",
        "robot": robot,
        "modules": morph.n_modules,
        "physics": physics,
        "timestep": trial.dt,
        "iterations": trial.robot.mj_model.opt.iterations,
        "batch": batch,
        "period_s": period_s,
        "steps": steps,
        "run_s": run_s,
        "compile_s": progress.compile_s,
        "steps_per_s": steps / run_s,
        "periods_per_s": batch * periods / run_s,
        "trial_hours_per_hour": sim_s / TRIAL_HOURS / (run_s / 3600.0),
    }


def _batch(trial: Trial, batch: int):
    """(keys, params) of `batch` benchmark trials: the paper's accelerated learner."""
    params = stack_params([strategy_params(DEFAULT_STRATEGY, PARAMETERS["alpha"].default,
                                   PARAMETERS["epsilon"].default, trial.n_modules)] * batch)
    return jax.vmap(lambda i: trial_key(0, i))(np.arange(batch)), params


def physics_only_seconds(trial: Trial, settled, n_steps: int, calls: int = 2) -> float:
    """Wall time of n_steps bare physics steps of the settled trials (their batched mjx.Data,
    from the runner's init; the last of `calls` calls): mjx.step with fixed motor commands (and
    the 2008 damping where the preset has it), no controller, reward, learner or host transfer.
    What a chunk costs beyond this is the overhead of everything around physics. Exact where
    the solver runs a fixed number of iterations (GPU, solver_loop); on a CPU MJX's solver exits
    early, and these steps take other contacts than the learner's gaits, so the difference there
    is noise.
    """
    batch = settled.qpos.shape[0]
    ctrl = np.random.default_rng(0).choice([-1.0, 0.0, 1.0], (batch, trial.mx.nu)) * MOTOR_SPEED
    # placed as the settled ctrl it replaces, as every call's output is: an uncommitted input
    # would make the second call trace and compile again, and be timed doing so
    data = settled.replace(ctrl=jax.device_put(ctrl.astype(np.float32), settled.ctrl.sharding))

    def one(d):
        def body(d, _):
            if trial._damp:
                d = d.replace(qfrc_applied=trial.linear_damping(d))
            return mjx.step(trial.mx, d), None

        return jax.lax.scan(body, d, None, n_steps)[0]

    options = trial.engine.compiler_options if jax.default_backend() == "gpu" else None
    run = jax.jit(jax.vmap(one), donate_argnums=0, compiler_options=options or None)
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        data = jax.block_until_ready(run(data))
        times.append(time.perf_counter() - t)
    return times[-1]


NATIVE_REPEATS = 3  # native rollouts timed per row: the row is their median (run_s_each: all)


def native_throughput(
    robot: str, physics: str, batch: int, steps: int, threads: int = 0, period_s: float = PERIOD_S,
    repeats: int = NATIVE_REPEATS,
):  # fmt: skip
    """Native MuJoCo (C) stepping `batch` trials of the same model on `threads` host threads
    (all cores when 0) with `mujoco.rollout`: open-loop motor speeds that turn every module,
    no learner (which favours native MuJoCo a little). The rollout runs `repeats` times and the
    row is the median run's (a host's other load moves a single run of a few seconds by tens of
    per cent).
    """
    threads = threads or os.cpu_count() or 1
    morph = get_robot(robot)
    built = build_robot(morph, physics)
    m = built.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    rng = np.random.default_rng(0)
    signs = rng.choice([-1.0, 0.0, 1.0], size=(batch, 1, m.nu))
    control = np.broadcast_to(signs * MOTOR_SPEED, (batch, steps, m.nu)).copy()
    initial = np.tile(state0, (batch, 1))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    with rollout.Rollout(nthread=threads) as r:
        r.rollout(m, datas, initial[:1], control[:1, :10])  # warm the pool
        each = []
        for _ in range(repeats):
            t = time.perf_counter()
            r.rollout(m, datas, initial, control)
            each.append(time.perf_counter() - t)
    run_s = float(np.median(each))
    total = batch * steps
    return {
        "engine": f"native-{threads}threads",
        "robot": robot,
        "modules": morph.n_modules,
        "physics": physics,
        "timestep": m.opt.timestep,
        "iterations": m.opt.iterations,
        "batch": batch,
        "period_s": period_s,
        "steps": total,
        "run_s": run_s,
        "run_s_each": each,
        "compile_s": 0.0,
        "steps_per_s": total / run_s,
        "periods_per_s": total / run_s / round(period_s / m.opt.timestep),
        "trial_hours_per_hour": total * m.opt.timestep / TRIAL_HOURS / (run_s / 3600.0),
    }


def environment() -> dict:
    """The run folder's environment record (versions, commit, device) plus the bench's own."""
    env = run_environment()
    return dict(
        env,
        date=time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        device=device_name(),
        host_cpus=os.cpu_count(),
        host=platform.processor() or platform.machine(),
        commit=env["git_commit"][:7],
    )


def run_bench(
    robots: list[str],
    batches: list[int],
    physics: str = DEFAULT_PRESET,
    periods: int = 1,
    native_batch: int = 0,
    native_steps: int = 1400,
    cpu_batch: int = 0,
    timeout_s: float = 900.0,
    log=print,
    overhead_batch: int = 0,
    on_row=None,
    period_s: float = PERIOD_S,
    engines=("jax",),
) -> dict:
    """Per robot: native MuJoCo on all host cores, MJX on the CPU (a subprocess), then MJX on
    the default device with every engine at every batch (at overhead_batch also the bare
    physics, for the share of time spent around it). on_row(result so far) after every row.
    Each robot's MJX rows run in a subprocess with a time
    limit, so one robot that compiles or runs too long is reported as skipped, not a hang.
    """
    rows, skipped = [], []
    t0 = time.perf_counter()

    def result():
        return {
            "environment": environment(),
            "rows": rows,
            "skipped": skipped,
            "ratios": ratios(rows),
            "wall_s": time.perf_counter() - t0,
        }

    def add(row):
        rows.append(row)
        log(format_row(row))
        if on_row is not None:
            on_row(result())

    for robot in robots:
        if native_batch:
            add(native_throughput(robot, physics, native_batch, native_steps, period_s=period_s))
        jobs = [("cpu", "jax", cpu_batch)] if cpu_batch else []
        jobs += [("default", e, b) for e in engines for b in batches]
        too_long = set()
        for where, engine, batch in jobs:
            if (where, engine) in too_long:
                continue  # bigger batches of this robot would take longer still
            overhead = where == "default" and batch == overhead_batch
            row = _measure_in_subprocess(
                robot, physics, batch, periods, where, timeout_s, overhead, period_s, engine
            )
            if row is None:
                skipped.append({"robot": robot, "batch": batch, "where": where, "engine": engine,
                                "reason": f"over {timeout_s:g} s"})  # fmt: skip
                log(f"{robot} {engine} batch {batch} on {where}: skipped (over {timeout_s:g} s)")
                too_long.add((where, engine))
                continue
            add(row)
    return result()


def _measure_in_subprocess(
    robot, physics, batch, periods, where, timeout_s, overhead=False, period_s=PERIOD_S,
    engine="jax",
):  # fmt: skip
    env = dict(os.environ)
    if where == "cpu":
        env["JAX_PLATFORMS"] = "cpu"
    code = (
        "import json; from mjx_atron.study import bench; "
        f"r = bench.mjx_throughput({robot!r}, {physics!r}, {batch}, {periods}, "
        f"overhead={overhead}, period_s={period_s!r}, engine={engine!r}); "
        "print('ROW' + json.dumps(r))"
    )
    try:
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired:
        return None
    lines = [x for x in out.stdout.splitlines() if x.startswith("ROW")]
    if not lines:
        raise RuntimeError(f"bench {robot} batch {batch} failed: {out.stderr[-1500:]}")
    return json.loads(lines[0][3:])


def ratios(rows: list[dict]) -> dict:
    """Best steps/s of each MJX engine on the default device over native steps/s, per robot
    and engine (where both were measured): {robot: {engine: ratio record}}.
    """
    out = {}
    backend = jax.default_backend()
    for robot in dict.fromkeys(r["robot"] for r in rows):
        nat = [r for r in rows if r["robot"] == robot and r["engine"].startswith("native")]
        here = [r for r in rows if r["robot"] == robot and r["engine"].endswith(f"-{backend}")]
        for engine in dict.fromkeys(r["engine"] for r in here):
            mjx_rows = [r for r in here if r["engine"] == engine]
            if nat:
                best = max(mjx_rows, key=lambda r: r["steps_per_s"])
                out.setdefault(robot, {})[engine] = {
                    "mjx_steps_per_s": best["steps_per_s"],
                    "mjx_batch": best["batch"],
                    "native_steps_per_s": nat[0]["steps_per_s"],
                    "ratio": best["steps_per_s"] / nat[0]["steps_per_s"],
                }
    return out


def on_gpu() -> bool:
    return jax.default_backend() == "gpu"


HEADER = (
    f"{'engine':<18} {'robot':<12} {'batch':>6} {'steps/s':>12} {'periods/s':>10} "
    f"{'trial-h/h':>10} {'run s':>8} {'compile s':>9}"
)


def format_row(r: dict) -> str:
    return (
        f"{r['engine']:<18} {r['robot']:<12} {r['batch']:>6} {r['steps_per_s']:>12,.0f} "
        f"{r['periods_per_s']:>10,.1f} {r['trial_hours_per_hour']:>10,.0f} {r['run_s']:>8.2f} "
        f"{r['compile_s']:>9.1f}"
    )


def format_table(result: dict) -> str:
    env = result["environment"]
    lines = [f"# {env['date']}  {env['device']}  commit {env['commit']}", HEADER]
    lines += [format_row(r) for r in result["rows"]]
    lines.append(f"wall time {result.get('wall_s', 0):.0f} s")
    for robot, by_engine in result["ratios"].items():
        for engine, r in by_engine.items():
            lines.append(
                f"{robot}: {engine} {r['mjx_steps_per_s']:,.0f} steps/s (batch {r['mjx_batch']}) "
                f"/ native {r['native_steps_per_s']:,.0f} = {r['ratio']:.2f}x"
            )
    lines += [overhead_line(r) for r in result["rows"] if "overhead_share" in r]
    return "\n".join(lines)


def overhead_line(r: dict) -> str:
    """The row's share of a chunk's time spent outside bare physics, or why there is none."""
    head = f"{r['robot']} batch {r['batch']}: "
    if r["overhead_share"] >= 0:
        return head + (
            f"{100 * r['overhead_share']:.1f}% of a chunk's time is outside bare physics "
            f"({r['physics_only_s']:.2f} of {r['run_s']:.2f} s)"
        )
    # On a CPU MJX's solver exits early, so the open-loop steps' other contacts can cost more
    # than the learner's: a negative share would be noise read as a figure.
    return head + (
        f"bare physics took longer than the chunk ({r['physics_only_s']:.2f} against "
        f"{r['run_s']:.2f} s): its open-loop motor commands make other contacts, and this "
        "device's solver exits early, so no overhead share is measured here"
    )


def write(result: dict, path: str) -> None:
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
