"""The ground truth of a sweep's groups: their controller landscapes, cached in the sweep folder.

A group's (robot, physics) landscape (``mjx_atron.study.landscape``) holds every controller when
3^k <= the limit, else a uniform sample plus every controller a trial ended on. It is cached in
``SWEEP/landscapes/`` as ``landscape-ROBOT-PHYSICS.csv/.json`` and read from there when it fits;
computing it runs physics (minutes on a CPU), continuing from a ``.partial.npz`` checkpoint
beside it. Its optimal set, the controllers within TOLERANCE of the best, defines convergence.
``prepare_landscapes`` fills the cache from a sweep file before its groups have run.

Where the sweep file asks for it (``refine = K``, ``refine_repeats = R``; ``report --refine``
overrides), a landscape gets its second stage (``mjx_atron.study.refine``): the screen's best K
and every controller a trial ended on run R more times, the optimal set is cut from those means
and the best is theirs; it is cached beside the landscape as ``landscape-ROBOT-PHYSICS.refined
.csv`` and completed (only the controllers it lacks run) when later trials end elsewhere.

The report (``mjx_atron.analysis.report``) reads its ground truth from here, and raises this
module's ReportError, which ``prepare_landscapes`` raises too.
"""

from __future__ import annotations

import csv
import json
import math
import re
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjx_atron.core.defaults import PERIOD_S, REWARD, SETTLE_S
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.actions import ACTION_LETTERS, code_to_letters, letters_to_code
from mjx_atron.sim.presets import PRESETS, UNRECORDED_MOTOR_KV
from mjx_atron.study import landscape as ls
from mjx_atron.study import refine as second_stage
from mjx_atron.study.refine import Refinement
from mjx_atron.study.spec import REFINE_REPEATS, SweepError, apply_overrides, load_sweep
from mjx_atron.study.spec import refine_settings as parse_refine_settings

TOLERANCE = 0.10  # the optimal set: controllers within 10% of the best


class ReportError(ValueError):
    """A folder that cannot be reported on (or its ground truth computed), or a report folder that
    exists; one line.
    """


def safe_name(name: str) -> str:
    """A name as a file name's part: runs of other characters than letters, digits and ._- as _."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name))


def log_to_stderr(msg: str) -> None:
    """The default log: a line on stderr, flushed."""
    print(msg, file=sys.stderr, flush=True)


def json_ready(obj):
    """JSON-ready: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


@dataclass
class GroundTruth:
    """A controller landscape, read from the cache or just computed."""

    robot: str
    physics: str
    controllers: list[str]
    mean_velocity: np.ndarray
    std_velocity: np.ndarray
    optimal: np.ndarray
    enumerated: bool
    space: int
    tolerance: float
    periods: int
    repeats: int
    wall_s: float  # every call's that computed it (resumes from a checkpoint included)
    origin: str = "cached"  # or "computed"
    calls: int = 1
    files: tuple = ()
    refinement: Refinement | None = None  # the second stage, where one ran (optimal is its)

    def order(self) -> np.ndarray:
        """The controllers by screened velocity, fastest first."""
        return np.argsort(-self.mean_velocity, kind="stable")

    @property
    def codes(self) -> np.ndarray:
        return np.array([letters_to_code(c) for c in self.controllers], np.int64)

    @property
    def optimal_codes(self) -> np.ndarray:
        return self.codes[self.optimal]

    @property
    def optimal_letters(self) -> list[str]:
        return [self.controllers[i] for i in self.order() if self.optimal[i]]

    @property
    def best(self) -> tuple[str, float]:
        """The best controller and its velocity: the second stage's where there is one."""
        r = self.refinement
        if r is not None:
            return code_to_letters(r.best, len(self.controllers[0])), float(r.mean[0])
        i = int(self.order()[0])
        return self.controllers[i], float(self.mean_velocity[i])

    def velocity_of(self, codes) -> np.ndarray:
        """Landscape mean velocity of each code (the second stage's where it ran the controller;
        NaN where the controller was not evaluated).
        """
        lookup = dict(zip(self.codes.tolist(), self.mean_velocity.tolist(), strict=True))
        if self.refinement is not None:
            lookup |= dict(zip(self.refinement.codes.tolist(), self.refinement.mean.tolist(),
                               strict=True))  # fmt: skip
        codes = np.asarray(codes, np.int64)
        return np.vectorize(lambda c: lookup.get(int(c), np.nan), otypes=[float])(codes)

    @property
    def method(self) -> str:
        return "enumerated" if self.enumerated else "sampled uniformly, plus extras"


