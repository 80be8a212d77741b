"""Sweep files (TOML) and running them: robots x physics x strategies x ALPHA x EPSILON x seeds.

A sweep file:

    name = "quick"                 # required
    description = "..."            # optional
    minutes = 4                    # simulated minutes of every trial (required)
    seed = 0                       # root seed (default 0)
    period_s = 7.0                 # optional, default 7
    settle_s = 2.0                 # optional, default 2
    reward = "3d"                  # or "horizontal"
    chunk_periods = 16             # periods per compiled chunk
    engine = "warp"                # optional: "jax" or "warp" (default: warp on a CUDA GPU with
                                   # warp-lang, else jax; --engine overrides it)
    max_contacts = 0               # optional, warp: contacts a world may hold (0: from the model)
    max_rows = 0                   # optional, warp: constraint rows a world may hold

    [[grid]]                       # one or more grids; each is a full product
    robots = ["two-wheeler"]       # shipped names, millipede-N, or morphology files (relative to
                                   # the sweep file)
    physics = ["realistic"]        # default ["realistic"]
    strategies = ["random", "normal", "accelerated"]
    alpha = [0.1]                  # default [0.1]
    epsilon = [0.2]                # default [0.2]
    trials = 10                    # trials per cell
    q_init = [0.1, 0.0, 0.0]       # optional explicit initial Q
    disabled = ["y1", "y2"]        # optional: modules held at home; the robot becomes NAME-Kactive

Each (robot, physics) pair runs as one batched program holding all its cells and trials. A
cell is one (robot, physics, strategy, ALPHA, EPSILON, initial Q); its trials are numbered
0..trials-1 and draw their random streams from (seed, robot, cell, index) alone.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from mjx_atron.batch import stopping
from mjx_atron.core.defaults import ENGINES, PERIOD_S, REWARD, REWARD_MODES, SETTLE_S
from mjx_atron.sim.morphology import Morphology, MorphologyError, get_robot, load_morphology

FORMAT = "mjx-atron-sweep/1"
STRATEGIES = ("normal", "accelerated", "random")
PHYSICS = ("realistic", "ussr2008")
TOP_KEYS = {
    "name",
    "description",
    "minutes",
    "seed",
    "period_s",
    "settle_s",
    "reward",
    "chunk_periods",
    "engine",
    "max_contacts",
    "max_rows",
    "grid",
}
GRID_KEYS = {"robots", "physics", "strategies", "alpha", "epsilon", "trials", "q_init", "disabled"}
MAX_TRIALS = 10_000_000


class SweepError(ValueError):
    """An invalid sweep file; the message is one line."""


@dataclass(frozen=True)
class Cell:
    index: int
    robot: str
    physics: str
    strategy: str
    alpha: float
    epsilon: float
    q_init: tuple[float, float, float] | None
    trials: int

    @property
    def group(self) -> str:
        return f"{self.robot}__{self.physics}"


@dataclass(frozen=True)
class Sweep:
    name: str
    description: str
    minutes: float
    seed: int
    period_s: float
    settle_s: float
    reward: str
    chunk_periods: int
    cells: tuple[Cell, ...]
    morphologies: dict  # robot name -> Morphology
    engine: str | None = None  # None: the machine's default (engine.resolve)
    max_contacts: int = 0
    max_rows: int = 0

    @property
    def n_periods(self) -> int:
        return int(math.floor(self.minutes * 60.0 / self.period_s + 1e-9))

    @property
    def n_trials(self) -> int:
        return sum(c.trials for c in self.cells)

    def groups(self) -> dict[str, list[Cell]]:
        out: dict[str, list[Cell]] = {}
        for c in self.cells:
            out.setdefault(c.group, []).append(c)
        return out

    def trial_hours(self) -> float:
        return self.n_trials * self.n_periods * self.period_s / 3600.0


def _fail(source, message):
    raise SweepError(f"{source}: {message}")


def _number(source, where, value, lo=None, hi=None, lo_open=False, integer=False):
    ok_type = isinstance(value, int) if integer else isinstance(value, int | float)
    try:
        finite = ok_type and math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        finite = False
    if isinstance(value, bool) or not finite:
        kind = "an integer" if integer else "a number"
        _fail(source, f"{where} must be {kind}, not {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        _fail(source, f"{where} must be {'>' if lo_open else '>='} {lo}, not {value!r}")
    if hi is not None and value > hi:
        _fail(source, f"{where} must be <= {hi}, not {value!r}")
    return value


def _list(source, where, value, default=None):
    if value is None:
        if default is None:
            _fail(source, f"{where} is required")
        return default
    if not isinstance(value, list) or not value:
        _fail(source, f"{where} must be a non-empty list, not {value!r}")
    return value


def _morphology(source, base: Path, name, disabled):
    if not isinstance(name, str) or not name:
        _fail(source, f"robot names must be strings, not {name!r}")
    try:
        if name.endswith(".json"):
            morph = load_morphology(base / name)
        else:
            morph = get_robot(name)
    except MorphologyError as e:
        _fail(source, str(e))
    if disabled is None:
        return morph
    if not isinstance(disabled, list) or not all(isinstance(d, str) for d in disabled):
        _fail(source, f"disabled must be a list of module names, not {disabled!r}")
    try:
        return morph.with_disabled(disabled)
    except MorphologyError as e:
        _fail(source, str(e))


def parse_sweep(data: object, source: str = "<sweep>", base: Path = Path(".")) -> Sweep:
    """Validate a parsed sweep file; every problem is a one-line SweepError."""
    if not isinstance(data, dict):
        _fail(source, "a sweep file must be a TOML table")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        _fail(source, f"unknown key {unknown[0]!r} (known: {', '.join(sorted(TOP_KEYS))})")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        _fail(source, "name must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        _fail(source, "description must be a string")
    if "minutes" not in data:
        _fail(source, "minutes is required")
    minutes = float(_number(source, "minutes", data["minutes"], 0, 100_000, lo_open=True))
    seed = _number(source, "seed", data.get("seed", 0), 0, 2**32 - 1, integer=True)
    period_s = float(_number(source, "period_s", data.get("period_s", PERIOD_S), 0, 600, True))
    settle_s = float(_number(source, "settle_s", data.get("settle_s", SETTLE_S), 0, 600))
    reward = data.get("reward", REWARD)
    if reward not in REWARD_MODES:
        _fail(source, f"reward must be one of {', '.join(REWARD_MODES)}, not {reward!r}")
    chunk = _number(
        source, "chunk_periods", data.get("chunk_periods", 16), 1, 100_000, integer=True
    )
    if minutes * 60.0 / period_s < 1:
        _fail(source, f"minutes {minutes:g} is shorter than one {period_s:g} s period")
    engine = data.get("engine")
    if engine is not None and engine not in ENGINES:
        _fail(source, f"engine must be one of {', '.join(ENGINES)}, not {engine!r}")
    budgets = [_number(source, k, data.get(k, 0), 0, 10**7, integer=True)
               for k in ("max_contacts", "max_rows")]  # fmt: skip
    grids = data.get("grid")
    if not isinstance(grids, list) or not grids or not all(isinstance(g, dict) for g in grids):
        _fail(source, "at least one [[grid]] table is required")

    cells: list[Cell] = []
    seen = set()
    morphs: dict[str, Morphology] = {}
    for gi, grid in enumerate(grids):
        where = f"grid {gi + 1}"
        unknown = sorted(set(grid) - GRID_KEYS)
        if unknown:
            _fail(
                source,
                f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(GRID_KEYS))})",
            )
        robots = _list(source, f"{where}: robots", grid.get("robots"))
        physics = _list(source, f"{where}: physics", grid.get("physics"), ["realistic"])
        strategies = _list(source, f"{where}: strategies", grid.get("strategies"))
        alphas = _list(source, f"{where}: alpha", grid.get("alpha"), [0.1])
        epsilons = _list(source, f"{where}: epsilon", grid.get("epsilon"), [0.2])
        if "trials" not in grid:
            _fail(source, f"{where}: trials is required")
        trials = _number(source, f"{where}: trials", grid["trials"], 1, MAX_TRIALS, integer=True)
        for p in physics:
            if p not in PHYSICS:
                _fail(source, f"{where}: unknown physics {p!r} (choose from {', '.join(PHYSICS)})")
        for s in strategies:
            if s not in STRATEGIES:
                _fail(
                    source, f"{where}: unknown strategy {s!r} (choose from {', '.join(STRATEGIES)})"
                )
        for a in alphas:
            _number(source, f"{where}: alpha", a, 0, 1, lo_open=True)
        for e in epsilons:
            _number(source, f"{where}: epsilon", e, 0, 1)
        q_init = grid.get("q_init")
        if q_init is not None:
            if not isinstance(q_init, list) or len(q_init) != 3:
                _fail(source, f"{where}: q_init must be three numbers, not {q_init!r}")
            q_init = tuple(float(_number(source, f"{where}: q_init", v)) for v in q_init)
        for r in robots:
            morph = _morphology(source, base, r, grid.get("disabled"))
            if morph.name in morphs and morphs[morph.name].to_dict() != morph.to_dict():
                _fail(source, f"{where}: two different robots are both named {morph.name!r}")
            morphs[morph.name] = morph
            for p in physics:
                for s in strategies:
                    for a in alphas:
                        for e in [1.0] if s == "random" else epsilons:
                            key = (morph.name, p, s, float(a), float(e), q_init)
                            if key in seen:
                                _fail(
                                    source,
                                    f"{where}: cell {morph.name}/{p}/{s}/alpha {a}/"
                                    f"epsilon {e} appears twice",
                                )
                            seen.add(key)
                            cells.append(
                                Cell(
                                    len(cells),
                                    morph.name,
                                    p,
                                    s,
                                    float(a),
                                    float(e),
                                    q_init,
                                    int(trials),
                                )
                            )
    return Sweep(
        name.strip(),
        description,
        minutes,
        int(seed),
        period_s,
        settle_s,
        reward,
        int(chunk),
        tuple(cells),
        morphs,
        engine,
        *budgets,
    )


def load_sweep(path) -> Sweep:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(f"{path}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: cannot read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: not valid TOML: {e}") from None
    return parse_sweep(data, str(path), path.parent)


def cell_rows(sweep: Sweep) -> list[dict]:
    return [
        {
            "cell": c.index,
            "robot": c.robot,
            "physics": c.physics,
            "strategy": c.strategy,
            "alpha": c.alpha,
            "epsilon": c.epsilon,
            "q_init": "" if c.q_init is None else " ".join(f"{v:g}" for v in c.q_init),
            "trials": c.trials,
            "group": c.group,
        }
        for c in sweep.cells
    ]


def group_specs(sweep: Sweep, cells) -> list:
    """The TrialSpec of every trial of one group's cells, in the group's trial order."""
    from mjx_atron.batch.runner import TrialSpec

    return [
        TrialSpec(i, c.robot, c.strategy, c.alpha, c.epsilon, sweep.seed, c.q_init, c.index,
                  c.physics)
        for c in cells
        for i in range(c.trials)
    ]  # fmt: skip


def pack_groups(sweep: Sweep, size: int) -> dict[str, list[list[str]]]:
    """The packs of each physics preset: its groups, most trials first, `size` at a time."""
    from mjx_atron.core.packed import pack_order

    groups = sweep.groups()
    by_physics: dict[str, list[str]] = {}
    for g, cs in groups.items():
        by_physics.setdefault(cs[0].physics, []).append(g)
    out = {}
    for physics, names in by_physics.items():
        counts = [sum(c.trials for c in groups[g]) for g in names]
        ordered = [names[i] for i in pack_order(counts)]
        out[physics] = [ordered[i : i + size] for i in range(0, len(ordered), size)]
    return out


def unstarted_sweep_folder(out: Path) -> bool:
    """Whether out is a sweep folder killed before it wrote its sweep.json (it holds only what
    _start_folder writes first): a resume starts it afresh.
    """
    from mjx_atron.study.results import folder_holds_only

    return folder_holds_only(out, {"sweep.toml", "cells.csv", ".cells.csv.tmp", ".sweep.json.tmp"})


def _start_folder(out: Path, source_text: str, sweep: Sweep) -> None:
    """The new sweep folder's sweep.toml and cells.csv; if they cannot be written, the folder
    is taken away again (it holds nothing else), so the same command can simply be rerun.
    """
    from mjx_atron.study.results import RunFolderError, write_csv

    rows = cell_rows(sweep)
    writes = {
        out / "sweep.toml": lambda f: f.write_text(source_text),
        out / "cells.csv": lambda f: write_csv(f, list(rows[0]), rows),
    }
    for file, write in writes.items():
        try:
            write(file)
        except OSError as e:
            for f in writes:
                with contextlib.suppress(OSError):
                    f.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                out.rmdir()
            raise RunFolderError(
                f"cannot write {e.filename or file}: {e.strerror or e}; nothing was run"
            ) from None


def execute_sweep(
    sweep: Sweep,
    out: Path,
    source_text: str,
    progress: bool = True,
    resume: bool = False,
    lanes: int = 0,
    pack: int = 0,
    engine: str = "jax",
) -> Path:
    """Run every group of the sweep into `out` (or continue an interrupted sweep there with
    resume=True: complete groups are kept, the others continue from their last chunk). With
    pack=N the groups of each physics preset run N at a time in one world per trial (packed.py).
    """
    from mjx_atron.batch import cluster as distributed
    from mjx_atron.core.packed import execute_pack
    from mjx_atron.core.trial import TrialConfig
    from mjx_atron.study.results import (
        RunFolderError,
        call_record,
        command_line,
        create_run_folder,
        environment,
        resume_record,
        run_complete,
        write_errors,
        write_json,
    )
    from mjx_atron.study.run import Bar, describe_velocity, group_result, run_group

    out = Path(out)
    groups = sweep.groups()
    lead = distributed.is_leader()  # in a cluster process 0 alone writes the sweep's own files
    progress = progress and lead
    recorded = None
    if resume and (out / "sweep.json").is_file():
        recorded = json.loads((out / "sweep.json").read_text())
        if (out / "sweep.toml").read_text() != source_text:
            raise RunFolderError(f"{out} was started from a different sweep file; cannot resume")
        if recorded.get("status") == "complete":
            raise RunFolderError(f"{out} is already complete; nothing to resume")
        if (recorded.get("pack") or 0) != pack:
            was = f"with --pack {recorded['pack']}" if recorded.get("pack") else "without --pack"
            raise RunFolderError(f"{out} was started {was}; resume it the same way")
    elif resume and out.exists() and not unstarted_sweep_folder(out):
        raise RunFolderError(f"{out} is not a sweep folder (no sweep.json); cannot --resume it")
    elif lead:
        if not (resume and out.exists()):  # (an existing one here: killed before its sweep.json)
            out = create_run_folder(out)
        _start_folder(out, source_text, sweep)
    manifest = recorded or {
        "format": FORMAT,
        "name": sweep.name,
        "status": "running",
        "minutes": sweep.minutes,
        "n_periods": sweep.n_periods,
        "period_s": sweep.period_s,
        "seed": sweep.seed,
        "n_trials": sweep.n_trials,
        "trial_hours": sweep.trial_hours(),
        "groups": {
            g: {"folder": f"groups/{g}", "status": "pending", "cells": [c.index for c in cs]}
            for g, cs in groups.items()
        },
        "environment": environment(),
        "command": command_line(),
        "pack": pack,
        "engine": engine,
        "resumes": [],
    }
    had_resumes = "resumes" in manifest  # a folder from before resumes were recorded has none
    had_calls = "calls" in manifest or recorded is None
    if not had_calls:  # started before commands were timed: how many ran untimed
        manifest["untimed_commands"] = len(manifest.get("resumes", [])) + 1
    if recorded is not None:
        this = resume_record(environment()) | {"command": command_line()}
        manifest["resumes"] = [*manifest.get("resumes", []), this]
    # every command's wall time (a stopped one's too), so that a resumed sweep's total is known
    manifest["calls"] = [*manifest.get("calls", []), call_record()]
    call_start = time.perf_counter()

    def save_manifest(time_call: bool = True):
        if lead:
            if time_call:
                manifest["calls"][-1]["wall_s"] = round(time.perf_counter() - call_start, 3)
            with write_errors(out, out / "sweep.json"):
                write_json(out / "sweep.json", manifest)

    save_manifest()
    distributed.barrier("sweep started")
    config = TrialConfig(period_s=sweep.period_s, settle_s=sweep.settle_s, reward=sweep.reward,
                         engine=engine, contacts=sweep.max_contacts,
                         rows=sweep.max_rows)  # fmt: skip
    bar = Bar(sweep.n_periods * sweep.n_trials, progress, f"{sweep.name}", "trial-period")
    start = time.perf_counter()
    lines = []
    packs = {g: members for ms in pack_groups(sweep, pack).values() for members in ms
             for g in members} if pack else {}  # fmt: skip
    results = {}
    ran = False  # whether this command has run any group (a refused resume has not)

    def mark_complete(name, res):
        manifest["groups"][name].update(
            status="complete",
            wall_s=res.wall_s,
            **res.rates(),
        )

    # SIGTERM anywhere in the loop: the chunk or group in flight is finished, then it stops
    with stopping.deferred():
        try:
            for g, cs in groups.items():
                robot, physics = cs[0].robot, cs[0].physics
                specs = group_specs(sweep, cs)
                meta = {
                    "config": {"sweep": sweep.name, "minutes": sweep.minutes, "seed": sweep.seed}
                }
                folder = out / "groups" / g
                members = packs.get(g, [g])
                if g in results:
                    res = results[g]
                elif len(members) > 1:
                    member_specs = [group_specs(sweep, groups[m]) for m in members]
                    n = sum(len(s) for s in member_specs)
                    bar.note(f"{physics}: {len(members)} robots packed, {n} trials in one batch; "
                             "compiling ...")  # fmt: skip
                    out_list = execute_pack(
                        [out / "groups" / m for m in members],
                        [sweep.morphologies[groups[m][0].robot] for m in members],
                        physics,
                        config,
                        member_specs,
                        sweep.n_periods,
                        sweep.chunk_periods,
                        [meta] * len(members),
                        bar,
                        resume=resume,
                        lanes=lanes,
                    )
                    results.update(zip(members, out_list, strict=True))
                    # every member is complete now, not when the loop reaches it: a stop during the
                    # next pack must not leave sweep.json saying they are pending
                    for m in members:
                        mark_complete(m, results[m])
                    res = results[g]
                    ran = True
                # complete in sweep.json, or finished just before a kill kept sweep.json from
                # saying so
                elif manifest["groups"][g]["status"] == "complete" or run_complete(folder):
                    bar.update(len(specs) * sweep.n_periods, f"{g}: complete, kept")
                    res = group_result(folder, sweep.period_s)
                    mark_complete(g, res)
                else:
                    bar.note(
                        f"{g}: {len(cs)} cells, {len(specs)} trials in one batch; compiling ..."
                    )
                    res = run_group(
                        folder,
                        sweep.morphologies[robot],
                        physics,
                        config,
                        specs,
                        sweep.n_periods,
                        sweep.chunk_periods,
                        meta,
                        bar,
                        resume=resume,
                        lanes=lanes,
                    )
                    mark_complete(g, res)
                    ran = True
                save_manifest()
                offset = 0
                for c in cs:
                    v = res.velocity[offset : offset + c.trials]
                    offset += c.trials
                    lines.append(
                        f"  {robot:<20} {physics:<9} {c.strategy:<11} alpha {c.alpha:<5g} "
                        f"epsilon {c.epsilon:<4g} x{c.trials}: {describe_velocity(v)}"
                    )
                done = sum(v["status"] == "complete" for v in manifest["groups"].values())
                if done < len(groups):  # (with every group complete the sweep completes)
                    stopping.check(f"{done} of {len(groups)} groups were complete")
        except RunFolderError:
            if recorded is not None and not ran:  # refused before any work: sweep.json as it was
                manifest["resumes"].pop()
                if not had_resumes:
                    del manifest["resumes"]
                manifest["calls"].pop()
                if not had_calls:
                    del manifest["calls"], manifest["untimed_commands"]
                save_manifest(time_call=False)
            else:
                with contextlib.suppress(RunFolderError):  # the first error is the one to report
                    save_manifest()
            raise
        except BaseException:  # a stop request or an interrupt: this call's time so far
            with contextlib.suppress(RunFolderError):
                save_manifest()
            raise
        finally:
            bar.close()
    wall = time.perf_counter() - start
    manifest.update(status="complete", wall_s=wall)
    if not lead:
        return out
    save_manifest()
    print(
        f"sweep {sweep.name}: {sweep.n_trials} trials x {sweep.minutes:g} min "
        f"({sweep.trial_hours():.1f} trial-hours) in {wall:.1f} s; mean velocity over the last "
        f"minutes per cell:"
    )
    print("\n".join(lines))
    print(f"results in {out}")
    return out
