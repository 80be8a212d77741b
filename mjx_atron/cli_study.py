"""The study subcommands of mjx-atron: `sweep`, `landscape` and `report` (parsing and calling)."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path

from mjx_atron.core.defaults import PERIOD_S
from mjx_atron.sim.engines import ENGINES
from mjx_atron.sim.presets import DEFAULT_PRESET, PRESETS

PACK_SIZE = 4  # robots per packed world by default (benchmarks/README.md has the measurements)
DRY_RUN_CELLS = 60  # a dry run lists the cells of a sweep of at most this many (--cells: all)


def add_study_commands(sub, positive, float_in) -> None:
    """Register the subcommands on the main parser's subparsers."""
    sweep = sub.add_parser("sweep", help="run a sweep file (a grid of robots and parameters)")
    sweep.add_argument("file", type=Path, help="a sweep .toml (docs/sweep-format.md; sweeps/)")
    sweep.add_argument("--out", type=Path, required=True, help="new folder for the results")
    add_output_options(sweep, positive)
    add_engine_options(sweep, positive)
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.add_argument(
        "--dry-run", action="store_true", help="check the file and print the cells; run nothing"
    )
    sweep.add_argument(
        "--estimate", action="store_true",
        help="with --dry-run: compile each batched program and time its first chunks on this "
        "device, and print how long the sweep would take here",
    )  # fmt: skip
    sweep.add_argument(
        "--cells", action="store_true",
        help=f"with --dry-run: list every cell, also of a sweep of more than {DRY_RUN_CELLS}",
    )  # fmt: skip
    sweep.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a key of the file (a [[grid]] key: in every grid), e.g. --set trials=5 "
        "--set robots=two-wheeler,walker --set minutes=10; checked as the file is",
    )  # fmt: skip
    sweep.add_argument(
        "--pack",
        nargs="?",
        const=PACK_SIZE,
        default=0,
        type=positive("pack", int, 64),
        metavar="N",
        help=f"run each physics preset's robots N at a time (default {PACK_SIZE}) in one world per "
        "trial: faster on a GPU for a few trials of many robots (docs/usage.md)",
    )

    export = sub.add_parser("export", help="a run or sweep folder as one tidy table (CSV, Parquet)")
    export.add_argument("folder", type=Path, help="a run or sweep folder")
    export.add_argument("--out", type=Path, required=True,
                        help="new .csv or .parquet file (Parquet needs pyarrow)")  # fmt: skip
    export.add_argument("--window-min", type=positive("window", float, 10**5), default=1.0,
                        help="minutes of periods a row averages")  # fmt: skip

    runs = sub.add_parser("runs", help="list the run and sweep folders under a folder")
    runs.add_argument("folder", type=Path, nargs="?", default=Path("runs"),
                      help="where to look (and up to 4 folders down)")  # fmt: skip

    land = sub.add_parser("landscape", help="velocity of every fixed controller of a robot")
    src = land.add_mutually_exclusive_group(required=True)
    src.add_argument("robot", nargs="?", help="a shipped robot name")
    src.add_argument("--morphology", type=Path, help="a morphology JSON file")
    land.add_argument("--disable", default="", help="modules to hold at home, e.g. y1,y2,y3,y4")
    land.add_argument("--physics", choices=list(PRESETS), default=DEFAULT_PRESET)
    land.add_argument(
        "--periods",
        type=positive("periods", int, 1000),
        default=3,
        help="periods per controller; the first is dropped (default 3)",
    )
    land.add_argument("--repeats", type=positive("repeats", int, 1000), default=2)
    land.add_argument(
        "--warmup",
        type=positive("warmup", int, 1000),
        default=0,
        help="periods of random controllers (each run its own) before each run's controller, so "
        "runs start from the poses a random robot reaches rather than the spawn pose (default: "
        "none)",
    )
    land.add_argument(
        "--limit",
        type=positive("limit", int, 10**8),
        default=729,
        help="enumerate when 3^k <= limit, else sample this many (default 729)",
    )
    land.add_argument(
        "--from-run",
        type=Path,
        action="append",
        default=[],
        help="a run or sweep folder: add every controller its trials ended on",
    )
    land.add_argument(
        "--tolerance",
        type=float_in("tolerance", 0.0, 1.0, False),
        default=0.10,
        help="optimal set: within this fraction of the best (default 0.10)",
    )
    land.add_argument("--seed", type=positive("seed", int, 2**31), default=1,
                      help="the headings' (and the sample's) random stream")  # fmt: skip
    land.add_argument(
        "--refine", type=positive("refine", int, 10**6), default=None, metavar="K",
        help="a second stage: run the K best controllers (and every --from-run one) again "
        "--refine-repeats times each, and cut the optimal set from those means",
    )  # fmt: skip
    land.add_argument("--refine-repeats", type=positive("refine repeats", int, 10**4),
                      default=10, help="runs of each controller in the second stage")  # fmt: skip
    add_engine_options(land, positive)
    land.add_argument("--out", type=Path, help="new folder (default landscape-ROBOT-PHYSICS)")
    land.add_argument(
        "--batch",
        type=positive("batch", int, 10**7),
        default=0,
        help="runs per compiled batch (default 64 on a CPU, 8192 on a GPU)",
    )
    land.add_argument(
        "--resume",
        action="store_true",
        help="continue the unfinished landscape in --out (from its landscape.partial.npz) with "
        "the options it was started with",
    )

    bench = sub.add_parser("bench", help="throughput: MJX on this device against native MuJoCo")
    bench.add_argument("--robots", default="two-wheeler,quadrupedal,walker,millipede-12")
    bench.add_argument("--batches", default="1,64,1024,4096", help="MJX batch sizes")
    bench.add_argument(
        "--periods", type=positive("periods", int, 1000), default=1,
        help="learning periods per timed chunk (default 1)",
    )  # fmt: skip
    bench.add_argument(
        "--period", type=positive("period", float, 600), default=PERIOD_S,
        help="learning period in seconds (default 7, the paper's)",
    )  # fmt: skip
    bench.add_argument(
        "--native-batch",
        type=int,
        default=256,
        help="trials for native MuJoCo on all host cores (0: skip)",
    )
    bench.add_argument(
        "--cpu-batch", type=int, default=0, help="also MJX on the CPU at this batch (0: skip)"
    )
    bench.add_argument("--physics", choices=list(PRESETS), default=DEFAULT_PRESET)
    bench.add_argument(
        "--engine", default=None, metavar="LIST",
        help="MJX engines to time, e.g. jax,warp (default: every engine this machine runs)",
    )  # fmt: skip
    bench.add_argument(
        "--overhead-at", type=int, default=0, metavar="BATCH",
        help="at this MJX batch also time the bare physics: the share spent around it (0: skip)",
    )  # fmt: skip
    bench.add_argument(
        "--timeout", type=positive("timeout", float, 1e5), default=900.0,
        help="seconds per robot before it is skipped (default 900)",
    )  # fmt: skip
    bench.add_argument("--out", type=Path, help="JSON file to write (a table goes to stdout)")

    rep = sub.add_parser("report", help="convergence report of a sweep or run folder")
    rep.add_argument("folder", type=Path,
                     help="a sweep folder, or a run folder (reported as its one cell; its "
                          "landscape goes in FOLDER/landscapes)")  # fmt: skip
    rep.add_argument("--out", type=Path, help="new folder for the report (default FOLDER/report)")
    rep.add_argument(
        "--landscape-limit",
        type=positive("landscape limit", int, 10**8),
        default=729,
        metavar="N",
        help="ground truth: enumerate a robot's controllers when 3^k <= N, else sample N plus "
        "those trials ended on (default 729; on a GPU 6561 enumerates the quadrupedal's); a "
        "landscape cached with other settings is read, and the report says how it differs",
    )
    rep.add_argument(
        "--landscape-repeats",
        type=positive("landscape repeats", int, 1000),
        default=2,
        metavar="N",
        help="ground truth: runs of every controller, each from a random heading (default 2); "
        "only landscapes not cached yet are computed",
    )
    rep.add_argument(
        "--refine", type=positive("refine", int, 10**6), default=None, metavar="K",
        help="ground truth's second stage: run the screen's best K controllers and every one a "
        "trial ended on --refine-repeats times each, and cut the optimal set from those means "
        "(default: the sweep file's `refine`, none if it has none); cached beside the landscape",
    )  # fmt: skip
    rep.add_argument("--refine-repeats", type=positive("refine repeats", int, 10**4),
                     default=None, metavar="R",
                     help="runs of each controller in the second stage (default: the sweep "
                          "file's `refine_repeats`, else 10)")  # fmt: skip
    rep.add_argument("--gallery", action="store_true",
                     help="in a report of many robots (section 15): render a GIF of the best "
                          "trial of the robots at each end of the ranking")  # fmt: skip
    rep.add_argument(
        "--landscapes-only",
        action="store_true",
        help="only compute the ground truth of every group in the folder's sweep file (run yet "
        "or not) into FOLDER/landscapes, for the report to read later (of a robot with more "
        "controllers than --landscape-limit, its sample: the report adds the controllers its "
        "trials end on); no report is written",
    )
    rep.add_argument(
        "--group",
        action="append",
        metavar="ROBOT__PHYSICS",
        help="with --landscapes-only: only this group's ground truth (repeatable), e.g. to give "
        "each CPU core a process of its own",
    )
    add_engine_options(rep, positive, budgets=False)