def landscape_paths(sweep_dir: Path, robot: str, physics: str) -> tuple[Path, Path]:
    """The cached landscape's CSV and JSON of (robot, physics) in sweep_dir/landscapes."""
    stem = f"landscape-{safe_name(robot)}-{safe_name(physics)}"
    folder = Path(sweep_dir) / "landscapes"
    return folder / f"{stem}.csv", folder / f"{stem}.json"


def refined_path(csv_path: Path) -> Path:
    """The second stage's CSV beside a cached landscape's CSV."""
    return csv_path.with_suffix(".refined.csv")


def landscape_checkpoint(sweep_dir: Path, robot: str, physics: str) -> Path:
    """Where a landscape being computed into sweep_dir/landscapes keeps its progress."""
    return landscape_paths(sweep_dir, robot, physics)[0].with_suffix(".partial.npz")


def write_landscape_cache(land: GroundTruth, csv_path: Path, json_path: Path, extra: dict):
    """The landscape's CSV and JSON (with `extra` in it), and its second stage's CSV where it has
    one (else any earlier one is removed: it belonged to another screen).
    """
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    ls.write_landscape_csv(land, csv_path)
    r, refined = land.refinement, refined_path(csv_path)
    if r is not None:
        second_stage.write_csv(r, len(land.controllers[0]), refined)
    else:
        refined.unlink(missing_ok=True)
    meta = {
        "robot": land.robot,
        "physics": land.physics,
        "controllers_evaluated": len(land.controllers),
        "controller_space": land.space,
        "method": land.method,
        "periods": land.periods,
        "repeats": land.repeats,
        "tolerance": land.tolerance,
        "best": land.best[0],
        "best_velocity": land.best[1],
        "optimal": land.optimal_letters,
        "wall_s": land.wall_s,
        "calls": land.calls,
    }
    # (extra: what the landscape's computation knew; a rewritten cache's own keys are its own)
    meta |= {k: v for k, v in extra.items() if k not in meta and k != "refined"}
    if r is not None:
        meta["refined"] = second_stage.summary(r, len(land.controllers[0]))
    json_path.write_text(json.dumps(json_ready(meta), indent=2) + "\n")


def read_landscape_cache(
    csv_path: Path, json_path: Path, n_active: int
) -> tuple[GroundTruth, dict]:
    """A cached landscape and the JSON it was read from (its morphology, its sample); ValueError
    if the files are not a landscape of n_active modules.
    """
    meta = json.loads(json_path.read_text())
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{csv_path} holds no controllers")
    controllers = [r["controller"].strip() for r in rows]
    if any(len(c) != n_active or set(c) - set(ACTION_LETTERS) for c in controllers):
        raise ValueError(f"{csv_path}: controllers are not {n_active} letters of S, R, L")
    method = str(meta.get("method", "enumerated"))
    land = GroundTruth(
        robot=str(meta.get("robot", "")),
        physics=str(meta.get("physics", "")),
        controllers=controllers,
        mean_velocity=np.array([float(r["mean_velocity"]) for r in rows]),
        std_velocity=np.array([float(r["std_velocity"]) for r in rows]),
        optimal=np.array([r["optimal"].strip() in ("1", "True", "true") for r in rows]),
        enumerated=method.startswith("enumerated"),
        space=int(meta.get("controller_space", 3**n_active)),
        tolerance=float(meta.get("tolerance", TOLERANCE)),
        periods=int(meta.get("periods", 0)),
        repeats=int(meta.get("repeats", 0)),
        wall_s=float(meta.get("wall_s", 0.0)),
        origin="cached",
        calls=int(meta.get("calls", 1)),
        files=(csv_path, json_path),
    )
    refined = refined_path(csv_path)
    if "refined" in meta and refined.is_file():
        info = meta["refined"]
        land.refinement = second_stage.read_csv(refined, int(info["runs_each"]),
                                                float(info.get("tolerance", land.tolerance)),
                                                int(info.get("top_k", 0)))  # fmt: skip
        land.files += (refined,)
    return land, meta


