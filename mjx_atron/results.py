"""The run folder: plain JSON, CSV and .npy files that numpy/pandas read without this package.

    DIR/run.json      format, status, the resolved configuration, versions, device, timings
    DIR/trials.csv    one row per trial: index, robot, strategy, alpha, epsilon, seed, q_init,
                      cell (its cell of a sweep; 0 in a run), physics
    DIR/modules.csv   one row per module: index, name, x, y, z (lattice), axis, disabled
    DIR/reward.npy    float32 (trials, periods): metres the centre of mass moved in each period
    DIR/action.npy    int8 (trials, periods, modules): 0 HomeStop, 1 RightRotate, 2 LeftRotate
    DIR/q.npy         float32 (trials, periods, modules, 3): Q after each period's update
    DIR/com.npy       float32 (trials, periods, 3): centre of mass (m) at the end of each period
    DIR/diverged.npy  bool (trials, periods): the trial's physics had gone bad (non-finite or
                      exploded) by this period; it is frozen there and its rewards are NaN

Periods include the initial phase. Every file is written aside and renamed into place, after
every chunk of periods, so a folder read at any moment is consistent; run.json's
`periods_done` says how many periods the arrays hold and `status` is "complete" at the end.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "mjx-atron-run/1"
ARRAYS = {
    "reward": np.float32,
    "action": np.int8,
    "q": np.float32,
    "com": np.float32,
    "diverged": np.bool_,
}
TRIAL_FIELDS = [
    "index",
    "robot",
    "strategy",
    "alpha",
    "epsilon",
    "seed",
    "q_init",
    "cell",
    "physics",
]


class RunFolderError(ValueError):
    """A run folder that is missing, incomplete or not one of ours."""


def _atomic_write_bytes(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path: Path, obj) -> None:
    _atomic_write_bytes(path, lambda f: f.write((json.dumps(obj, indent=2) + "\n").encode()))


def write_npy(path: Path, array: np.ndarray) -> None:
    _atomic_write_bytes(path, lambda f: np.save(f, array))


def write_csv(path: Path, fields: list[str], rows: list[dict]) -> None:
    def write(f):
        import io

        text = io.StringIO()
        w = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        f.write(text.getvalue().encode())

    _atomic_write_bytes(path, write)


def environment() -> dict:
    """Versions of what produced a run, and the device it ran on."""
    import jax
    import mujoco

    import mjx_atron

    try:
        from importlib.metadata import version

        mjx_version = version("mujoco-mjx")
    except Exception:  # noqa: BLE001 - a checkout on PYTHONPATH has no metadata
        mjx_version = "unknown"
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    device = jax.devices()[0]
    return {
        "mjx_atron": mjx_atron.__version__,
        "git_commit": commit or "unknown",
        "python": platform.python_version(),
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "mujoco_mjx": mjx_version,
        "platform": device.platform,
        "device": device.device_kind,
        "device_count": jax.device_count(),
    }


def create_run_folder(path: Path) -> Path:
    """Make a new, empty run folder; refuse to touch one that exists."""
    path = Path(path)
    if path.exists():
        raise RunFolderError(f"output folder {path} already exists; choose a new --out")
    try:
        path.mkdir(parents=True)
    except OSError as e:
        raise RunFolderError(f"cannot create output folder {path}: {e.strerror}") from None
    return path


class RunWriter:
    """Writes a run folder chunk by chunk."""

    def __init__(self, path: Path, meta: dict, trials: list[dict], modules: list[dict], shape):
        self.path = Path(path)
        self.meta = dict(meta, format=FORMAT, status="running", periods_done=0)
        n_trials, n_periods, n_modules = shape
        self.arrays = {
            "reward": np.zeros((n_trials, n_periods), np.float32),
            "action": np.zeros((n_trials, n_periods, n_modules), np.int8),
            "q": np.zeros((n_trials, n_periods, n_modules, 3), np.float32),
            "com": np.zeros((n_trials, n_periods, 3), np.float32),
            "diverged": np.zeros((n_trials, n_periods), bool),
        }
        write_csv(self.path / "trials.csv", TRIAL_FIELDS, trials)
        write_csv(
            self.path / "modules.csv", ["index", "name", "x", "y", "z", "axis", "disabled"], modules
        )
        write_json(self.path / "run.json", self.meta)

    def add(self, start: int, record) -> None:
        """Store periods [start, start + k) of every trial, then write them out."""
        n_periods = self.arrays["reward"].shape[1]
        k = min(np.shape(record.reward)[1], n_periods - start)
        if k <= 0:
            return
        for name in ARRAYS:
            self.arrays[name][:, start : start + k] = np.asarray(getattr(record, name))[:, :k]
        self.meta["periods_done"] = start + k
        self.flush()

    def flush(self) -> None:
        done = self.meta["periods_done"]
        for name, array in self.arrays.items():
            write_npy(self.path / f"{name}.npy", array[:, :done])
        write_json(self.path / "run.json", self.meta)

    def finish(self, **extra) -> None:
        self.meta.update(extra)
        self.meta["status"] = "complete"
        write_json(self.path / "run.json", self.meta)


@dataclass
class Run:
    """A run folder in memory."""

    path: Path
    meta: dict
    trials: list[dict]
    modules: list[dict]
    reward: np.ndarray
    action: np.ndarray
    q: np.ndarray
    com: np.ndarray
    diverged: np.ndarray

    @property
    def diverged_trials(self) -> np.ndarray:
        """Indices of the trials whose physics diverged (their later rewards are NaN)."""
        return np.flatnonzero(self.diverged.any(axis=1))

    @property
    def period_s(self) -> float:
        return float(self.meta["config"]["period_s"])

    @property
    def robot(self) -> str:
        return self.meta["config"]["robot"]

    @property
    def velocity(self) -> np.ndarray:
        """Reward over period length: m/s, (trials, periods)."""
        return self.reward / self.period_s

    @property
    def time_s(self) -> np.ndarray:
        """Time at the end of each period since the modules started acting, (periods,)."""
        return self.period_s * (1 + np.arange(self.reward.shape[1]))

    def __repr__(self) -> str:
        t, p = self.reward.shape
        return f"Run({self.path}, robot={self.robot!r}, trials={t}, periods={p})"


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _trial_row(row: dict) -> dict:
    out = dict(row)
    out["index"] = int(row["index"])
    out["alpha"] = float(row["alpha"])
    out["epsilon"] = float(row["epsilon"])
    out["seed"] = int(row["seed"])
    out["q_init"] = [float(v) for v in row["q_init"].split()] if row.get("q_init") else None
    if "cell" in row:
        out["cell"] = int(row["cell"])
    return out


@dataclass
class SweepResults:
    """A sweep folder: one Run per (robot, physics) group, and every trial with its cell."""

    path: Path
    manifest: dict
    cells: list[dict]
    runs: dict[str, Run]  # group name "ROBOT__PHYSICS" -> Run

    @property
    def trials(self) -> list[dict]:
        """Every trial of the sweep, each with its cell and group."""
        return [dict(t, group=g) for g, run in self.runs.items() for t in run.trials]

    @property
    def reward(self) -> np.ndarray:
        """(all trials, periods) in the order of `trials` (every group has the same periods)."""
        return np.concatenate([run.reward for run in self.runs.values()])

    @property
    def period_s(self) -> float:
        return float(self.manifest["period_s"])

    def run(self, robot: str, physics: str | None = None) -> Run:
        return _select_group(self, robot, physics)

    def __repr__(self) -> str:
        return f"SweepResults({self.path}, groups={list(self.runs)}, trials={len(self.trials)})"


def _select_group(sweep: SweepResults, robot: str, physics: str | None) -> Run:
    names = [
        g
        for g, r in sweep.runs.items()
        if r.robot == robot and (physics is None or r.meta["config"]["physics"] == physics)
    ]
    if not names:
        known = ", ".join(sorted({r.robot for r in sweep.runs.values()}))
        raise RunFolderError(f"{sweep.path}: no group for robot {robot!r} (robots: {known})")
    if len(names) > 1:
        raise RunFolderError(
            f"{sweep.path}: robot {robot!r} ran under several physics presets; "
            f"give physics= one of "
            f"{', '.join(sweep.runs[n].meta['config']['physics'] for n in names)}"
        )
    return sweep.runs[names[0]]


def load_sweep_results(path: Path) -> SweepResults:
    manifest = json.loads((path / "sweep.json").read_text())
    if manifest.get("format") != "mjx-atron-sweep/1":
        raise RunFolderError(f"{path}: unknown sweep format {manifest.get('format')!r}")
    runs = {
        g: load_run(path / info["folder"])
        for g, info in manifest["groups"].items()
        if (path / info["folder"] / "run.json").is_file()
    }
    return SweepResults(path, manifest, _read_csv(path / "cells.csv"), runs)


def load_run(path, robot=None, physics=None):
    """A run folder as a Run; a sweep folder as SweepResults, or one robot's Run with robot=."""
    path = Path(path)
    if (path / "sweep.json").is_file():
        sweep = load_sweep_results(path)
        return sweep if robot is None else sweep.run(robot, physics)
    meta_path = path / "run.json"
    if not meta_path.is_file():
        raise RunFolderError(f"{path} is not a run or sweep folder (no run.json or sweep.json)")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != FORMAT:
        raise RunFolderError(f"{path}: unknown run format {meta.get('format')!r}")
    if robot is not None and robot != meta["config"]["robot"]:
        raise RunFolderError(f"{path} holds robot {meta['config']['robot']!r}, not {robot!r}")
    arrays = {name: np.load(path / f"{name}.npy") for name in ARRAYS if name != "diverged"}
    diverged = path / "diverged.npy"
    arrays["diverged"] = (
        np.load(diverged) if diverged.is_file() else np.zeros(arrays["reward"].shape, bool)
    )
    return Run(
        path=path,
        meta=meta,
        trials=[_trial_row(r) for r in _read_csv(path / "trials.csv")],
        modules=_read_csv(path / "modules.csv"),
        **arrays,
    )