def add_engine_options(p, positive, budgets: bool = True) -> None:
    """--engine (and warp's --max-contacts/--max-rows): the MJX implementation of the physics."""
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default=None,
        help="physics engine: MJX's jax implementation or MuJoCo Warp (default: warp on a CUDA "
        "GPU with warp-lang installed, else jax)",
    )
    if budgets:
        p.add_argument(
            "--max-contacts", type=positive("max-contacts", int, 10**7), default=0, metavar="N",
            help="warp: contacts one world may hold (default: 4 per hemisphere)",
        )  # fmt: skip
        p.add_argument(
            "--max-rows", type=positive("max-rows", int, 10**7), default=0, metavar="N",
            help="warp: constraint rows one world may hold (default: 4 per contact)",
        )  # fmt: skip


def resolve_engine(name: str | None) -> str:
    """The engine a command uses: `name`, or this machine's default (imports jax)."""
    from mjx_atron.sim.physics import resolve

    return resolve(name)


def add_output_options(p, positive) -> None:
    """--resume, --force and --lanes, shared by `run` and `sweep`."""
    what = p.add_mutually_exclusive_group()
    what.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run in --out from its last complete chunk",
    )
    what.add_argument(
        "--force", action="store_true", help="delete an existing --out folder of ours first"
    )
    p.add_argument(
        "--lanes",
        type=positive("lanes", int, 1 << 20),
        default=0,
        help="trials per compiled block (default: 8 on a CPU, sized to the trials on a GPU)",
    )
    many = p.add_argument_group(
        "several processes or hosts (jax.distributed; the same command on each, --out on a file "
        "system they all see)"
    )
    many.add_argument("--coordinator", metavar="HOST:PORT", help="address of process 0")
    many.add_argument(
        "--processes", type=positive("processes", int, 1 << 16), default=1,
        help="number of processes in all (default 1)",
    )  # fmt: skip
    many.add_argument(
        "--process-id", type=int, default=0, metavar="I", help="this process, 0 .. processes-1"
    )


