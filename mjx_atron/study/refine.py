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
lies from it: the set's edge is outside the noise where that is at least TIE_Z.

A refinement is kept beside its landscape as a CSV (``write_csv``, ``read_csv``) and a summary
(``summary``); one that lacks controllers asked for later (e.g. those trials ended on) is
completed by running just those (``refine(known=...)``), since each controller's runs depend on
its code alone.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjx_atron.sim.actions import code_to_letters, letters_to_code

TIE_Z = 2.0  # standard errors of a difference under which two means are not told apart


@dataclass
class Refinement:
    codes: np.ndarray  # (K,) integer codes, fastest refined mean first
    mean: np.ndarray  # (K,) m/s over the refined runs
    sd: np.ndarray  # (K,) over the refined runs
    runs: int  # per controller
    tolerance: float
    top_k: int = 0  # the screen's best this many were refined (beside those asked by name)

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

    @property
    def edge_outside_noise(self) -> bool:
        """Whether every refined mean lies at least TIE_Z standard errors from the set's cut."""
        return self.edge_z >= TIE_Z

    def lacks(self, codes, mean, top_k: int, include=()) -> list[int]:
        """The codes a refinement of the screen (codes, mean) with top_k and include would hold
        that this one does not.
        """
        have = set(self.codes.tolist())
        return [int(c) for c in top_codes(codes, mean, top_k, include) if int(c) not in have]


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
    known: Refinement | None = None,
) -> Refinement:
    """Run the screen's top_k controllers (and `include`) `repeats` more times each.

    evaluate(codes, repeats) -> (len(codes), repeats) velocities, one per run (a run's mean
    over its periods). known: a refinement of the same runs to complete: only the controllers it
    lacks are run, and every one it holds is kept (where its runs differ from `repeats`, it is
    not used and all are run).
    """
    if top_k < 1 or repeats < 2:
        raise ValueError(f"refine needs top_k >= 1 and repeats >= 2, not {top_k}, {repeats}")
    chosen = top_codes(codes, mean, top_k, include)
    if known is not None and known.runs == repeats:
        have = set(known.codes.tolist())
        chosen = np.asarray([c for c in chosen if int(c) not in have], np.int64)
    else:
        known = None
    m, sd = np.zeros(0), np.zeros(0)
    if len(chosen):
        v = np.asarray(evaluate(chosen, repeats), np.float64)
        if v.shape != (len(chosen), repeats):
            raise ValueError(f"evaluate gave {v.shape}, not {(len(chosen), repeats)}")
        m, sd = v.mean(axis=1), v.std(axis=1, ddof=1)
    if known is not None:
        chosen = np.concatenate([known.codes, chosen])
        m, sd = np.concatenate([known.mean, m]), np.concatenate([known.sd, sd])
        top_k = max(top_k, known.top_k)
    order = np.argsort(-m, kind="stable")
    return Refinement(chosen[order], m[order], sd[order], repeats, tolerance, top_k)


CSV_HEADER = "controller,mean_velocity,sd_velocity,standard_error,tied_with_best,optimal"


def write_csv(r: Refinement, k: int, path: Path) -> None:
    """The refinement as a CSV, fastest refined mean first, controllers as k letters."""
    names = code_to_letters(r.codes, k).tolist()
    with open(path, "w") as f:
        f.write(CSV_HEADER + "\n")
        for i, name in enumerate(names):
            f.write(f"{name},{r.mean[i]:.6g},{r.sd[i]:.6g},{r.se[i]:.6g},{int(r.tied[i])},"
                    f"{int(r.optimal[i])}\n")  # fmt: skip


def read_csv(path: Path, runs: int, tolerance: float, top_k: int = 0) -> Refinement:
    """A refinement written by write_csv (ValueError where the file is not one)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or set(CSV_HEADER.split(",")) - set(rows[0]):
        raise ValueError(f"{path} is not a refinement ({CSV_HEADER})")
    codes = np.array([letters_to_code(r["controller"].strip()) for r in rows], np.int64)
    mean = np.array([float(r["mean_velocity"]) for r in rows])
    sd = np.array([float(r["sd_velocity"]) for r in rows])
    order = np.argsort(-mean, kind="stable")
    return Refinement(codes[order], mean[order], sd[order], int(runs), float(tolerance), top_k)


def summary(r: Refinement, k: int) -> dict:
    """What a refinement found, for a landscape's JSON: its best with the standard error, the
    controllers tied with it, and how far the set's edge lies from the noise.
    """
    names = code_to_letters(r.codes, k).tolist()
    return {
        "top_k": r.top_k,
        "controllers": len(r.codes),
        "runs_each": r.runs,
        "tolerance": r.tolerance,
        "best": names[0],
        "best_velocity": float(r.mean[0]),
        "best_standard_error": float(r.se[0]),
        "tied_with_best": [n for n, t in zip(names, r.tied, strict=True) if t],
        "optimal": [n for n, o in zip(names, r.optimal, strict=True) if o],
        "edge_z": r.edge_z,
        "edge_outside_noise": r.edge_outside_noise,
    }
