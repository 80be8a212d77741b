"""Self-reconfiguration: trials of robot B that continue the learners of robot A's trials.

A sweep cell with `carry_from = "A@T"` runs robot B (its robot) re-placed at rest, each trial's
learner continuing, module by module by name (learner.carry_over), the learner that trial i of
A's cell with the same settings had after T seconds of learning: the modules B shares with A
keep their Q, last action, last reward and age; modules new in B start fresh (Algorithm 1's
initial phase); A's others are dropped. B's learning time starts at 0 at the switch. The source
cell is A's cell of the same physics, strategy, ALPHA, EPSILON, initial Q and learner options
without faults, reward path or carry of its own; its trials' Q after T seconds are read from its
run folder (q.npy, action.npy, reward.npy), which the sweep runs first.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mjx_atron.core import learner
from mjx_atron.study.results import read_csv_rows

SYNTAX = "ROBOT@SECONDS"


def parse_carry(text) -> tuple[str, float] | None:
    """(robot, seconds) of a carry_from entry, None for "" (no carry); ValueError if malformed."""
    if not isinstance(text, str):
        raise ValueError(f"carry_from entries must be strings ({SYNTAX} or \"\"), not {text!r}")
    if not text:
        return None
    robot, sep, seconds = text.rpartition("@")
    try:
        t = float(seconds)
    except ValueError:
        t = math.nan
    if not sep or not robot or not math.isfinite(t) or t <= 0:
        raise ValueError(f"carry_from {text!r}: give {SYNTAX}, e.g. \"quadrupedal@1750\" (the "
                         "robot whose learners continue, and after how many seconds)")
    return robot, t


def switch_periods(carry_from: str, period_s: float) -> int:
    """The periods the source trials learned before the switch."""
    _, t = parse_carry(carry_from)
    return int(round(t / period_s))


def _settings(c) -> tuple:
    return (c.physics, c.strategy, c.alpha, c.epsilon, c.q_init, c.initial_phase, c.reward_unit)


def source_cell(cells, cell):
    """The cell whose learners a carried cell continues (None for one not carried, or none
    found).
    """
    if not cell.carry_from:
        return None
    robot, _ = parse_carry(cell.carry_from)
    for c in cells:
        plain = not (c.faults or c.reward_path or c.carry_from)
        if c.robot == robot and plain and _settings(c) == _settings(cell):
            return c
    return None


def check_carried(cells, minutes: float, period_s: float) -> str | None:
    """What is wrong with the sweep's carried cells (a one-line message), None if nothing."""
    n_periods = int(math.floor(minutes * 60.0 / period_s + 1e-9))
    for c in cells:
        if not c.carry_from:
            continue
        robot, t = parse_carry(c.carry_from)
        what = f"cell {c.robot}/{c.physics}/{c.strategy} carried from {c.carry_from}"
        if c.reward_path:
            return f"{what}: a carried cell takes no reward path"
        src = source_cell(cells, c)
        if src is None:
            return (f"{what}: the sweep has no cell of {robot!r} with the same physics, "
                    "strategy, alpha, epsilon, q_init and learner options (and no faults, "
                    "reward path or carry) whose learners it could continue")
        periods = t / period_s
        if abs(periods - round(periods)) > 1e-6:
            return f"{what}: {t:g} s is not a whole number of {period_s:g} s periods"
        if round(periods) < learner.INIT_PERIODS:
            return (f"{what}: switch after at least {learner.INIT_PERIODS} periods (the initial "
                    f"phase), not {t:g} s")
        if round(periods) > n_periods:
            return f"{what}: {t:g} s is past the source trials' {minutes:g} minutes"
        if src.trials < c.trials:
            return f"{what}: it has {c.trials} trials, its source cell only {src.trials}"
    return None


def _module_names(folder: Path) -> list[str]:
    return [row["name"] for row in read_csv_rows(folder / "modules.csv")]


def _trial_rows(folder: Path) -> dict[tuple[int, int], int]:
    """(cell, index) -> row of a run folder's trials."""
    rows = read_csv_rows(folder / "trials.csv")
    return {(int(r["cell"]), int(r["index"])): i for i, r in enumerate(rows)}


def carried_learners(specs, names_b, groups_dir: Path, period_s: float):
    """The runner's `carry` (run_blocks) for a group's specs: carry(first, end) -> (trained
    learners, module sources) of trials first..end-1, read from the source groups' run folders
    under groups_dir (named ROBOT__PHYSICS); None if the group has no carried trial.
    """
    if not any(s.carry_from for s in specs):
        return None
    sources: dict[Path, tuple] = {}

    def source(folder: Path):
        if folder not in sources:
            arrays = {n: np.load(folder / f"{n}.npy", mmap_mode="r")
                      for n in ("q", "action", "reward")}  # fmt: skip
            sources[folder] = (_module_names(folder), _trial_rows(folder), arrays)
        return sources[folder]

    def carry(first: int, end: int):
        picked = []
        for s in specs[first:end]:
            if not s.carry_from:
                raise ValueError(f"trial {s.index} of cell {s.cell} is not carried")
            robot, _ = parse_carry(s.carry_from)
            names_a, rows, arrays = source(Path(groups_dir) / f"{robot}__{s.physics}")
            row, p = rows[(s.carry_cell, s.index)], switch_periods(s.carry_from, period_s)
            picked.append((names_a, arrays["q"][row, p - 1], arrays["action"][row, p - 1],
                           arrays["reward"][row, p - 1] * s.reward_scale, p))  # fmt: skip
        width = max(len(n) for n, *_ in picked)
        n = len(picked)
        q = np.zeros((n, width, 3), np.float32)
        action = np.zeros((n, width), np.int32)
        for i, (names_a, q_a, action_a, *_) in enumerate(picked):
            q[i, : len(names_a)], action[i, : len(names_a)] = q_a, action_a
        trained = learner.LearnerState(
            q=q,
            action=action,
            reward=np.array([x[3] for x in picked], np.float32),
            period=np.array([x[4] for x in picked], np.int32),
            init_order=np.zeros((n, width, 3), np.int32),  # (unused: past the initial phase)
        )
        source_idx = np.stack([learner.module_sources(x[0], names_b) for x in picked])
        return trained, source_idx

    return carry