def join_cluster(args, usage_error) -> None:
    """Join the jax.distributed cluster that --coordinator/--processes/--process-id name (before
    jax is used), and wait for every process, so none writes before all have checked --out.
    """
    from mjx_atron.batch import cluster as distributed

    if args.processes == 1 and args.coordinator is None:
        if args.process_id != 0:
            raise usage_error("--process-id needs --processes N and --coordinator HOST:PORT")
        scheduler = distributed.scheduler_job()
        if scheduler is None:
            return
        try:  # jax.distributed's own cluster detection finds count, id and coordinator
            distributed.initialize(None)
        except Exception as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise usage_error(f"cannot join the {scheduler} job's cluster: {first}") from None
        distributed.barrier("joined")
        return
    if args.coordinator is None or ":" not in args.coordinator:
        raise usage_error("--processes N needs --coordinator HOST:PORT (the address of process 0)")
    if not 0 <= args.process_id < args.processes:
        raise usage_error(f"--process-id must be 0 .. {args.processes - 1}, not {args.process_id}")
    try:
        distributed.initialize(
            distributed.Cluster(args.coordinator, args.processes, args.process_id)
        )
    except Exception as e:  # jax reports an unreachable coordinator as a RuntimeError/XlaError
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise usage_error(f"cannot join the cluster at {args.coordinator}: {first}") from None
    distributed.barrier("joined")