def cache_settings_differ(land: GroundTruth, k: int, limit, periods, repeats,
                          sample_size=None) -> str:  # fmt: skip
    """How a cached landscape falls short of, or differs from, the settings asked ('' where it
    does not): more repeats or a larger sample than asked are not flagged.
    """
    out = []
    if land.periods != periods:
        out.append(f"{land.periods} periods a run, not {periods}")
    if land.repeats < repeats:
        out.append(f"{land.repeats} repeats, fewer than the {repeats} asked")
    if not land.enumerated:
        if 3**k <= limit:
            out.append(f"a sample of the {3**k} controllers, not all of them")
        elif sample_size is not None:
            if int(sample_size) < limit:
                out.append(f"a sample of {sample_size} controllers, fewer than the {limit} asked")
        elif not set(ls.sampled_codes(k, limit).tolist()) <= set(land.codes.tolist()):
            # a cache from before sample_size was recorded
            out.append(f"not the sample of {limit} that --landscape-limit {limit} draws")
    return "; ".join(out)


def trial_config(config: dict) -> TrialConfig:
    """The TrialConfig of a landscape: the sweep's period, settle time and reward, and the
    engine the report was asked to compute landscapes with (not the run's: `landscape_engine`).
    """
    return TrialConfig(
        period_s=float(config.get("period_s", PERIOD_S)),
        settle_s=float(config.get("settle_s", SETTLE_S)),
        reward=str(config.get("reward", REWARD)),
        engine=str(config.get("landscape_engine", "jax")),
    )


def compute_ground_truth(morph, physics, config: dict, limit, extra, periods, repeats,
                         checkpoint=None, log=None) -> GroundTruth:  # fmt: skip
    """Run mjx_atron.study.landscape for one robot (minutes on a CPU), continuing from and
    saving to `checkpoint` (landscape.CheckpointError when it belongs to other settings).
    """
    land = ls.compute_landscape(
        morph,
        physics,
        periods=periods,
        repeats=repeats,
        limit=limit,
        extra=extra,
        tolerance=TOLERANCE,
        config=trial_config(config),
        checkpoint=checkpoint,
        log=log,
    )
    mean, std, opt = land.mean_velocity, land.std_velocity, land.optimal
    controllers, enumerated, wall = land.controllers, land.enumerated, land.wall_s
    return GroundTruth(
        robot=morph.name,
        physics=physics,
        controllers=list(controllers),
        mean_velocity=np.asarray(mean, float),
        std_velocity=np.asarray(std, float),
        optimal=np.asarray(opt, bool),
        enumerated=bool(enumerated),
        space=3 ** int(morph.active.sum()),
        tolerance=TOLERANCE,
        periods=periods,
        repeats=repeats,
        wall_s=float(wall),
        origin="computed",
        calls=land.calls,
    )


