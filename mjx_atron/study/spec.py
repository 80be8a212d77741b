"""What to run: sweep files (TOML), their cells, a run request (a one-cell sweep), trial specs.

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
    refine = 32                    # optional: the landscapes' second stage (study/refine.py):
                                   # the screen's best 32 and every controller a trial ended on
                                   # run again; 0 (the default): no second stage
    refine_repeats = 10            # optional, default 10: runs of each in the second stage

    [[grid]]                       # one or more grids; each is a full product
    robots = ["two-wheeler"]       # shipped names, millipede-N, or morphology files (relative to
                                   # the sweep file)
    morphologies = "random/*.json" # optional (robots then too): globs or files, relative to the
                                   # sweep file; each file a robot named by its file stem
    physics = ["realistic"]        # default ["realistic"]
    strategies = ["random", "normal", "accelerated"]
    alpha = [0.1]                  # default [0.1]
    epsilon = [0.2]                # default [0.2]
    trials = 10                    # trials per cell
    q_init = [0.1, 0.0, 0.0]       # optional explicit initial Q
    disabled = ["y1", "y2"]        # optional: modules held at home; the robot becomes NAME-Kactive
    faults = [[], ["y2:held:3500:1750"]]  # optional: fault schedules (a cell each, faults.py)
    reward_delay = [0.0, 0.1]      # optional: s a hop the reward takes (reward_path.py; 0: none)
    reward_noise = [0.0]           # optional: sd of the tracker's error, metres a period
    reward_from = "y1"             # optional: the module the tracker's reward reaches first
    initial_phase = "untried"      # optional, default "forced" (learner.INITIAL_PHASES)
    reward_unit = "m/s"            # optional, default "m": the rewards learnt from, m a period
                                   # or m/s (the unit of the paper's Q0 = [0.1, 0, 0])
    carry_from = ["", "quadrupedal@1750"]  # optional: a self-reconfiguration (a cell each; "":
                                   # none): the trials continue the learners of the same cell of
                                   # that robot after that many seconds (reconfiguration.py)

Each (robot, physics) pair runs as one batched program holding all its cells and trials. A
cell is one (robot, physics, strategy, ALPHA, EPSILON, initial Q, faults, reward delay and
noise); its trials are numbered 0..trials-1 and draw their random streams from (seed, robot,
cell, index) alone, where the faults and the reward path are not part of the cell's identity:
trial i of a cell with faults is trial i of the same cell without, until its first fault.
The same holds for carried cells (carry_from), which run as a group of their own
(ROBOT__PHYSICS__carried) after the others.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp

from mjx_atron.core import fault_schedule, faults, learner, strategies
from mjx_atron.core.defaults import (
    INITIAL_PHASES,
    MAX_SPAN_S,
    PERIOD_S,
    REWARD,
    REWARD_MODES,
    REWARD_UNITS,
    SETTLE_S,
)
from mjx_atron.core.faults import Fault, FaultError
from mjx_atron.core.reward_path import RewardPathError, check_reward_path, reward_path
from mjx_atron.core.strategies import DEFAULT_STRATEGY, PARAMETERS, STRATEGIES
from mjx_atron.sim.engines import ENGINES
from mjx_atron.sim.morphology import Morphology, MorphologyError, get_robot, load_morphology
from mjx_atron.sim.presets import DEFAULT_PRESET, PRESETS
from mjx_atron.study import reconfiguration
from mjx_atron.study.morphology_files import load_morphology_files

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
    "refine",
    "refine_repeats",
    "grid",
}
REFINE_REPEATS = 10  # runs of each controller in a landscape's second stage, by default


GRID_KEYS = {"robots", "morphologies", "physics", "strategies", "alpha", "epsilon", "trials",
             "q_init", "disabled", "faults", "reward_delay", "reward_noise", "reward_from",
             "initial_phase", "reward_unit", "carry_from"}  # fmt: skip
LEARNER_DEFAULTS = {"initial_phase": "forced", "reward_unit": "m"}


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
    faults: tuple[str, ...] = ()  # the fault schedule, as MODULE:KIND:START:DURATION[:ANGLE]
    reward_delay: float = 0.0  # s a hop the reward takes from module reward_from (0: none)
    reward_noise: float = 0.0  # sd of the tracker's error, metres a period
    reward_from: str = ""  # the module the tracker's reward reaches ("" without a path)
    initial_phase: str = "forced"  # INITIAL_PHASES
    reward_unit: str = "m"  # REWARD_UNITS
    carry_from: str = ""  # ROBOT@SECONDS: continuing that cell's learners (reconfiguration.py)

    @property
    def group(self) -> str:
        # (a carried cell runs after the groups it continues, so never in one of them)
        return f"{self.robot}__{self.physics}" + ("__carried" if self.carry_from else "")

    @property
    def reward_path(self) -> bool:
        """Whether the cell's reward goes the physical robots' way (late or noisy)."""
        return self.reward_delay > 0 or self.reward_noise > 0

    def extras_text(self) -> str:
        """Its faults and reward path as the tail of its name ("" for the paper's cells)."""
        text = _extras_text((self.faults, self.reward_delay, self.reward_noise, self.reward_from))
        return text + (f"/carried from {self.carry_from} s" if self.carry_from else "")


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
    refine: int = 0  # the landscapes' second stage: the screen's best this many (0: none)
    refine_repeats: int = REFINE_REPEATS

    @property
    def n_periods(self) -> int:
        return int(math.floor(self.minutes * 60.0 / self.period_s + 1e-9))

    @property
    def n_trials(self) -> int:
        return sum(c.trials for c in self.cells)

    def groups(self) -> dict[str, list[Cell]]:
        """The cells of each group, in the order the groups run: the carried ones last (after
        the groups whose learners they continue).
        """
        out: dict[str, list[Cell]] = {}
        for c in sorted(self.cells, key=lambda c: bool(c.carry_from)):  # (stable)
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
    """The robot of a name in `robots` (or one already loaded), with `disabled` held."""
    if not isinstance(name, str | Morphology) or not name:
        _fail(source, f"robot names must be strings, not {name!r}")
    try:
        if isinstance(name, Morphology):
            morph = name
        elif name.endswith(".json"):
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


def _schedules(source, where, value) -> list[tuple[Fault, ...]]:
    """The fault schedules of a grid's `faults` (default: one, without faults)."""
    if value is None:
        return [()]
    example = '[[], ["y2:held:3500:1750"]]'
    if not isinstance(value, list) or not value or not all(isinstance(v, list) for v in value):
        _fail(source, f"{where}: faults must be a list of schedules, each a list of "
                      f"{faults.SYNTAX} strings, e.g. {example}; not {value!r}")  # fmt: skip
    out = []
    for schedule in value:
        try:
            out.append(tuple(faults.parse_fault(f) for f in schedule))
        except FaultError as e:
            _fail(source, f"{where}: {e}")
    return out


def _path_setting(source, where, value, unit, default=0.0, hi=None):
    values = _list(source, f"{where}: {unit[0]}", value, [default])
    return [float(_number(source, f"{where}: {unit[0]}", v, 0, hi)) for v in values]


def _cell_extras(source, where, morph, schedules, delays, noises, receiver, minutes, period_s):
    """(faults, delay, noise, receiver) of every cell the grid makes of one robot (checked)."""
    names, at = morph.names, f"{where}: " if where else ""
    if receiver is not None and not isinstance(receiver, str):
        _fail(source, f"{at}reward_from must be a module name, not {receiver!r}")
    out = []
    for schedule in schedules:
        try:
            faults.check_faults(schedule, names, f"{at}{morph.name}")
        except FaultError as e:
            _fail(source, str(e))
        for f in schedule:
            if f.start_s >= minutes * 60.0:
                _fail(source, f"{at}fault {f.text()!r} starts after the trial's "
                              f"{minutes:g} minutes")  # fmt: skip
        for delay in delays:
            for noise in noises:
                path = delay > 0 or noise > 0
                frm = (receiver or names[0]) if path else ""
                if path:
                    try:
                        check_reward_path(morph, frm, delay, period_s)
                    except RewardPathError as e:
                        _fail(source, f"{at}{morph.name}: {e}")
                out.append((tuple(f.text() for f in schedule), delay, noise, frm))
    return out


def _extras_text(extras) -> str:
    """A cell's faults and reward path as its name's tail ("" for the paper's cells)."""
    schedule, delay, noise, receiver = extras
    text = f"/faults {' '.join(schedule)}" if schedule else ""
    if delay or noise:
        text += f"/reward from {receiver}, {delay:g} s a hop, noise {noise:g} m"
    return text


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
    period = data.get("period_s", PERIOD_S)
    period_s = float(_number(source, "period_s", period, 0, MAX_SPAN_S, True))
    settle_s = float(_number(source, "settle_s", data.get("settle_s", SETTLE_S), 0, MAX_SPAN_S))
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
    refine = refine_settings(data, source)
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
        robots = _list(source, f"{where}: robots", grid.get("robots"),
                       [] if "morphologies" in grid else None)  # fmt: skip
        if "morphologies" in grid:
            try:
                robots = [*robots, *load_morphology_files(base, grid["morphologies"])]
            except MorphologyError as e:
                _fail(source, f"{where}: {e}")
        physics = _list(source, f"{where}: physics", grid.get("physics"), [DEFAULT_PRESET])
        names = _list(source, f"{where}: strategies", grid.get("strategies"))
        alphas = _list(source, f"{where}: alpha", grid.get("alpha"), [PARAMETERS["alpha"].default])
        epsilons = _list(source, f"{where}: epsilon", grid.get("epsilon"),
                         [PARAMETERS["epsilon"].default])  # fmt: skip
        if "trials" not in grid:
            _fail(source, f"{where}: trials is required")
        trials = _number(source, f"{where}: trials", grid["trials"], 1, MAX_TRIALS, integer=True)
        for p in physics:
            if not isinstance(p, str) or p not in PRESETS:
                _fail(source, f"{where}: unknown physics {p!r} (choose from {', '.join(PRESETS)})")
        for s in names:
            if not isinstance(s, str) or s not in STRATEGIES:
                _fail(
                    source, f"{where}: unknown strategy {s!r} (choose from {', '.join(STRATEGIES)})"
                )
        for parameter, values in (("alpha", alphas), ("epsilon", epsilons)):
            for v in values:
                if not isinstance(v, int | float) or isinstance(v, bool):
                    _fail(source, f"{where}: {parameter} must be a number, not {v!r}")
                try:
                    strategies.check(parameter, v)
                except ValueError as e:
                    _fail(source, f"{where}: {e}")
        q_init = grid.get("q_init")
        if q_init is not None:
            if not isinstance(q_init, list) or len(q_init) != 3:
                _fail(source, f"{where}: q_init must be three numbers, not {q_init!r}")
            q_init = tuple(float(_number(source, f"{where}: q_init", v)) for v in q_init)
        schedules = _schedules(source, where, grid.get("faults"))
        options = learner_options(source, where, grid)
        carries = _list(source, f"{where}: carry_from", grid.get("carry_from"), [""])
        for text in carries:
            try:
                reconfiguration.parse_carry(text)
            except ValueError as e:
                _fail(source, f"{where}: {e}")
        delays = _path_setting(source, where, grid.get("reward_delay"), ("reward_delay",), hi=60)
        noises = _path_setting(source, where, grid.get("reward_noise"), ("reward_noise",), hi=100)
        for r in robots:
            morph = _morphology(source, base, r, grid.get("disabled"))
            if morph.name in morphs and morphs[morph.name].to_dict() != morph.to_dict():
                _fail(source, f"{where}: two different robots are both named {morph.name!r}")
            morphs[morph.name] = morph
            extras = _cell_extras(source, where, morph, schedules, delays, noises,
                                  grid.get("reward_from"), minutes, period_s)  # fmt: skip
            for p in physics:
                for s in names:
                    for a in alphas:
                        # (a random cell runs with EPSILON = 1 whatever was asked: one cell)
                        random = STRATEGIES[s].random
                        for e in [strategies.epsilon_in_effect(s, 1.0)] if random else epsilons:
                            for x, carry in itertools.product(extras, carries):
                                key = (morph.name, p, s, float(a), float(e), q_init, *x,
                                       *options.values(), carry)
                                if key in seen:
                                    cell = f"{morph.name}/{p}/{s}/alpha {a}/epsilon {e}"
                                    _fail(source, f"{where}: cell {cell}{_extras_text(x)} "
                                                  "appears twice")  # fmt: skip
                                seen.add(key)
                                cells.append(Cell(len(cells), morph.name, p, s, float(a),
                                                  float(e), q_init, int(trials), *x,
                                                  **options, carry_from=carry))  # fmt: skip
    problem = reconfiguration.check_carried(cells, minutes, period_s)
    if problem:
        _fail(source, problem)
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
        *refine,
    )