def prepare_output(args, usage_error) -> None:
    """After check_output (which refused an existing --out without --resume or --force): with
    --force delete it first, only if it is a run or sweep folder of ours (--resume is checked
    later). In a cluster every process checks, then process 0 alone deletes, and all wait for it.
    """
    from mjx_atron.batch import cluster as distributed

    out = args.out
    if args.resume and not out.exists() and distributed.is_leader():
        # (so that a job script can always pass --resume: the first attempt starts it)
        print(f"--resume: {out} does not exist yet; starting it", file=sys.stderr)
    if not out.exists() or args.resume:
        distributed.barrier("output checked")
        return
    from mjx_atron.study.results import unstarted_run_folder
    from mjx_atron.study.sweep import unstarted_sweep_folder

    ours = (
        (out / "run.json").is_file()
        or (out / "sweep.json").is_file()
        or unstarted_run_folder(out)
        or unstarted_sweep_folder(out)
    )  # (or killed early)
    if not out.is_dir() or not ours:
        raise usage_error(f"--force: {out} is not a run or sweep folder; not deleting it")
    distributed.barrier("output checked")
    if distributed.is_leader():
        shutil.rmtree(out)
    distributed.barrier("output cleared")


def check_output(args, usage_error) -> None:
    """Refuse an --out that exists without --resume or --force, or whose folder cannot take
    it: a check of files alone, which a command can make before it loads jax.
    """
    if not args.out.exists():
        can_write_into(args.out.parent, usage_error, made_if_missing=True)
    elif not (args.resume or args.force):
        raise usage_error(
            f"output folder {args.out} already exists; choose a new --out, or --resume / --force"
        )


def jax_ready() -> None:
    """configure() (batch/configure.py) for a command that runs jax or MJX, once its flags are
    checked: commands that only read or write files (robots, runs, export, ...) never load
    them, and a bad flag is a one-line error at once rather than after seconds of imports.
    """
    from mjx_atron.batch.configure import configure  # (it imports jax and MJX)

    configure()


def can_write_into(folder: Path, usage_error, made_if_missing: bool = False) -> None:
    """Refuse, before any work, an output whose folder is a file, read-only, or missing (unless
    made_if_missing: an output folder's missing parents are made with it, as `runs/` of
    `--out runs/quick` on a fresh clone; then the nearest existing one must take writes).
    """
    folder = folder if str(folder) else Path(".")
    if made_if_missing:
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
    if not folder.is_dir():
        raise usage_error(f"folder {folder} does not exist" if not folder.exists()
                          else f"{folder} is a file, not a folder")  # fmt: skip
    probe = folder / f".mjx-atron-write-test-{os.getpid()}"
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as e:
        raise usage_error(f"cannot write into folder {folder}: {e.strerror}") from None


def cmd_sweep(args, usage_error) -> int:
    from mjx_atron.study.morphology_files import robots_summary
    from mjx_atron.study.spec import load_sweep, program_count

    sweep = load_sweep(args.file, args.set)
    for flag, given in (("--cells", args.cells), ("--estimate", args.estimate)):
        if given and not args.dry_run:
            raise usage_error(f"{flag} goes with --dry-run")
    if args.estimate and (args.processes > 1 or args.coordinator):
        raise usage_error("--estimate times one process on this machine; leave out --processes")
    if args.dry_run:
        listed = args.cells or len(sweep.cells) <= DRY_RUN_CELLS
        for c in sweep.cells if listed else ():
            print(
                f"cell {c.index:>3}: {c.robot} {c.physics} {c.strategy} alpha {c.alpha:g} "
                f"epsilon {c.epsilon:g}{c.extras_text().replace('/', ', ')} x{c.trials}"
            )
        if len(sweep.morphologies) > 1:
            print(robots_summary(sweep.morphologies.values()))
        programs = program_count(sweep, args.pack)
        print(
            f"{len(sweep.cells)} cells, {sweep.n_trials} trials, {sweep.trial_hours():.1f} "
            f"trial-hours in {programs} batched programs"
            + ("" if listed else " (--cells lists the cells)")
        )
        if args.out.exists():
            from mjx_atron.study.sweep import resume_preview  # (it imports MJX: only here)

            print("\n".join(resume_preview(args.out, sweep, args.file.read_text())))
            if args.force:
                print(f"--force would delete {args.out} first and run everything (a dry run "
                      "deletes nothing)")  # fmt: skip
        elif args.resume:
            print(f"--resume: {args.out} does not exist yet; a resume would start it")
        if args.estimate:
            jax_ready()
            return print_estimate(sweep_as_run(args, sweep), args.lanes, args.pack)
        else:
            print("--estimate measures how long it would take on this device (it compiles and "
                  "times each program)")  # fmt: skip
        return 0
    if args.pack and args.processes > 1:
        raise usage_error("--pack runs in one process; leave out --processes")
    check_output(args, usage_error)  # (before jax loads; prepare_output acts on it)
    jax_ready()
    from mjx_atron.study.sweep import execute_sweep

    join_cluster(args, usage_error)
    if args.pack:
        from mjx_atron.batch import cluster as distributed

        if distributed.process_count() > 1:  # (a scheduler's job of several tasks)
            raise usage_error("--pack runs in one process; run it as one task")
    prepare_output(args, usage_error)
    execute_sweep(
        sweep_as_run(args, sweep),
        args.out,
        args.file.read_text(),
        progress=not args.quiet,
        resume=args.resume,
        lanes=args.lanes,
        pack=args.pack,
        overrides=args.set,
    )
    return 0


