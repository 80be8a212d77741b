"""The learning strategies and their parameters: the registry that every check, default and CLI
choice reads (no jax, so the command line reads it before jax loads).

A strategy fixes what Algorithm 1 does with ALPHA and EPSILON: `normal` and `accelerated` learn
(the latter with the acceleration heuristic), `random` is the paper's baseline, choosing every
action at random (EPSILON = 1 in effect, no heuristic, whatever EPSILON was asked for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Strategy:
    name: str
    accelerate: bool  # repeat the last action while its reward beats every Q
    random: bool  # EPSILON = 1 in effect: every action a random one
    description: str


STRATEGIES = {
    s.name: s
    for s in (
        Strategy("normal", False, False, "Algorithm 1: epsilon-greedy on a moving average"),
        Strategy("accelerated", True, False, "Algorithm 1 with the acceleration heuristic"),
        Strategy("random", False, True, "the paper's baseline: a random action every period"),
    )
}
DEFAULT_STRATEGY = "accelerated"


@dataclass(frozen=True)
class Range:
    low: float
    high: float
    low_open: bool
    default: float

    def text(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def holds(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high


PARAMETERS = {
    "alpha": Range(0.0, 1.0, True, 0.1),  # the paper's ALPHA
    "epsilon": Range(0.0, 1.0, False, 0.2),  # the paper's EPSILON: the chance to explore
}


def check(name: str, value) -> float:
    """`value` as a float if it is a valid ALPHA or EPSILON (name "alpha", "epsilon"), else
    ValueError with a one-line message.
    """
    r = PARAMETERS[name]
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"{name} must be a number, not {value!r}")
    try:
        v = float(value)
    except ValueError:
        raise ValueError(f"{name} must be a number, not {value!r}") from None
    if not r.holds(v):
        raise ValueError(f"{name} must be in {r.text()}, not {value}")
    return v


def strategy(name: str) -> Strategy:
    if name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; choose from {', '.join(STRATEGIES)}")
    return STRATEGIES[name]


def epsilon_in_effect(name: str, epsilon: float) -> float:
    """The EPSILON a trial of strategy `name` runs with (1 for random), as recorded."""
    return 1.0 if strategy(name).random else float(epsilon)
