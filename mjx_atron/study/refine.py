"""A landscape's second stage: the screen's best controllers run again, with more repeats, so
that the best-known set is cut outside the noise of its estimates.

The screen (every controller, or a sample, a few runs each) ranks the controllers, and its best
is the maximum of many noisy estimates, so it is biased up, and the set of controllers within
the tolerance of it is cut above what most gaits reach. Here the screen's top K (and every
controller named in `include`, e.g. those the trials ended on) run `repeats` more times from
fresh headings; their means are the refined velocities, each run one sample. A controller is
`tied` with the best where the two means differ by less than two standard errors of their
difference; the optimal set is every controller within the tolerance of the refined best, and
`edge_z` says how far (in standard errors) the nearest controller on either side of the cut
lies from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

TIE_Z = 2.0  # standard errors of a difference under which two means are not told apart


@dataclass
class Refinement:
    codes: np.ndarray  # (K,) integer codes, fastest refined mean first
    mean: np.ndarray  # (K,) m/s over the refined runs
    sd: np.ndarray  # (K,) over the refined runs
    runs: int  # per controller
    tolerance: float

    @property
    def se(self) -> np.ndarray:
        return self.sd / np.sqrt(self.runs)

    @property
    def best(self) -> int:
        return int(self.codes[0])

    @property
    def tied(self) -> np.ndarray:
        """(K,) bool: not told apart from the best (the best itself included)."""
        diff_se = np.sqrt(self.se**2 + self.se[0] ** 2)
        return self.mean[0] - self.mean < TIE_Z * np.maximum(diff_se, 1e-12)

    @property
    def optimal(self) -> np.ndarray:
        """(K,) bool: within the tolerance of the refined best."""
        return self.mean >= (1.0 - self.tolerance) * self.mean[0]

    @property
    def edge_z(self) -> float:
        """How close the set's edge is to the noise: the smallest distance, in standard errors
        of the controller's mean, between a refined mean and the cut (inf with nothing near).
        """
        cut = (1.0 - self.tolerance) * self.mean[0]
        z = np.abs(self.mean - cut) / np.maximum(self.se, 1e-12)
        return float(z[1:].min()) if len(z) > 1 else float("inf")


def top_codes(codes: np.ndarray, mean: np.ndarray, k: int, include=()) -> np.ndarray:
    """The k codes of the highest screened mean, and every code of `include`, without repeats."""
    order = np.argsort(-np.asarray(mean), kind="stable")
    top = [int(c) for c in np.asarray(codes)[order[:k]]]
    return np.asarray(list(dict.fromkeys(top + [int(c) for c in include])), np.int64)


def refine(
    evaluate: Callable[[np.ndarray, int], np.ndarray],
    codes: np.ndarray,
    mean: np.ndarray,
    top_k: int = 32,
    repeats: int = 10,
    include=(),
    tolerance: float = 0.10,
) -> Refinement:
    """Run the screen's top_k controllers (and `include`) `repeats` more times each.

    evaluate(codes, repeats) -> (len(codes), repeats) velocities, one per run (a run's mean
    over its periods).
    """
    if top_k < 1 or repeats < 2:
        raise ValueError(f"refine needs top_k >= 1 and repeats >= 2, not {top_k}, {repeats}")
    chosen = top_codes(codes, mean, top_k, include)
    v = np.asarray(evaluate(chosen, repeats), np.float64)
    if v.shape != (len(chosen), repeats):
        raise ValueError(f"evaluate gave {v.shape}, not {(len(chosen), repeats)}")
    m, sd = v.mean(axis=1), v.std(axis=1, ddof=1)
    order = np.argsort(-m, kind="stable")
    return Refinement(chosen[order], m[order], sd[order], repeats, tolerance)
