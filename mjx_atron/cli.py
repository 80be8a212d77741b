"""The mjx-atron command line: it parses, checks, and calls the library."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from pathlib import Path

from mjx_atron.batch import stopping
from mjx_atron.batch.provenance import __version__
from mjx_atron.cli_study import (
    add_engine_options,
    add_output_options,
    add_study_commands,
    can_write_into,
    check_output,
    cmd_bench,
    cmd_export,
    cmd_landscape,
    cmd_report,
    cmd_runs,
    cmd_sweep,
    jax_ready,
    join_cluster,
    prepare_output,
    resolve_engine,
)
from mjx_atron.core import faults, strategies
from mjx_atron.core.defaults import (
    INITIAL_PHASES,
    MAX_SPAN_S,
    PERIOD_S,
    REWARD,
    REWARD_MODES,
    REWARD_UNITS,
    SETTLE_S,
)
from mjx_atron.core.strategies import DEFAULT_STRATEGY, PARAMETERS, STRATEGIES
from mjx_atron.sim.engines import ENGINES
from mjx_atron.sim.morphology import MAX_MODULES
from mjx_atron.sim.presets import DEFAULT_PRESET, PRESETS

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


class HelpWithDefaults(argparse.HelpFormatter):
    """Every option's help line ends with its default, where it has one and does not say it."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        quiet = (d is None or d is False or d is argparse.SUPPRESS or d == []
                 or not action.option_strings)  # fmt: skip
        if quiet or "default" in text or "%(default)" in text:
            return text
        return f"{text} (default: %(default)s)" if text else "(default: %(default)s)"


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpWithDefaults)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _float_in(name: str, lo: float, hi: float, lo_open: bool):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, not {text!r}") from None
        ok = (lo < v if lo_open else lo <= v) and v <= hi and math.isfinite(v)
        if not ok:
            interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
            raise argparse.ArgumentTypeError(f"{name} must be in {interval}, not {text}")
        return v

    return parse


def _parameter(name: str):
    """An argparse type for ALPHA or EPSILON: the strategies registry's range check."""

    def parse(text: str) -> float:
        try:
            return strategies.check(name, text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    return parse


def _positive(name: str, kind=float, maximum=None):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, not {text!r}") from None
        too_big = maximum is not None and v > maximum
        if too_big or not (v > 0 and math.isfinite(v)):
            limit = f" and at most {maximum}" if maximum is not None else ""
            raise argparse.ArgumentTypeError(f"{name} must be > 0{limit}, not {text}")
        return v

    return parse


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed must be an integer, not {text!r}") from None
    if not 0 <= v < 2**32:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2^32), not {text}")
    return v


def _q_init(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.replace(",", " ").split())
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"q-init must be three numbers for HomeStop,RightRotate,LeftRotate, not {text!r}"
        )
    return values


def _module_range(text: str) -> tuple[int, int]:
    """`A-B` (or `N`): the fewest and most modules of a random robot."""
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) <= 2 else (0, -1)
    except ValueError:
        lo, hi = 0, -1
    if not 1 <= lo <= hi <= MAX_MODULES:
        raise argparse.ArgumentTypeError(
            f"modules must be A-B with 1 <= A <= B <= {MAX_MODULES} (or one number), not {text!r}"
        )
    return lo, hi


def _fault(text: str) -> faults.Fault:
    try:
        return faults.parse_fault(text)
    except faults.FaultError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _at_least_zero(name: str, maximum: float):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, not {text!r}") from None
        if not (0 <= v <= maximum and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} must be in [0, {maximum:g}], not {text}")
        return v

    return parse