def sweep_as_run(args, sweep):
    """The sweep with the command line's engine and warp budgets, as it runs (imports jax)."""
    budgets = {k: v for k, v in (("max_contacts", args.max_contacts),
                                 ("max_rows", args.max_rows)) if v}  # fmt: skip
    return dataclasses.replace(sweep, engine=resolve_engine(args.engine or sweep.engine),
                               **budgets)  # fmt: skip


def print_estimate(sweep, lanes: int, pack: int) -> int:
    """Time every program of the sweep here and print a line each as it is timed, then the sum;
    the exit code (a SIGTERM stops the estimate: nothing was written to resume).
    """
    from mjx_atron.batch import stopping
    from mjx_atron.batch.configure import cache_folder
    from mjx_atron.study.estimate import estimate_sweep

    def row(p):  # (the program's name last: a pack's names are long)
        print(f"{p.trials:>7} {p.lanes:>6} {p.timing.compile_s:>9.1f} "
              f"{p.s_per_simulated_minute:>9.2f} {p.total_s:>10.1f}  {p.name}",
              flush=True)  # fmt: skip

    print(f"{'trials':>7} {'lanes':>6} {'compile s':>9} {'s/sim min':>9} {'estimate s':>10}  "
          "program", flush=True)  # fmt: skip
    try:
        done = estimate_sweep(sweep, lanes, pack, row)
    except stopping.StopRequested:  # (the timed rounds run under run_blocks' SIGTERM rule)
        print("the estimate was stopped on request (SIGTERM); a dry run writes nothing",
              file=sys.stderr)  # fmt: skip
        return stopping.EXIT_CODE
    n = len(done.programs)
    # the programs just compiled are in the cache now: a run here loads them
    cached = "; a run here compiles faster (they are cached now)" if cache_folder() else ""
    print(
        f"estimated total {done.total_s:,.1f} s ({done.total_s / 3600:.2f} h) for {n} "
        f"program{'s' * (n != 1)} on {done.device}, {sweep.engine} engine (measured in "
        f"{done.measured_s:.0f} s: each program compiled, its first chunks run{cached})"
    )
    return 0


def _final_controllers(folder: Path) -> list[str]:
    """Letters of the preferred controller every trial of a run or sweep folder ended on."""
    import numpy as np

    from mjx_atron.analysis.stats import controller_codes
    from mjx_atron.sim.actions import code_to_letters
    from mjx_atron.sim.morphology import parse_morphology
    from mjx_atron.study.results import SweepResults, load_run

    loaded = load_run(folder)
    runs = loaded.runs.values() if isinstance(loaded, SweepResults) else [loaded]
    out = []
    for run in runs:
        active = parse_morphology(run.meta["config"]["morphology"]).active
        codes = controller_codes(run.q[:, -1:], active)[:, -1]
        out += list(np.atleast_1d(code_to_letters(codes, int(active.sum()))))
    return out