def sweep_refine_settings(sweep_dir: Path) -> tuple[int, int]:
    """(refine, refine_repeats) of a sweep folder's sweep.toml with its recorded `--set`
    overrides: (0, REFINE_REPEATS) where it has none (a run folder); ReportError where they are
    invalid. Only these two keys are read, so a sweep file the package no longer parses still
    reports.
    """
    toml, manifest = Path(sweep_dir) / "sweep.toml", Path(sweep_dir) / "sweep.json"
    if not toml.is_file():
        return 0, REFINE_REPEATS
    try:
        data = tomllib.loads(toml.read_text())
        if manifest.is_file():
            overrides = json.loads(manifest.read_text()).get("overrides", [])
            mine = [o for o in overrides
                    if str(o).partition("=")[0].strip() in ("refine", "refine_repeats")]
            data = apply_overrides(data, mine, str(toml))  # fmt: skip
        return parse_refine_settings(data, str(toml))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise ReportError(f"{toml}: cannot read its refine settings: {e}") from None
    except SweepError as e:
        raise ReportError(str(e)) from None


def recorded_motor_kv(cfg: dict) -> float:
    """The servo gain a run.json's or a landscape cache's config records (10 where it predates
    the key: every preset's gain then).
    """
    return float(cfg.get("motor_kv", UNRECORDED_MOTOR_KV))


def servo_mismatch(cfg: dict, physics: str) -> str:
    """'' where the trials ran the gain this version's `physics` preset has; else why what is
    computed now would not be their physics.
    """
    ran, now = recorded_motor_kv(cfg), PRESETS[physics].motor_kv
    if ran == now:
        return ""
    return (f"the trials ran the servo kv = {ran:g}, "
            f"this version's `{physics}` preset has kv = {now:g}")


def with_second_stage(land: GroundTruth | None, morph, cfg: dict, extra: list[str],
                      refine_top: int, refine_repeats: int, log) -> str:  # fmt: skip
    """Give a landscape its second stage (study/refine.py), or complete the one it has, where
    refine_top > 0 asks for one: the screen's refine_top best and every controller in `extra`
    (those the trials ended on), refine_repeats runs each (a refinement with more runs is kept
    as it is). The optimal set becomes the second stage's, and the cache beside `land.files` is
    rewritten. Returns a note ('' where nothing ran).
    """
    if land is None or refine_top <= 0:
        return ""
    include = [letters_to_code(e) for e in extra]
    r = land.refinement
    repeats = max(refine_repeats, r.runs) if r is not None else refine_repeats
    if r is not None and r.runs >= refine_repeats and not r.lacks(land.codes, land.mean_velocity,
                                                                   refine_top, include):
        return ""  # (it holds every controller asked, with as many runs or more)
    why = servo_mismatch(cfg, land.physics) if land.physics in PRESETS else ""
    if why:  # runs computed now would not be the trials' physics
        return f"; no second stage: {why}"
    known = r if r is not None and r.runs == repeats else None
    lacking = "all" if known is None else len(known.lacks(land.codes, land.mean_velocity,
                                                          refine_top, include))  # fmt: skip
    log(f"{land.robot} ({land.physics}): second stage of the landscape, {lacking} of the "
        f"screen's best {refine_top} and the trials' final controllers x {repeats} runs ...")
    try:
        r, wall = ls.refine_landscape(morph, land.physics, land.periods, land.codes,
                                      land.mean_velocity, refine_top, repeats, include, TOLERANCE,
                                      trial_config(cfg), known=known, log=log)  # fmt: skip
    except Exception as e:  # noqa: BLE001 - the screen is still a landscape: used, saying why
        log(f"{land.robot} ({land.physics}): the second stage failed: {e}")
        return f"; its second stage could not be computed ({type(e).__name__}: {e})"
    land.refinement = r
    land.optimal = np.isin(land.codes, r.codes[r.optimal])
    note = f"; its second stage ({len(r.codes)} controllers x {r.runs} runs) ran in {wall:.0f} s"
    if len(land.files) >= 2:
        csv_path, json_path = land.files[:2]
        try:
            meta = json.loads(json_path.read_text())
            write_landscape_cache(land, csv_path, json_path, meta)
            land.files = (csv_path, json_path, refined_path(csv_path))
            note += " and cached"
        except (OSError, ValueError) as e:
            note += f"; could not cache it ({e})"
    return note