def learner_options(source: str, where: str, table: dict) -> dict:
    """The grid's (or run's) initial_phase and reward_unit, checked, defaults filled in."""
    choices = {"initial_phase": INITIAL_PHASES, "reward_unit": REWARD_UNITS}
    out = {}
    for key, default in LEARNER_DEFAULTS.items():
        value = table.get(key, default)
        if value not in choices[key]:
            at = f"{where}: " if where else ""
            _fail(source, f"{at}{key} must be one of {', '.join(choices[key])}, not {value!r}")
        out[key] = value
    return out


def refine_settings(data: dict, source: str) -> tuple[int, int]:
    """(refine, refine_repeats) of a sweep file's table: the landscapes' second stage."""
    top = _number(source, "refine", data.get("refine", 0), 0, 10**6, integer=True)
    repeats = _number(source, "refine_repeats", data.get("refine_repeats", REFINE_REPEATS), 2,
                      10**4, integer=True)  # fmt: skip
    return int(top), int(repeats)


LIST_KEYS = {"robots", "morphologies", "physics", "strategies", "alpha", "epsilon", "q_init",
             "disabled", "faults", "reward_delay", "reward_noise", "carry_from"}  # fmt: skip


def apply_overrides(data: dict, overrides, source: str) -> dict:
    """The sweep file's table with `--set KEY=VALUE` overrides applied: a top-level key, or a
    [[grid]] key (then in every grid). VALUE is TOML (`0.5`, `[0.1, 0.2]`, `"x"`), or bare words
    (`two-wheeler`, `a,b`: strings; a list key takes comma-separated items; bare faults are one
    schedule: `faults=y2:held:60:30,x1:limp:90:10`). The result goes
    through parse_sweep like any file, so it gives the same errors.
    """
    data = json.loads(json.dumps(data))  # (a copy)
    for item in overrides:
        key, sep, text = str(item).partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key:
            _fail(source, f"--set {item!r}: give KEY=VALUE, e.g. trials=5")
        if key not in TOP_KEYS | GRID_KEYS or key == "grid":
            known = ", ".join(sorted((TOP_KEYS | GRID_KEYS) - {"grid"}))
            _fail(source, f"--set: unknown key {key!r} (known: {known})")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = [v.strip() for v in text.split(",")] if key in LIST_KEYS else text
        if key in LIST_KEYS and not isinstance(value, list):
            value = [value]
        if key == "faults" and all(isinstance(v, str) for v in value):
            value = [value]  # (bare faults: one schedule of them all)
        if key in GRID_KEYS:
            grids = data.get("grid")
            if not isinstance(grids, list) or not grids:
                _fail(source, f"--set {key}: the file has no [[grid]] table to set it in")
            for grid in grids:
                if isinstance(grid, dict):
                    grid[key] = value
        else:
            data[key] = value
    return data


