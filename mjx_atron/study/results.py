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

Periods include the initial phase. While a run is going (run.json `layout` "chunks"), its
results are in chunks/ (one folder per block of trials and chunk of periods), with the state of
every block after its last chunk in checkpoints/ and manifest.json naming both; every file is
written aside and renamed into place, so `--resume` continues from the last complete chunk
after any crash. At the end the chunks are joined into the .npy files above (`layout`
"arrays", `status` "complete"). `load_run` reads either layout.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjx_atron.batch.provenance import __version__, source_digest

FORMAT = "mjx-atron-run/1"
MANIFEST = "manifest.json"
# each recorded array: its dtype, and its shape after (trials, periods), where "modules" is the
# robot's module count
ARRAYS = {
    "reward": (np.float32, ()),
    "action": (np.int8, ("modules",)),
    "q": (np.float32, ("modules", 3)),
    "com": (np.float32, (3,)),
    "diverged": (np.bool_, ()),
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
# columns only trials with faults or the physical robots' reward path have (spec.extra_columns)
EXTRA_FIELDS = ["faults", "reward_from", "reward_delay", "reward_noise", "initial_phase",
                "reward_unit"]


def table_fields(rows: list[dict], fields: list[str]) -> list[str]:
    """`fields`, then the EXTRA_FIELDS that any row has, then any other keys of the rows."""
    keys = [k for r in rows for k in r]
    extra = [k for k in EXTRA_FIELDS if k in keys and k not in fields]
    rest = [k for k in dict.fromkeys(keys) if k not in fields and k not in extra]
    return fields + extra + rest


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
        text = io.StringIO()
        w = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        f.write(text.getvalue().encode())

    _atomic_write_bytes(path, write)


def _git(*args: str) -> str:
    try:
        return subprocess.run(
            ["git", *args],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def command_line(argv: list[str] | None = None) -> str:
    """The command that made a run, as a user would type it again: `python -m mjx_atron ...`
    and the installed script both read `mjx-atron ...`, quoted for a shell.
    """
    argv = list(sys.argv if argv is None else argv)
    if argv and (
        Path(argv[0]).name == "mjx-atron"
        or (Path(argv[0]).name == "__main__.py" and Path(argv[0]).parent.name == "mjx_atron")
    ):
        argv[0] = "mjx-atron"
    return shlex.join(argv)


def environment() -> dict:
    """Versions of what produced a run, and the device it ran on."""
    # (imported here: reading run folders, the rest of this module, needs neither)
    import jax
    import mujoco

    try:
        from importlib.metadata import version

        mjx_version = version("mujoco-mjx")
    except Exception:  # noqa: BLE001 - a checkout on PYTHONPATH has no metadata
        mjx_version = "unknown"
    commit = _git("rev-parse", "HEAD")
    device = jax.devices()[0]
    return {
        "mjx_atron": __version__,
        "git_commit": commit or "unknown",
        # the package's own files differ from git_commit's (uncommitted changes)
        "git_dirty": bool(commit) and bool(_git("status", "--porcelain", "--", ".")),
        "source_digest": source_digest(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "mujoco_mjx": mjx_version,
        "platform": device.platform,
        "device": device.device_kind,
        "device_count": jax.device_count(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


@contextlib.contextmanager
def write_errors(out: Path, file: Path | None = None):
    """A failed write in the block (full disk, unwritable folder) as a one-line RunFolderError
    naming the file (`file` where the error does not: a write that fails after its open).
    """
    try:
        yield
    except OSError as e:
        raise RunFolderError(
            f"cannot write {e.filename or file or out}: {e.strerror or e}; what was written is "
            f"kept in {out}: continue with --resume"
        ) from None


def resume_record(env: dict | None, trial_periods_done: int | None = None) -> dict:
    """One entry of a run.json's or sweep.json's "resumes": when, on what, from how far."""
    record = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "environment": env}
    if trial_periods_done is not None:  # a run's; a sweep's groups keep their own
        record["trial_periods_done"] = trial_periods_done
    return record


def call_record() -> dict:
    """A new entry of a run.json's or sweep.json's "calls": one command's time (filled in as it
    works) and, in a run's, the trial-periods it ran.
    """
    return {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "wall_s": 0.0}


def run_complete(folder: Path) -> bool:
    """Whether the run folder's run.json says its run finished."""
    try:
        return json.loads((Path(folder) / "run.json").read_text()).get("status") == "complete"
    except (OSError, ValueError):
        return False


def trial_periods_written(folder: Path) -> int | None:
    """Trial-periods a run folder holds so far (a complete one: all; None: none started), read
    from its run.json and manifest.json without loading any array.
    """
    folder = Path(folder)
    try:
        meta = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None
    cfg = meta.get("config", {})
    n_trials, n_periods = int(cfg.get("n_trials", 0)), int(cfg.get("n_periods", 0))
    if meta.get("status") == "complete":
        return n_trials * n_periods
    try:
        blocks = json.loads((folder / MANIFEST).read_text()).get("blocks", {})
    except (OSError, ValueError):
        return 0
    return blocks_trial_periods(blocks, n_trials, int(meta.get("lanes") or n_trials or 1))


def blocks_trial_periods(blocks: dict, n_trials: int, lanes: int) -> int:
    """Periods a manifest's blocks have written, summed over their real trials (the last block's
    padding lanes not counted).
    """
    return sum(
        int(info.get("periods_done", 0)) * (min(n_trials, (int(b) + 1) * lanes) - int(b) * lanes)
        for b, info in blocks.items()
    )


def folder_holds_only(path: Path, names: set[str]) -> bool:
    """Whether path is a folder whose files are all among names (an empty one too)."""
    path = Path(path)
    return path.is_dir() and {f.name for f in path.iterdir()} <= names


def unstarted_run_folder(path: Path) -> bool:
    """Whether path is a run folder killed before it wrote its run.json: empty, or holding only
    what RunWriter writes before it, each through a hidden .tmp file (nothing to resume from).
    """
    names = {"trials.csv", ".trials.csv.tmp", "modules.csv", ".modules.csv.tmp", ".run.json.tmp"}
    return folder_holds_only(path, names)


def create_run_folder(path: Path, allow_empty: bool = False) -> Path:
    """Make a new, empty run folder; refuse to touch one that exists (with allow_empty, one
    killed before its run.json is taken: see unstarted_run_folder).
    """
    path = Path(path)
    if allow_empty and unstarted_run_folder(path):
        return path
    if path.exists():
        raise RunFolderError(f"output folder {path} already exists; choose a new --out")
    try:
        path.mkdir(parents=True)
    except OSError as e:
        raise RunFolderError(f"cannot create output folder {path}: {e.strerror}") from None
    return path


class RunWriter:
    """Writes a run folder chunk by chunk, each chunk atomically, with a manifest to resume from.

    Trials run in blocks of `lanes` (the compiled batch width). Each (block, chunk of periods)
    lands in chunks/bBBBB-pPPPPPP/ (written aside as a hidden folder, then renamed), then the
    block's state after it in checkpoints/ (a new file), then manifest.json is replaced to
    list both; only then is the block's previous checkpoint deleted. Whatever moment the
    process dies, manifest.json names complete chunks and a checkpoint that matches them.
    `finish` joins the chunks into the top-level .npy files and deletes the chunk folders.
    """

    def __init__(self, path: Path, meta: dict, trials: list[dict], modules: list[dict], shape,
                 lanes: int | None = None, resume: bool = False):  # fmt: skip
        self.path = Path(path)
        n_trials, self.n_periods, self.n_modules = shape
        self.n_trials = n_trials
        self.lanes = lanes or n_trials
        self.n_blocks = -(-n_trials // self.lanes)
        self.meta = dict(meta, format=FORMAT, status="running", layout="chunks")
        self.meta["lanes"] = self.lanes
        if resume and (self.path / "trials.csv").is_file():
            m = self.path / MANIFEST
            self.manifest = json.loads(m.read_text()) if m.is_file() else {"blocks": {}}
            self._sweep_stale()
            self._record_resume()
            if "calls" not in self.manifest:  # started before calls were timed
                self.manifest["untimed_trial_periods"] = self.trial_periods_done()
        else:
            self.manifest = {"blocks": {}}
            write_csv(self.path / "trials.csv", table_fields(trials, TRIAL_FIELDS), trials)
            write_csv(
                self.path / "modules.csv",
                ["index", "name", "x", "y", "z", "axis", "disabled"],
                modules,
            )
        write_json(self.path / "run.json", self.meta)
        (self.path / "chunks").mkdir(exist_ok=True)
        (self.path / "checkpoints").mkdir(exist_ok=True)
        # This command's share of the work, kept with the chunks (a killed call's too): the
        # folder's total time over every call that ran it, not only the last one's.
        self._call_start = time.perf_counter()
        self._call_before = self.trial_periods_done()
        self.manifest.setdefault("calls", []).append(call_record() | {"trial_periods": 0})

    def _record_resume(self) -> None:
        """Keep the start's environment in run.json and add this resume's (where, when, from
        how far): a run continued on another machine says so.
        """
        try:
            old = json.loads((self.path / "run.json").read_text())
        except (OSError, ValueError):
            return
        now = self.meta.get("environment")
        self.meta["environment"] = old.get("environment", now)
        self.meta["resumes"] = [
            *old.get("resumes", []),
            resume_record(now, self.trial_periods_done()),
        ]

    def _sweep_stale(self) -> None:
        """Delete what a killed process left half-written (anything the manifest does not name)."""
        named = {c for b in self.manifest["blocks"].values() for c in b["chunks"]}
        for d in (self.path / "chunks").glob("*") if (self.path / "chunks").is_dir() else []:
            if d.name not in named:
                shutil.rmtree(d, ignore_errors=True)
        kept = {b["checkpoint"] for b in self.manifest["blocks"].values()}
        for f in (
            (self.path / "checkpoints").glob("*") if (self.path / "checkpoints").is_dir() else []
        ):
            if f.name not in kept:
                f.unlink(missing_ok=True)

    def set_lanes(self, lanes: int) -> None:
        """Change the block width before any chunk is written (memory sizing)."""
        assert not self.manifest["blocks"], "lanes are fixed once chunks are written"
        self.lanes = lanes
        self.n_blocks = -(-self.n_trials // lanes)
        self.meta["lanes"] = lanes
        write_json(self.path / "run.json", self.meta)

    def block_trials(self, block: int) -> tuple[int, int]:
        return block * self.lanes, min(self.n_trials, (block + 1) * self.lanes)

    def periods_done(self, block: int) -> int:
        return self.manifest["blocks"].get(str(block), {}).get("periods_done", 0)

    def trial_periods_done(self) -> int:
        """Periods written so far, summed over the real trials of every block."""
        return blocks_trial_periods(self.manifest["blocks"], self.n_trials, self.lanes)

    def checkpoint_path(self, block: int) -> Path | None:
        info = self.manifest["blocks"].get(str(block))
        return self.path / "checkpoints" / info["checkpoint"] if info else None

    def add_chunk(self, block: int, start: int, record, checkpoint: dict[str, np.ndarray]):
        """Store periods [start, start + k) of the block's real trials and its state after."""
        t0, t1 = self.block_trials(block)
        k = min(np.shape(record.reward)[1], self.n_periods - start)
        name = f"b{block:04d}-p{start:06d}"
        tmp = self.path / "chunks" / f".{name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        for field, (dtype, _) in ARRAYS.items():
            a = np.asarray(getattr(record, field))[: t1 - t0, :k].astype(dtype)
            write_npy(tmp / f"{field}.npy", a)
        shutil.rmtree(self.path / "chunks" / name, ignore_errors=True)  # a stale one, unlisted
        os.replace(tmp, self.path / "chunks" / name)
        ckpt = f"b{block:04d}-p{start + k:06d}.npz"
        _atomic_write_bytes(self.path / "checkpoints" / ckpt, lambda f: np.savez(f, **checkpoint))
        old = self.manifest["blocks"].get(str(block))
        info = {"periods_done": start + k, "checkpoint": ckpt,
                "chunks": (old["chunks"] if old else []) + [name]}  # fmt: skip
        self.manifest["blocks"][str(block)] = info
        self.manifest["calls"][-1].update(
            wall_s=round(time.perf_counter() - self._call_start, 3),
            trial_periods=self.trial_periods_done() - self._call_before,
        )
        write_json(self.path / MANIFEST, self.manifest)
        if old and old["checkpoint"] != ckpt:
            (self.path / "checkpoints" / old["checkpoint"]).unlink(missing_ok=True)

    def add(self, start: int, record) -> None:
        """All trials as one block, no checkpoint (for writers that do not resume)."""
        self.add_chunk(0, start, record, {})

    def arrays(self) -> dict[str, np.ndarray]:
        """The chunks written so far, joined: (trials, periods every trial has, ...)."""
        return assemble_chunks(self.path, self.manifest, self.n_trials, self.lanes, self.n_modules)

    def finish(self, arrays: dict[str, np.ndarray] | None = None, **extra) -> None:
        """Join the chunks into the top-level .npy files (`arrays`: this run's `self.arrays()`,
        if the caller has it already); then drop chunks and checkpoints.
        """
        arrays = self.arrays() if arrays is None else arrays
        for name, array in arrays.items():
            write_npy(self.path / f"{name}.npy", array)
        self.meta.update(extra)
        self.meta.update(status="complete", layout="arrays", periods_done=arrays["reward"].shape[1])
        self.meta["calls"] = [c for c in self.manifest["calls"] if c["trial_periods"]]
        self.meta["untimed_trial_periods"] = self.manifest.get("untimed_trial_periods", 0)
        write_json(self.path / "run.json", self.meta)
        shutil.rmtree(self.path / "chunks", ignore_errors=True)
        shutil.rmtree(self.path / "checkpoints", ignore_errors=True)
        (self.path / MANIFEST).unlink(missing_ok=True)


def assemble_chunks(path: Path, manifest: dict, n_trials: int, lanes: int, n_modules: int) -> dict:
    """Join the manifest's chunks: every trial's periods up to the least-advanced block (a block
    with no chunk yet gives every trial 0 periods).
    """
    n_blocks = -(-n_trials // lanes)
    blocks = manifest["blocks"]
    done = min((blocks.get(str(b), {}).get("periods_done", 0) for b in range(n_blocks)), default=0)
    parts: dict[str, list] = {name: [] for name in ARRAYS}
    for b in range(n_blocks):
        chunks = blocks.get(str(b), {}).get("chunks", [])
        for name in ARRAYS:
            pieces = [np.load(path / "chunks" / c / f"{name}.npy") for c in chunks]
            n = min(lanes, n_trials - b * lanes)
            joined = np.concatenate(pieces, axis=1) if pieces else None
            if joined is None:
                dtype, tail = ARRAYS[name]
                tail = tuple(n_modules if d == "modules" else d for d in tail)
                joined = np.zeros((n, 0, *tail), dtype)
            parts[name].append(joined[:, :done])
    return {name: np.concatenate(p) for name, p in parts.items()}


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


def read_csv_rows(path: Path) -> list[dict]:
    """A CSV file's rows as dicts of strings."""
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
    if "faults" in row:  # (the columns of runs with faults or a reward path: EXTRA_FIELDS)
        out["faults"] = tuple(row["faults"].split())
    for key in ("reward_delay", "reward_noise"):
        if key in row:
            out[key] = float(row[key] or 0.0)
    for key in ("initial_phase", "reward_unit"):  # (where not the defaults: spec.learner_columns)
        if not row.get(key):
            out.pop(key, None)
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


def run_as_sweep(run: Run) -> SweepResults:
    """A run folder seen as the one-cell sweep it is (`mjx-atron run` runs one: spec.RunRequest),
    its manifest made from run.json: what a sweep's readers (the report) need of a run.
    """
    cfg, name = run.meta["config"], f"{run.robot}__{run.meta['config'].get('physics', '')}"
    timing = run.meta.get("timing", {})
    n = len(run.trials)
    manifest = {
        "format": "mjx-atron-sweep/1",
        "name": run.path.name,
        "status": run.meta.get("status"),
        "minutes": cfg.get("minutes"),
        "n_periods": cfg.get("n_periods"),
        "period_s": cfg.get("period_s"),
        "seed": cfg.get("seed"),
        "n_trials": n,
        "trial_hours": n * float(cfg.get("minutes") or 0.0) / 60.0,
        "command": cfg.get("command"),
        "environment": run.meta.get("environment"),
        "wall_s": timing.get("wall_s"),
        "calls": run.meta.get("calls"),
        "groups": {name: {"folder": ".", "status": run.meta.get("status")}},
    }
    cells: dict[int, dict] = {}  # the cell of its trials (one for `run`), as cells.csv has it
    for t in run.trials:
        c = cells.setdefault(int(t.get("cell") or 0), {
            "cell": int(t.get("cell") or 0), "robot": t["robot"],
            "physics": t.get("physics") or cfg.get("physics"), "strategy": t["strategy"],
            "alpha": t["alpha"], "epsilon": t["epsilon"],
            "q_init": " ".join(f"{v:g}" for v in t.get("q_init") or []),
            "trials": 0, "group": name,
        })  # fmt: skip
        c["trials"] += 1
    manifest["groups"][name]["cells"] = sorted(cells)
    return SweepResults(path=run.path, manifest=manifest, cells=list(cells.values()),
                        runs={name: run})  # fmt: skip


def load_sweep_results(path: Path) -> SweepResults:
    manifest = json.loads((path / "sweep.json").read_text())
    if manifest.get("format") != "mjx-atron-sweep/1":
        raise RunFolderError(f"{path}: unknown sweep format {manifest.get('format')!r}")
    runs = {
        g: load_run(path / info["folder"])
        for g, info in manifest["groups"].items()
        if (path / info["folder"] / "run.json").is_file()
    }
    return SweepResults(path, manifest, read_csv_rows(path / "cells.csv"), runs)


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
    if meta.get("layout") == "parts":
        raise RunFolderError(
            f"{path} is a run over {meta.get('processes')} processes that has not finished (its "
            "parts are in parts/); finish it with --resume"
        )
    trials = [_trial_row(r) for r in read_csv_rows(path / "trials.csv")]
    modules = read_csv_rows(path / "modules.csv")
    if meta.get("layout") == "chunks":  # running, or stopped before the end: the chunks so far
        manifest_path = path / MANIFEST
        manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else None
        arrays = assemble_chunks(
            path, manifest or {"blocks": {}}, len(trials), meta["lanes"], len(modules)
        )
    else:
        arrays = {name: np.load(path / f"{name}.npy") for name in ARRAYS if name != "diverged"}
        diverged = path / "diverged.npy"
        arrays["diverged"] = (
            np.load(diverged) if diverged.is_file() else np.zeros(arrays["reward"].shape, bool)
        )
    return Run(
        path=path,
        meta=meta,
        trials=trials,
        modules=modules,
        **arrays,
    )