def cmd_landscape(args, usage_error, morphology_of) -> int:
    jax_ready()
    from mjx_atron.sim.actions import code_to_letters
    from mjx_atron.study.landscape import (
        PARTIAL,
        CheckpointError,
        checkpoint_files,
        compute_landscape,
        write_landscape,
    )
    from mjx_atron.study.results import create_run_folder

    morph = morphology_of(args)
    if args.disable:
        morph = morph.with_disabled([n.strip() for n in args.disable.split(",") if n.strip()])
    if not morph.active.any():
        raise usage_error(f"robot {morph.name!r} has no active module")
    out = args.out or Path(f"landscape-{morph.name}-{args.physics}")
    if not out.exists():
        can_write_into(out.parent, usage_error, made_if_missing=True)
    partial = out / PARTIAL
    if args.resume and not partial.is_file():
        raise usage_error(f"--resume: {out} holds no unfinished landscape ({PARTIAL})")
    if not args.resume and partial.is_file():
        raise usage_error(f"output folder {out} already exists; choose a new --out; add "
                          "--resume to continue its unfinished landscape")  # fmt: skip
    extra = []
    for folder in args.from_run:
        ends = _final_controllers(folder)
        k = int(morph.active.sum())
        extra += [e for e in ends if len(e) == k]
    k = int(morph.active.sum())
    space = 3**k
    how = "all" if space <= args.limit else f"a sample of {args.limit} (plus {len(extra)} ended on)"
    if not args.resume:
        create_run_folder(out, allow_empty=True)  # (an empty one: killed before its checkpoint)
    print(
        f"{morph.name}: {k} active modules, {space:,} controllers; evaluating {how}, "
        f"{args.repeats} repeats x {args.periods} periods"
        + (f" after {args.warmup} periods of random controllers" if args.warmup else "")
        + f", {args.physics} physics ..."
    )
    from mjx_atron.core.trial import TrialConfig

    config = TrialConfig(engine=resolve_engine(args.engine), contacts=args.max_contacts,
                         rows=args.max_rows)  # fmt: skip
    try:
        land = compute_landscape(
            morph,
            args.physics,
            args.periods,
            args.repeats,
            args.limit,
            extra,
            args.tolerance,
            batch=args.batch,
            seed=args.seed,
            checkpoint=partial,
            log=lambda line: print(line, flush=True),
            warmup=args.warmup,
            config=config,
            refine_top=args.refine or 0,
            refine_repeats=args.refine_repeats,
        )
    except CheckpointError as e:
        raise usage_error(f"{e}; rerun with those options or choose a new --out") from None
    write_landscape(land, morph, out)
    for f in checkpoint_files(partial):
        f.unlink(missing_ok=True)
    order = land.order()
    print(f"{'controller':<14} {'velocity m/s':>12} {'sd':>8}  optimal")
    for i in order[:10]:
        print(
            f"{land.controllers[i]:<14} {land.mean_velocity[i]:12.4f} {land.std_velocity[i]:8.4f}"
            f"  {'*' if land.optimal[i] else ''}"
        )
    r = land.refinement
    if r is not None:
        names = code_to_letters(r.codes, k).tolist()
        ties = [n for n, t in zip(names, r.tied, strict=True) if t]
        print(f"second stage, {len(r.codes)} controllers x {r.runs} runs: best {names[0]} "
              f"{r.mean[0]:.4f} m/s (standard error {r.se[0]:.4f}); tied with it: "
              f"{', '.join(ties)}; the set's edge lies {r.edge_z:.1f} standard errors from the "
              "nearest controller")  # fmt: skip
    print(
        f"{int(land.optimal.sum())} controllers within {land.tolerance:.0%} of the best; "
        f"{'enumerated' if land.enumerated else 'sampled'}; {land.wall_s:.1f} s"
        f"{f' over {land.calls} calls' if land.calls > 1 else ''}; "
        f"wrote {out}/landscape.csv, landscape.png, landscape.json"
    )
    return 0