def load_sweep(path, overrides=()) -> Sweep:
    """The sweep of a file, with `--set` overrides (apply_overrides) if any."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(f"{path}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: cannot read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: not valid TOML: {e}") from None
    if overrides:
        data = apply_overrides(data, overrides, str(path))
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
            **extra_columns(c),
        }
        for c in sweep.cells
    ]


def extra_config(c) -> dict:
    """run.json's record of a cell's faults and reward path (none without): the faults as
    written, and the path's receiving module, delay a hop (s) and noise (m).
    """
    out = {"faults": list(c.faults)} if c.faults else {}
    if c.reward_path:
        out["reward_path"] = {"from": c.reward_from, "delay_s_a_hop": c.reward_delay,
                              "noise_sd_m": c.reward_noise}  # fmt: skip
    if c.carry_from:
        out["carry_from"] = c.carry_from
    return out | learner_columns(c)


def extra_columns(c) -> dict:
    """The faults and reward path of a cell or trial spec as table columns (none without)."""
    out = {"faults": " ".join(c.faults)} if c.faults else {}
    if c.reward_path:
        out |= {"reward_from": c.reward_from, "reward_delay": c.reward_delay,
                "reward_noise": c.reward_noise}  # fmt: skip
    if c.carry_from:
        out["carry_from"] = c.carry_from
    return out | learner_columns(c)


def learner_columns(c) -> dict:
    """A cell's or trial spec's learner options where not the defaults (none for the paper's)."""
    values = {"initial_phase": c.initial_phase, "reward_unit": c.reward_unit}
    return {k: v for k, v in values.items() if v != LEARNER_DEFAULTS[k]}


def group_specs(sweep: Sweep, cells) -> list:
    """The TrialSpec of every trial of one group's cells, in the group's trial order."""
    source = {c.index: reconfiguration.source_cell(sweep.cells, c) for c in cells}
    return [
        TrialSpec(i, c.robot, c.strategy, c.alpha, c.epsilon, sweep.seed, c.q_init, c.index,
                  c.physics, c.faults, c.reward_delay, c.reward_noise, c.reward_from,
                  c.initial_phase, c.reward_unit, sweep.period_s, c.carry_from,
                  -1 if source[c.index] is None else source[c.index].index)
        for c in cells
        for i in range(c.trials)
    ]  # fmt: skip


def pack_groups(sweep: Sweep, size: int) -> dict[str, list[list[str]]]:
    """The packs of each physics preset: its groups, most trials first and among as many
    trials fewest modules first (so that robots of one size share packs), `size` at a time. A
    group with faults, a reward path or carried learners is not packed (packed.py runs none of
    them): it runs alone.
    """
    groups = sweep.groups()
    by_physics: dict[str, list[str]] = {}
    for g, cs in groups.items():
        if any(c.faults or c.reward_path or c.carry_from for c in cs):
            continue
        by_physics.setdefault(cs[0].physics, []).append(g)
    out = {}
    for physics, names in by_physics.items():
        counts = [sum(c.trials for c in groups[g]) for g in names]
        sizes = [sweep.morphologies[groups[g][0].robot].n_modules for g in names]
        order = sorted(range(len(names)), key=lambda i: (-counts[i], sizes[i]))  # (stable)
        ordered = [names[i] for i in order]
        out[physics] = [ordered[i : i + size] for i in range(0, len(ordered), size)]
    return out


def sweep_programs(sweep: Sweep, pack: int = 0) -> list[list[str]]:
    """The groups of each batched program the sweep runs, in the order execute_sweep runs them:
    a group alone, or with `pack` each pack (pack_groups) where the sweep meets its first member.
    """
    packs = {g: members for ms in pack_groups(sweep, pack).values() for members in ms
             for g in members} if pack else {}  # fmt: skip
    out, seen = [], set()
    for g in sweep.groups():
        if g not in seen:
            out.append(packs.get(g, [g]))
            seen.update(out[-1])
    return out


def program_count(sweep: Sweep, pack: int = 0) -> int:
    """The batched programs the sweep runs: a group each, or with `pack` its packs and the
    groups not packed.
    """
    return len(sweep_programs(sweep, pack))


@dataclass(frozen=True)
class RunRequest:
    """`mjx-atron run`: one cell of one robot (its sweep: `as_sweep`), into folder `out`."""

    morph: Morphology
    trials: int = 10
    minutes: float = 60.0
    strategy: str = DEFAULT_STRATEGY
    alpha: float = PARAMETERS["alpha"].default
    epsilon: float = PARAMETERS["epsilon"].default
    seed: int = 0
    physics: str = DEFAULT_PRESET
    period_s: float = PERIOD_S
    settle_s: float = SETTLE_S
    reward: str = REWARD
    q_init: tuple[float, float, float] | None = None
    chunk_periods: int = 16
    out: Path = Path("run")
    resume: bool = False
    lanes: int = 0  # trials per compiled block; 0: chosen for the device (runner.choose_lanes)
    engine: str = "jax"  # one of ENGINES (the CLI resolves its default: physics.resolve)
    contacts: int = 0  # warp's contact budget a world (0: from the model)
    rows: int = 0  # warp's constraint-row budget a world (0: from the model)
    faults: tuple[Fault, ...] = ()  # the trials' fault schedule (faults.py)
    reward_delay: float = 0.0  # s a hop the reward takes (reward_path.py; 0: none)
    reward_noise: float = 0.0  # sd of the tracker's error, metres a period
    reward_from: str | None = None  # the module the tracker's reward reaches (None: the first)
    initial_phase: str = "forced"  # INITIAL_PHASES
    reward_unit: str = "m"  # REWARD_UNITS

    def as_sweep(self) -> Sweep:
        """The one-cell sweep of this request (SweepError for a setting out of range)."""
        source = "run"
        if self.minutes * 60.0 / self.period_s < 1:
            _fail(source, f"--minutes {self.minutes:g} is shorter than one {self.period_s:g} s "
                          "period")  # fmt: skip
        for name in ("alpha", "epsilon"):
            try:
                strategies.check(name, getattr(self, name))
            except ValueError as e:
                _fail(source, str(e))
        epsilon = strategies.epsilon_in_effect(self.strategy, self.epsilon)
        if self.reward_from is not None and not (self.reward_delay or self.reward_noise):
            _fail(source, "--reward-from goes with --reward-delay or --reward-noise")
        (extras,) = _cell_extras(source, "", self.morph, [self.faults], [self.reward_delay],
                                 [self.reward_noise], self.reward_from, self.minutes,
                                 self.period_s)  # fmt: skip
        options = learner_options(source, "", {"initial_phase": self.initial_phase,
                                               "reward_unit": self.reward_unit})  # fmt: skip
        cell = Cell(0, self.morph.name, self.physics, self.strategy, float(self.alpha), epsilon,
                    self.q_init, int(self.trials), *extras, **options)  # fmt: skip
        return Sweep(self.morph.name, "", self.minutes, self.seed, self.period_s, self.settle_s,
                     self.reward, self.chunk_periods, (cell,), {self.morph.name: self.morph},
                     self.engine, self.contacts, self.rows)  # fmt: skip


@dataclass(frozen=True)
class TrialSpec:
    """One trial's identity and parameters, as recorded in the run folder."""

    index: int
    robot: str
    strategy: str
    alpha: float
    epsilon: float
    seed: int
    q_init: tuple[float, float, float] | None = None
    cell: int = 0
    physics: str = DEFAULT_PRESET
    faults: tuple[str, ...] = ()  # as Cell's
    reward_delay: float = 0.0
    reward_noise: float = 0.0
    reward_from: str = ""
    initial_phase: str = "forced"  # as Cell's
    reward_unit: str = "m"
    period_s: float = PERIOD_S  # of the trial's sweep (a reward in m/s is metres / period_s)
    carry_from: str = ""  # as Cell's (not part of the identity, as faults are not)
    carry_cell: int = -1  # the cell whose trial `index` it continues (-1: none)

    @property
    def reward_path(self) -> bool:
        return self.reward_delay > 0 or self.reward_noise > 0

    @property
    def reward_scale(self) -> float:
        """The factor on the metres a period that the learner learns from."""
        return 1.0 / self.period_s if self.reward_unit == "m/s" else 1.0

    @property
    def cell_label(self) -> str:
        """The cell's identity: what its trials share (their random streams derive from it);
        learner options other than the defaults are part of it.
        """
        q = "-" if self.q_init is None else ",".join(f"{v:g}" for v in self.q_init)
        options = "".join(f"|{v}" for v in learner_columns(self).values())
        return f"{self.physics}|{self.strategy}|{self.alpha:g}|{self.epsilon:g}|{q}{options}"

    def key(self) -> jax.Array:
        return learner.trial_key(self.seed, self.index, self.robot, self.cell_label)

    def as_dict(self) -> dict:
        return {
            "index": self.index,
            "robot": self.robot,
            "strategy": self.strategy,
            "alpha": self.alpha,
            "epsilon": self.epsilon,
            "seed": self.seed,
            "q_init": "" if self.q_init is None else " ".join(f"{v:g}" for v in self.q_init),
            "cell": self.cell,
            "physics": self.physics,
            **extra_columns(self),
        }


def trial_keys(specs: list[TrialSpec]) -> jax.Array:
    return jnp.stack([s.key() for s in specs])


def spec_params(specs: list[TrialSpec], morph) -> learner.LearnerParams:
    """The stacked learner parameters of the trials (their strategies, ALPHA, EPSILON, Q, and
    where any trial has them, every trial's faults in as many slots as the longest schedule
    and every trial's reward path: one program for all).
    """
    slots = max(len(s.faults) for s in specs)
    late = any(s.reward_path for s in specs)
    names, first = morph.names, morph.names[0]
    out = []
    for s in specs:
        timestep = PRESETS[s.physics].timestep
        sched = None
        if slots:
            sched = fault_schedule.schedule(faults.check_faults(s.faults, names), names, timestep,
                                            slots)  # fmt: skip
        path = None
        if late:
            path = reward_path(morph, s.reward_from or first, s.reward_delay, s.reward_noise,
                               timestep)  # fmt: skip
        out.append(learner.strategy_params(s.strategy, s.alpha, s.epsilon, morph.n_modules,
                                           morph.active, s.q_init, sched, path,
                                           s.initial_phase, s.reward_scale))  # fmt: skip
    return learner.stack_params(out)


def pack_order(trial_counts: list[int]) -> list[int]:
    """The members' order in the world: most trials first (stable)."""
    return sorted(range(len(trial_counts)), key=lambda i: -trial_counts[i])