def _add_fault_options(run) -> None:
    """`run`'s faults and the physical robots' reward path (faults.py, reward_path.py)."""
    run.add_argument(
        "--fault", type=_fault, action="append", default=[], metavar=faults.SYNTAX,
        help="a module fault, repeatable: KIND held (at home), limp (no torque), stuck (at "
        "ANGLE degrees from home), reset (Q forgotten at START; no DURATION) or reward-lost; "
        "START and DURATION in seconds from the first period, e.g. wheel1:held:60:30",
    )  # fmt: skip
    run.add_argument("--reward-delay", type=_at_least_zero("reward-delay", 60), default=0.0,
                     metavar="SECONDS",
                     help="the reward passes module to module, this long a hop (the ATRON "
                     "robots: 0.1); 0: every module hears it at once")  # fmt: skip
    run.add_argument("--reward-noise", type=_at_least_zero("reward-noise", 100), default=0.0,
                     metavar="METRES", help="sd of the tracker's error in a period's reward")
    run.add_argument("--reward-from", metavar="MODULE",
                     help="the module the tracker's reward reaches first (default: the first)")


def build_parser() -> Parser:
    p = Parser(prog="mjx-atron", description=__doc__)
    p.add_argument("--version", action="version", version=f"mjx-atron {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    run = sub.add_parser("run", help="run learning trials of one robot")
    src = run.add_mutually_exclusive_group(required=True)
    src.add_argument("--robot", help="a shipped robot (see `mjx-atron robots`)")
    src.add_argument("--morphology", type=Path, help="a morphology JSON file")
    run.add_argument("--trials", type=_positive("trials", int, 1_000_000), default=10,
                     help="trials of the robot, all in one batched program")  # fmt: skip
    run.add_argument("--minutes", type=_positive("minutes", float, 100_000), default=60.0,
                     help="simulated minutes of every trial (whole periods)")  # fmt: skip
    run.add_argument(
        "--strategy", choices=list(STRATEGIES), default=DEFAULT_STRATEGY,
        help="; ".join(f"{s.name}: {s.description}" for s in STRATEGIES.values()),
    )  # fmt: skip
    run.add_argument("--alpha", type=_parameter("alpha"), default=PARAMETERS["alpha"].default,
                     help="ALPHA, the learning rate of the moving average, in (0, 1]")  # fmt: skip
    run.add_argument("--epsilon", type=_parameter("epsilon"),
                     default=PARAMETERS["epsilon"].default,
                     help="EPSILON, the chance to explore a random action, in [0, 1]")  # fmt: skip
    run.add_argument("--seed", type=_seed, default=0,
                     help="root seed (a trial's stream: it and the trial's identity)")  # fmt: skip
    presets = "; ".join(f"{p.name}: {p.description}" for p in PRESETS.values())
    run.add_argument("--physics", choices=list(PRESETS), default=DEFAULT_PRESET, help=presets)
    run.add_argument(
        "--period",
        type=_positive("period", float, MAX_SPAN_S),
        default=PERIOD_S,
        help="learning period in seconds",
    )
    run.add_argument("--settle", type=_at_least_zero("settle", MAX_SPAN_S), default=SETTLE_S,
                     metavar="SECONDS", help="seconds the robot settles on the ground, every "
                     "module at home, before the first period (a sweep file's settle_s; "
                     f"default {SETTLE_S:g})")  # fmt: skip
    run.add_argument(
        "--reward",
        choices=REWARD_MODES,
        default=REWARD,
        help="distance of the centre of mass: 3-D (as in 2008) or horizontal",
    )
    run.add_argument(
        "--q-init",
        type=_q_init,
        default=None,
        help="explicit initial Q for every module, e.g. 0.1,0,0 (skips the initial phase)",
    )
    run.add_argument(
        "--initial-phase",
        choices=INITIAL_PHASES,
        default="forced",
        help="forced: every action once in a random order first (the paper's text); untried: "
        "as the 2008 code, untried actions look best and exploration may fire",
    )
    run.add_argument(
        "--reward-unit",
        choices=REWARD_UNITS,
        default="m",
        help="what the learner learns from: metres a period, or m/s (the unit of the paper's "
        "Q0 = 0.1,0,0)",
    )
    run.add_argument(
        "--chunk",
        type=_positive("chunk", int, 100_000),
        default=16,
        help="periods per compiled chunk (progress and checkpoint granularity)",
    )
    _add_fault_options(run)
    run.add_argument("--out", type=Path, required=True, help="new folder for the results")
    run.add_argument("--self-collision", action="store_true",
                     help="hemispheres that can reach each other collide (as a morphology's "
                     '"self_collision": true; docs/model.md)')  # fmt: skip
    add_output_options(run, _positive)
    add_engine_options(run, _positive)
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    sub.add_parser("robots", help="list the shipped robots")

    morphs = sub.add_parser("morphologies", help="make morphology files")
    what = morphs.add_subparsers(dest="action", required=True, parser_class=Parser)
    rnd = what.add_parser(
        "random", help="random lattice robots, each valid and distinct up to rotations and "
        "reflections, named by their structure digest (self-collision on)",
    )  # fmt: skip
    rnd.add_argument(
        "--count", type=_positive("count", int, 100_000), required=True,
        help="robots to write (new ones: a robot already in --out is skipped)",
    )  # fmt: skip
    rnd.add_argument(
        "--modules", type=_module_range, required=True,
        help="A-B: each robot's module count, drawn uniformly from A to B",
    )  # fmt: skip
    rnd.add_argument(
        "--seed", type=_seed, default=0,
        help="random seed (the same seed into an empty folder: the same files)",
    )  # fmt: skip
    rnd.add_argument(
        "--out", type=Path, required=True,
        help="folder for the files (made if missing; files in it are kept)",
    )  # fmt: skip
    rnd.add_argument(
        "--disabled-share", type=_float_in("disabled-share", 0.0, 1.0, False), default=0.0,
        help="share of each robot's modules disabled, held at home (round(share * modules), "
        "leaving at least one active)",
    )  # fmt: skip
    rnd.add_argument(
        "--floor-modules", type=_positive("floor-modules", int, MAX_MODULES), default=1,
        help="modules that must touch the floor after the 2 s settle (spawned as assembled, "
        "joints held at home; C MuJoCo)",
    )  # fmt: skip
    rnd.add_argument("--quiet", action="store_true", help="no progress bar")

    show = sub.add_parser("show", help="draw a robot as assembled, or export its model")
    show_src = show.add_mutually_exclusive_group(required=True)
    show_src.add_argument("robot", nargs="?", help="a shipped robot name")
    show_src.add_argument("--morphology", type=Path, help="a morphology JSON file")
    show.add_argument("--out", type=Path, help="PNG file to write")
    show.add_argument("--mjcf", type=Path, help="MJCF XML file to write")
    show.add_argument("--physics", choices=list(PRESETS), default=DEFAULT_PRESET)
    show.add_argument("--self-collision", action="store_true",
                      help="with the self-collision pairs (--mjcf shows them)")  # fmt: skip
    show.add_argument("--size", default="960x720", help="picture size WxH (default 960x720)")

    record = sub.add_parser("record", help="write an MCAP recording of a robot for Foxglove")
    _add_clip_arguments(record, fps=30)
    record.add_argument("--out", type=Path, required=True, help="new .mcap file to write")

    render = sub.add_parser("render", help="render a video (.mp4, .gif) or picture (.png)")
    _add_clip_arguments(render, fps=20)
    render.add_argument("--size", help="frame size WxH (default 480x360 for GIF, else 640x480)")
    render.add_argument("--out", type=Path, required=True, help="new .mp4, .gif or .png file")
    add_study_commands(sub, _positive, _float_in)
    return p


def _add_clip_arguments(p, fps: int) -> None:
    """The options `record` and `render` share: what to replay and for how long."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--robot", help="a shipped robot (not needed with --run)")
    src.add_argument("--morphology", type=Path, help="a morphology JSON file")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--run", type=Path, help="a run folder: replay one of its trials")
    mode.add_argument(
        "--controller",
        help="one letter a module, held every period: S HomeStop, R RightRotate, L LeftRotate",
    )
    p.add_argument("--trial", type=int, default=None, help="trial index in --run (default 0)")
    p.add_argument(
        "--exact",
        action="store_true",
        help="with --run: re-run the trial's own MJX physics (bit-identical motion; slower) "
        "instead of re-simulating its actions in C MuJoCo",
    )
    p.add_argument(
        "--minutes",
        type=_positive("minutes", float, 100_000),
        default=None,
        help="how long (default: all of --run; 1 minute of --controller)",
    )
    p.add_argument("--physics", choices=list(PRESETS), default=None)
    p.add_argument(
        "--period",
        type=_positive("period", float, MAX_SPAN_S),
        default=None,
        help="period in seconds with --controller (default 7; a run has its own)",
    )
    p.add_argument(
        "--fps",
        type=_positive("fps", float, 1000),
        default=float(fps),
        help=f"frames a second (default {fps})",
    )
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default=None,
        help="with --exact: the engine to re-run the trial with (default: the run's own)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _morphology(args, self_collision: bool = False):
    """The robot a command names (--robot or --morphology), self-collision on if asked."""
    from mjx_atron.sim.morphology import get_robot, load_morphology

    morph = load_morphology(args.morphology) if args.morphology else get_robot(args.robot)
    return dataclasses.replace(morph, self_collision=True) if self_collision else morph


def _new_file(path: Path) -> Path:
    """A file to write: refused before any work if it exists or its folder cannot take it."""
    if path.exists():
        raise UsageError(f"{path} already exists; choose a new file name")
    can_write_into(path.parent, UsageError)
    return path


def cmd_robots(args) -> int:
    from mjx_atron.sim.morphology import get_robot, robot_names

    print(f"{'robot':<16} {'modules':>7} {'active':>6}  description")
    for name in robot_names():
        m = get_robot(name)
        print(f"{name:<16} {m.n_modules:>7} {int(m.active.sum()):>6}  {m.description}")
    print("millipede-N (N = 1..12) is generated on demand: 5 N modules.")
    return 0


def cmd_morphologies(args) -> int:
    """`morphologies random`: draw the robots, then write them; nothing is written on error."""
    lo, hi = args.modules
    if args.floor_modules > hi:
        raise UsageError(f"morphologies random: --floor-modules {args.floor_modules} is more "
                         f"than the most modules ({hi})")  # fmt: skip
    out = args.out
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} is a file, not a folder")
    can_write_into(out if out.exists() else out.parent, UsageError, made_if_missing=True)
    from mjx_atron.sim.random_morphology import GenerationError, RandomRobots
    from mjx_atron.study.progress import Bar

    taken = {p.stem for p in out.glob("*.json")} if out.is_dir() else set()
    robots = RandomRobots(args.count, (lo, hi), args.seed, args.disabled_share, args.floor_modules)
    bar = Bar(args.count, not args.quiet, "drawing robots", unit="robot")
    try:
        found = robots.generate(taken, progress=lambda: bar.update(1, ""))
    except GenerationError as e:
        raise UsageError(f"morphologies random: {e}") from None
    finally:
        bar.close()
    out.mkdir(parents=True, exist_ok=True)
    for morph in found:
        with open(out / f"{morph.name}.json", "x", encoding="utf-8") as f:  # never overwrites
            f.write(morph.to_json())
    skipped = f", {robots.duplicates} duplicates skipped" if robots.duplicates else ""
    floor = (f", {robots.off_floor} with fewer than {args.floor_modules} modules on the floor"
             if robots.off_floor else "")  # fmt: skip
    print(f"wrote {len(found)} robots of {lo}-{hi} modules to {out} ({robots.draws} draws"
          f"{skipped}{floor})")  # fmt: skip
    return 0


def cmd_show(args) -> int:
    if not args.out and not args.mjcf:
        raise UsageError("show: give --out FILE.png and/or --mjcf FILE.xml")
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
        assert 16 <= w <= 4096 and 16 <= h <= 4096
    except (ValueError, AssertionError):
        raise UsageError(
            f"show: --size must be WxH in pixels, e.g. 960x720, not {args.size!r}"
        ) from None
    out = _new_file(args.out) if args.out else None
    mjcf = _new_file(args.mjcf) if args.mjcf else None
    if out and out.suffix.lower() != ".png":
        raise UsageError(f"show: --out must end in .png, not {out.name}")
    from mjx_atron.sim.model import build_robot

    robot = build_robot(_morphology(args, args.self_collision), args.physics)
    if mjcf:
        mjcf.write_text(robot.mjcf)
        print(f"wrote {mjcf}")
    if out:
        from mjx_atron.viz.render import render_robot_png

        render_robot_png(robot, out, width=w, height=h)
        print(f"wrote {out}")
    return 0


def cmd_run(args) -> int:
    morph = _morphology(args, args.self_collision)
    check_output(args, UsageError)  # (before jax loads; prepare_output acts on it)
    jax_ready()
    from mjx_atron.study.run import execute_run
    from mjx_atron.study.spec import RunRequest

    join_cluster(args, UsageError)
    prepare_output(args, UsageError)
    request = RunRequest(
        morph=morph,
        trials=args.trials,
        minutes=args.minutes,
        strategy=args.strategy,
        alpha=args.alpha,
        epsilon=args.epsilon,
        seed=args.seed,
        physics=args.physics,
        period_s=args.period,
        settle_s=args.settle,
        reward=args.reward,
        q_init=args.q_init,
        initial_phase=args.initial_phase,
        reward_unit=args.reward_unit,
        chunk_periods=args.chunk,
        out=args.out,
        resume=args.resume,
        lanes=args.lanes,
        engine=resolve_engine(args.engine),
        contacts=args.max_contacts,
        rows=args.max_rows,
        faults=tuple(args.fault),
        reward_delay=args.reward_delay,
        reward_noise=args.reward_noise,
        reward_from=args.reward_from,
    )
    execute_run(request, progress=not args.quiet)
    return 0


def _clip(args):
    """The clip that `record` or `render` was asked for."""
    from mjx_atron.viz.record import controller_clip, run_clip

    morph = _morphology(args) if (args.robot or args.morphology) else None
    if args.run is not None:
        if args.period is not None:
            raise UsageError(f"{args.command}: --period comes from the run folder; leave it out")
        trial = 0 if args.trial is None else args.trial
        if args.engine is not None and not args.exact:
            raise UsageError(f"{args.command}: --engine goes with --exact (C MuJoCo replays "
                             "otherwise)")  # fmt: skip
        engine = resolve_engine(args.engine) if args.engine else None
        return run_clip(args.run, trial, args.minutes, morph, args.physics, exact=args.exact,
                        engine=engine)  # fmt: skip
    if args.exact:
        raise UsageError(f"{args.command}: --exact replays a --run trial; not for --controller")
    if morph is None:
        raise UsageError(f"{args.command}: --controller needs --robot NAME or --morphology FILE")
    if args.trial is not None:
        raise UsageError(f"{args.command}: --trial goes with --run, not --controller")
    minutes = 1.0 if args.minutes is None else args.minutes
    period_s = PERIOD_S if args.period is None else args.period
    return controller_clip(morph, args.controller, minutes=minutes,
                           physics=args.physics or DEFAULT_PRESET, period_s=period_s)  # fmt: skip


def _note_whole_periods(args, clip) -> None:
    """On stderr, once every input is checked: a --controller clip's --minutes that is not a
    whole number of periods, and the whole periods it plays instead.
    """
    if args.run is not None:
        return
    minutes = 1.0 if args.minutes is None else args.minutes
    period_s = clip.config.period_s
    if abs(clip.n_periods * period_s - minutes * 60.0) > 1e-6:
        print(f"{args.command}: --minutes {minutes:g} is {minutes * 60.0 / period_s:.2f} periods "
              f"of {period_s:g} s; {clip.n_periods} whole "
              f"period{'s' if clip.n_periods != 1 else ''} ({clip.n_periods * period_s:g} s)",
              file=sys.stderr)  # fmt: skip


def cmd_record(args) -> int:
    jax_ready()
    from mjx_atron.viz.record import ClipError, check_fps, write_mcap

    out = _new_file(args.out)
    if out.suffix.lower() != ".mcap":
        raise UsageError(f"record: --out must end in .mcap, not {out.name}")
    try:
        clip = _clip(args)
        check_fps(clip, args.fps)
    except ClipError as e:
        raise UsageError(f"record: {e}") from None
    _note_whole_periods(args, clip)
    from mjx_atron.study.progress import Bar

    bar = Bar(clip.n_periods, not args.quiet, f"recording {clip.morph.name}")
    try:
        n = write_mcap(clip, out, fps=args.fps, progress=lambda k: bar.update(1, ""))
    finally:
        bar.close()
    periods = f"{clip.n_periods} period{'s' if clip.n_periods != 1 else ''}"
    print(
        f"wrote {out}: {clip.source}, {periods} of {clip.config.period_s:g} s "
        f"({clip.physics} physics), {n} frames at {args.fps:g} fps"
    )
    return 0


def cmd_render(args) -> int:
    jax_ready()
    from mjx_atron.viz.record import ClipError, check_fps
    from mjx_atron.viz.video import DEFAULT_SIZE, check_render, render_clip

    out = _new_file(args.out)
    suffix = out.suffix.lower()
    if suffix not in DEFAULT_SIZE:
        raise UsageError(f"render: --out must end in .mp4, .gif or .png, not {out.name}")
    w, h = DEFAULT_SIZE[suffix]
    if args.size is not None:
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
            assert 16 <= w <= 4096 and 16 <= h <= 4096
        except (ValueError, AssertionError):
            raise UsageError(
                f"render: --size must be WxH in pixels, e.g. 640x480, not {args.size!r}"
            ) from None
    try:
        clip = _clip(args)
        check_fps(clip, args.fps)
        check_render(clip, out, args.fps, w, h)
        _note_whole_periods(args, clip)
        from mjx_atron.study.progress import Bar

        bar = Bar(clip.n_periods, not args.quiet, f"rendering {clip.morph.name}")
        try:
            n = render_clip(clip, out, args.fps, w, h, progress=lambda k: bar.update(1, ""))
        finally:
            bar.close()
    except ClipError as e:
        raise UsageError(f"render: {e}") from None
    what = "1 frame (the last)" if suffix == ".png" else f"{n} frames at {args.fps:g} fps"
    periods = f"{clip.n_periods} period{'s' if clip.n_periods != 1 else ''}"
    print(f"wrote {out}: {clip.source}, {periods}, {w}x{h}, {what}")
    return 0


COMMANDS = {
    "run": cmd_run,
    "robots": cmd_robots,
    "morphologies": cmd_morphologies,
    "show": cmd_show,
    "record": cmd_record,
    "render": cmd_render,
    "sweep": lambda args: cmd_sweep(args, UsageError),
    "landscape": lambda args: cmd_landscape(args, UsageError, _morphology),
    "report": lambda args: cmd_report(args, UsageError),
    "runs": lambda args: cmd_runs(args, UsageError),
    "export": lambda args: cmd_export(args, UsageError),
    "bench": lambda args: cmd_bench(args, UsageError),
}


DRAWING_COMMANDS = ("show", "render")


# The library's bad-input errors, by module: one of them can only be raised once its module is
# imported, so a bad flag is reported before jax, scipy and mujoco load (0.08 s, not 2.5).
USAGE_ERRORS = {
    "mjx_atron.sim.physics": "EngineError",
    "mjx_atron.sim.morphology": "MorphologyError",
    "mjx_atron.study.ground_truth": "ReportError",
    "mjx_atron.study.results": "RunFolderError",
    "mjx_atron.study.spec": "SweepError",
}


def usage_error_types() -> tuple[type[Exception], ...]:
    loaded = (getattr(sys.modules[m], name) for m, name in USAGE_ERRORS.items() if m in sys.modules)
    return (UsageError, *loaded)


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command in DRAWING_COMMANDS or getattr(args, "gallery", False):
            # offscreen OpenGL, chosen before mujoco is imported; other commands leave it alone,
            # so they run on hosts without EGL (mujoco imports its EGL bindings when asked to)
            os.environ.setdefault("MUJOCO_GL", "egl")
        return COMMANDS[args.command](args)
    except stopping.StopRequested as e:
        print(f"{e}; what was written so far is kept (continue with --resume)", file=sys.stderr)
        return stopping.EXIT_CODE
    except KeyboardInterrupt:
        print(
            "interrupted; what was written so far is kept (continue with --resume)", file=sys.stderr
        )
        return 130
    except OSError as e:  # a write or read the system refused: one line, no traceback
        where = f"{e.filename}: " if e.filename else ""
        print(f"error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:
        if not isinstance(e, usage_error_types()):
            raise
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