def cached_or_computed(sweep_dir: Path, group: str, robot: str, physics: str, morph, cfg: dict,
                       extra: list[str], limit, periods, repeats, log, refine_top: int = 0,
                       refine_repeats: int = REFINE_REPEATS):  # fmt: skip
    """The ground truth of one group (`group` names it in the log) of a sweep folder: its cached
    landscape where that fits the group and holds every controller in `extra` (those its trials
    ended on), else one computed into the cache; with its second stage where refine_top asks for
    one (with_second_stage). Returns (landscape or None, a note saying where it came from).
    """
    land, note = _cached_or_computed(sweep_dir, group, robot, physics, morph, cfg, extra, limit,
                                     periods, repeats, log)  # fmt: skip
    return land, note + with_second_stage(land, morph, cfg, extra, refine_top, refine_repeats, log)


def _cached_or_computed(sweep_dir: Path, group: str, robot: str, physics: str, morph, cfg: dict,
                        extra: list[str], limit, periods, repeats, log):  # fmt: skip
    """cached_or_computed without the second stage."""
    k = int(morph.active.sum())
    note = ""
    ran_kv = recorded_motor_kv(cfg)
    csv_path, json_path = landscape_paths(sweep_dir, robot, physics)
    if csv_path.is_file() and json_path.is_file():
        try:
            land, meta = read_landscape_cache(csv_path, json_path, k)
            if "morphology" in meta and meta["morphology"] != morph.to_dict():
                raise ValueError("it was computed for a different morphology")
            cached_kv = recorded_motor_kv(meta.get("config", {}))
            if cached_kv != ran_kv:
                raise ValueError(f"it was computed with the servo kv = {cached_kv:g}, the "
                                 f"trials ran kv = {ran_kv:g}")  # fmt: skip
            lacks = [] if land.enumerated else sorted(set(extra) - set(land.controllers))
            if lacks:  # (an earlier report's trials had not ended there yet)
                raise ValueError(f"it lacks {len(lacks)} controller(s) the trials ended on, "
                                 f"e.g. {lacks[0]}")  # fmt: skip
            note = f"read from the cache `{csv_path.relative_to(sweep_dir)}`"
            other = cache_settings_differ(land, k, limit, periods, repeats, meta.get("sample_size"))
            if other:  # hours of compute, maybe: used and said so, never replaced unasked
                note += (f"; it was computed with other settings ({other}): remove "
                         f"`{csv_path.name}` and `{json_path.name}` to compute it with "
                         f"these")  # fmt: skip
                log(f"{group}: the cached landscape was computed with other settings: {other}")
            return land, note
        except (ValueError, KeyError, OSError) as e:
            note = f"the cached landscape was not used ({e}); recomputed. "
            log(f"{group}: cached landscape not used: {e}")
    why = servo_mismatch(cfg, physics)
    if why:  # a landscape computed now would not be the trials' physics
        log(f"{group}: no landscape: {why}")
        return None, f"{note}not computed: {why}"
    space = 3**k
    what = f"all {space}" if space <= limit else f"{limit} sampled + {len(extra)} final"
    log(
        f"computing the landscape of {robot} ({physics}): {what} controllers x "
        f"{repeats} repeats x {periods} periods (cached in {csv_path.parent}) ..."
    )
    land, computed = compute_into_cache(
        morph, physics, cfg, limit, extra, periods, repeats, morph.active_names, sweep_dir, log
    )
    return land, note + computed