def cmd_bench(args, usage_error) -> int:
    jax_ready()
    from mjx_atron.sim.morphology import get_robot
    from mjx_atron.study import bench

    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    for r in robots:
        get_robot(r)  # unknown names: a one-line error before anything runs
    try:
        batches = [int(b) for b in args.batches.split(",")]
    except ValueError:
        raise usage_error(
            f"--batches must be integers, e.g. 1,64,1024, not {args.batches!r}"
        ) from None
    if not batches or min(batches) < 1:
        raise usage_error(f"--batches must be positive, not {args.batches!r}")
    if args.out is not None:
        if args.out.exists():
            raise usage_error(f"{args.out} already exists; choose a new --out")
        can_write_into(args.out.parent, usage_error)
    if args.engine is None:
        from mjx_atron.sim.physics import warp_available

        engines = ["jax", "warp"] if bench.on_gpu() and warp_available() else ["jax"]
    else:
        engines = [e.strip() for e in args.engine.split(",") if e.strip()]
        for e in engines:
            if e not in ENGINES:
                raise usage_error(f"--engine: unknown engine {e!r}; choose from "
                                  f"{', '.join(ENGINES)}")  # fmt: skip
            resolve_engine(e)
    print(bench.HEADER, flush=True)
    result = bench.run_bench(
        robots,
        batches,
        args.physics,
        args.periods,
        args.native_batch,
        period_s=args.period,
        cpu_batch=args.cpu_batch,
        timeout_s=args.timeout,
        log=lambda line: print(line, flush=True),
        overhead_batch=args.overhead_at,
        engines=engines,
        on_row=None if args.out is None else lambda partial: bench.write(partial, args.out),
    )
    print(bench.format_table(result).split("\n", 2 + len(result["rows"]))[-1])
    if args.out is not None:
        bench.write(result, args.out)
        print(f"wrote {args.out}")
    return 0


def cmd_export(args, usage_error) -> int:
    suffix = args.out.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise usage_error(f"export: --out must end in .csv or .parquet, not {args.out.name}")
    if args.out.exists():
        raise usage_error(f"{args.out} already exists; choose a new --out")
    can_write_into(args.out.parent, usage_error)
    if not args.folder.is_dir():
        raise usage_error(f"{args.folder} is not a folder (give a run or sweep folder)")
    from mjx_atron.analysis.export import tidy_rows, write_csv, write_parquet

    rows = tidy_rows(args.folder, args.window_min)
    if suffix == ".csv":
        write_csv(rows, args.out)
    else:
        try:
            write_parquet(rows, args.out)
        except ImportError:
            raise usage_error("export: Parquet needs pyarrow (pip install pyarrow); or write a "
                              ".csv") from None  # fmt: skip
    print(f"wrote {args.out}: {len(rows)} rows")
    return 0


def cmd_runs(args, usage_error) -> int:
    from mjx_atron.study.catalog import describe, find_runs

    if not args.folder.is_dir():
        raise usage_error(f"{args.folder} is not a folder")
    print("\n".join(describe(find_runs(args.folder), args.folder)))
    return 0


def cmd_report(args, usage_error) -> int:
    jax_ready()
    from mjx_atron.analysis.report import write_report
    from mjx_atron.study.ground_truth import prepare_landscapes

    if args.group and not args.landscapes_only:
        raise usage_error("--group needs --landscapes-only (a report covers every group)")
    if args.landscapes_only:
        if args.out:
            raise usage_error("--landscapes-only writes no report: leave out --out")
        lines = prepare_landscapes(
            args.folder,
            landscape_limit=args.landscape_limit,
            landscape_repeats=args.landscape_repeats,
            groups=args.group,
            engine=resolve_engine(args.engine),
            refine=args.refine,
            refine_repeats=args.refine_repeats,
        )
        print("\n".join(lines))
        return 0
    if not args.folder.is_dir():
        raise usage_error(f"{args.folder} is not a folder (give a sweep or run folder)")
    target = args.out or args.folder / "report"
    if not target.exists():
        can_write_into(target.parent, usage_error, made_if_missing=True)
    out = write_report(
        args.folder,
        args.out,
        landscape_limit=args.landscape_limit,
        landscape_repeats=args.landscape_repeats,
        engine=resolve_engine(args.engine),
        refine=args.refine,
        refine_repeats=args.refine_repeats,
        gallery=args.gallery,
    )
    print(f"wrote {out}/report.html, report.md, summary.json, summary.csv and figures")
    answer = json.loads((out / "summary.json").read_text()).get("answer", [])
    print("\n".join(answer))
    return 0


__all__ = [
    "can_write_into",
    "add_engine_options",
    "add_output_options",
    "resolve_engine",
    "join_cluster",
    "cmd_bench",
    "add_study_commands",
    "cmd_landscape",
    "cmd_report",
    "cmd_runs",
    "cmd_export",
    "cmd_sweep",
    "prepare_output",
]