def compute_into_cache(morph, physics, cfg, limit, extra, periods, repeats, active, sweep_dir,
                       log):  # fmt: skip
    """Compute a landscape and cache it in sweep_dir/landscapes: (landscape or None, a note)."""
    csv_path, json_path = landscape_paths(sweep_dir, morph.name, physics)
    # An interrupted computation (a GPU call's time limit, say) continues from here next time.
    partial = landscape_checkpoint(sweep_dir, morph.name, physics)
    try:
        partial.parent.mkdir(parents=True, exist_ok=True)
        checkpoint = partial
    except OSError:
        checkpoint = None  # a read-only folder: computed all the same, and not cached (below)
    try:
        land = compute_ground_truth(morph, physics, cfg, limit, extra, periods, repeats,
                                    checkpoint=checkpoint, log=log)  # fmt: skip
    except ls.CheckpointError as e:  # hours of compute, maybe: kept, never overwritten unasked
        log(f"{morph.name} ({physics}): {e}")
        return None, f"could not be computed: {e}; {_stale_checkpoint_hint(partial)}"
    except Exception as e:  # noqa: BLE001 - the report renders without a landscape, saying why
        log(f"{morph.name} ({physics}): landscape failed: {e}")
        return None, f"could not be computed: {type(e).__name__}: {e}"
    note = f"computed now in {land.wall_s:.0f} s" + (
        f" over {land.calls} calls" if land.calls > 1 else ""
    )
    extra_meta = {
        "active_modules": active,
        "extras": extra if not land.enumerated else [],
        "sample_size": None if land.enumerated else limit,
        "config": {k: cfg.get(k) for k in ("period_s", "settle_s", "reward", "timestep")}
        | {"motor_kv": PRESETS[physics].motor_kv},
        "morphology": morph.to_dict(),
    }
    try:
        write_landscape_cache(land, csv_path, json_path, extra_meta)
        # A sampled one keeps its sample's checkpoint: trials that end on controllers it lacks
        # (a report of an unfinished sweep was cached) add just those later.
        for f in ls.checkpoint_files(partial)[0 if land.enumerated else 1 :]:
            f.unlink(missing_ok=True)
        land.files = (csv_path, json_path)
        note += f" and cached in `{csv_path.relative_to(sweep_dir)}`"
    except OSError as e:
        note += f"; could not cache it ({e.strerror})"
    return land, note


def _stale_checkpoint_hint(partial: Path) -> str:
    extras = ls.checkpoint_files(partial)[1]
    also = f" and `{extras.name}` beside it" if extras.exists() else ""
    return (f"it is kept: rerun with its settings (e.g. `--landscape-limit`) to continue it, or "
            f"remove it{also} to start anew")  # fmt: skip


def _sample_into_checkpoint(morph, physics, cfg, limit, periods, repeats, sweep_dir, log) -> str:
    """Compute the sample of a sampled landscape into its checkpoint in sweep_dir/landscapes,
    where the report's landscape continues from it: a note saying what was done.
    """
    partial = landscape_checkpoint(sweep_dir, morph.name, physics)
    before = ls.checkpoint_progress(partial)
    partial.parent.mkdir(parents=True, exist_ok=True)
    args = dict(periods=periods, repeats=repeats, limit=limit, config=trial_config(cfg), log=log)
    try:
        wall = ls.precompute_sample(morph, physics, checkpoint=partial, **args)
    except ls.CheckpointError as e:
        raise ReportError(f"{e}; {_stale_checkpoint_hint(partial)}") from None
    if before and before[0] == before[1]:  # (of these settings, or it would have raised)
        return f"its sample of {limit} is computed already (`{partial.name}`)"
    return f"its sample of {limit} is computed ({wall:.0f} s of compute) in `{partial.name}`"


def prepare_landscapes(
    sweep_dir,
    landscape_limit: int = 729,
    landscape_periods: int = 3,
    landscape_repeats: int = 2,
    log=log_to_stderr,
    groups: list[str] | None = None,
    engine: str = "jax",
    refine: int | None = None,
    refine_repeats: int | None = None,
) -> list[str]:
    """Compute the ground truth of every group in a sweep folder's sweep.toml into its
    landscapes/ cache, whether the group has run yet or not, so that the report only reads it.

    A group whose 3^k controllers exceed landscape_limit gets its uniform sample of
    landscape_limit controllers computed into the landscape's checkpoint: the report continues
    from it, adding the controllers its trials ended on. Where the sweep file has `refine`, an
    enumerated landscape gets its second stage of the screen's best (the report adds the
    controllers the trials end on), a sampled one gets it in the report. groups: those groups
    (ROBOT__PHYSICS) alone, e.g. to use two CPU cores with two processes. refine,
    refine_repeats: None for the sweep file's. Returns one line per group saying what was done.
    """
    sweep_dir = Path(sweep_dir)
    if not (sweep_dir / "sweep.json").is_file() or not (sweep_dir / "sweep.toml").is_file():
        raise ReportError(f"{sweep_dir} is not a sweep folder (no sweep.json and sweep.toml)")
    try:
        overrides = json.loads((sweep_dir / "sweep.json").read_text()).get("overrides", [])
        sweep = load_sweep(sweep_dir / "sweep.toml", overrides)
    except SweepError as e:
        raise ReportError(str(e)) from None
    refine = sweep.refine if refine is None else refine
    refine_repeats = sweep.refine_repeats if refine_repeats is None else refine_repeats
    in_sweep = sweep.groups()
    unknown = sorted(set(groups or ()) - set(in_sweep))
    if unknown:
        raise ReportError(f"no group {', '.join(unknown)} in {sweep_dir / 'sweep.toml'} (its "
                          f"groups: {', '.join(in_sweep)})")  # fmt: skip
    lines = []
    for name, cells in in_sweep.items():
        morph, physics = sweep.morphologies[cells[0].robot], cells[0].physics
        if groups is not None and name not in groups:
            continue
        csv_path, json_path = landscape_paths(sweep_dir, morph.name, physics)
        active = morph.active_names
        space = 3 ** len(active)
        if csv_path.is_file() and json_path.is_file():
            lines.append(f"{name}: cached already")
            continue
        cfg = {"period_s": sweep.period_s, "settle_s": sweep.settle_s, "reward": sweep.reward,
               "timestep": PRESETS[physics].timestep, "landscape_engine": engine,
               "motor_kv": PRESETS[physics].motor_kv}  # (trials not run yet: this version's)
        if space > landscape_limit:
            log(f"computing the sample of the landscape of {morph.name} ({physics}): "
                f"{landscape_limit} of {space} controllers x {landscape_repeats} repeats x "
                f"{landscape_periods} periods ...")  # fmt: skip
            note = _sample_into_checkpoint(morph, physics, cfg, landscape_limit, landscape_periods,
                                           landscape_repeats, sweep_dir, log)  # fmt: skip
            then = " and runs its second stage" if refine else ""
            lines.append(f"{name}: 3^{len(active)} = {space} controllers > {landscape_limit}: "
                         f"{note}; the report adds the controllers its trials end on"
                         f"{then}")  # fmt: skip
            continue
        log(f"computing the landscape of {morph.name} ({physics}): all {space} controllers x "
            f"{landscape_repeats} repeats x {landscape_periods} periods ...")  # fmt: skip
        land, note = compute_into_cache(morph, physics, cfg, landscape_limit, [],
                                        landscape_periods, landscape_repeats, active, sweep_dir,
                                        log)  # fmt: skip
        if land is None:
            raise ReportError(f"{name}: the landscape {note}")
        # (the report completes the second stage with the controllers the trials end on)
        note += with_second_stage(land, morph, cfg, [], refine, refine_repeats, log)
        lines.append(f"{name}: {note}")
    return lines


__all__ = [
    "TOLERANCE",
    "GroundTruth",
    "ReportError",
    "cache_settings_differ",
    "cached_or_computed",
    "compute_ground_truth",
    "refined_path",
    "sweep_refine_settings",
    "with_second_stage",
    "compute_into_cache",
    "json_ready",
    "landscape_checkpoint",
    "landscape_paths",
    "log_to_stderr",
    "prepare_landscapes",
    "read_landscape_cache",
    "safe_name",
    "trial_config",
    "write_landscape_cache",
]
