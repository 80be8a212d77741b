"""Ground truth of gaits: the velocity of every fixed controller (one action per active module).

Each controller runs from the settled robot for `periods` learning periods; the first is
dropped as the transient out of standing still, the rest are its velocity samples. Each repeat
starts from the robot turned to a random heading on the floor: the physics is deterministic, so
repeats differ only by that (an exact symmetry of a flat floor) and the rounding it brings, and
their spread shows how sensitive a gait is to tiny perturbations. The optimal set is every
controller whose mean velocity is within `tolerance` (relative) of the best, so symmetric twins
are all in it. Where 3^k controllers are too many, a uniform random sample is evaluated, then
every controller named in `extra` (e.g. those learning trials ended on) that the sample lacks.
The two parts have headings of their own and checkpoints of their own, so the sample, which
does not depend on any trial, can be computed before the trials have run
(`precompute_sample`), and the extras are added in a few batches once they are known.

A long landscape (the walker's 531,441 controllers) is checkpointed: the runs done so far go
to a `.partial.npz` file after the first batch and then every `save_every_s`, and the same
call with the same checkpoint continues from there, in the batches it was started with, so its
numbers are those of an uninterrupted computation.
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.batch import programs
from mjx_atron.core.trial import Trial, TrialConfig
from mjx_atron.sim.actions import ACTION_LETTERS, codes_to_digits, letters_to_code
from mjx_atron.sim.mjx import mjx
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import Morphology
from mjx_atron.sim.presets import DEFAULT_PRESET, UNRECORDED_MOTOR_KV
from mjx_atron.study import refine as second_stage
from mjx_atron.study.refine import Refinement, refine


@dataclass
class Landscape:
    robot: str
    physics: str
    controllers: list[str]  # letters, one per active module in module order
    mean_velocity: np.ndarray  # m/s
    std_velocity: np.ndarray  # over periods and repeats
    optimal: np.ndarray  # bool
    enumerated: bool  # all 3^k controllers (else a sample plus extras)
    space: int  # 3^k
    tolerance: float
    periods: int
    repeats: int
    wall_s: float  # of every call that computed it (a resumed one's earlier calls included)
    calls: int = 1  # commands it took: 1 + resumes from a checkpoint
    warmup: int = 0  # periods of random controllers each run began with (0: from the spawn pose)
    refinement: Refinement | None = None  # the second stage, when one ran (study/refine.py)

    def order(self) -> np.ndarray:
        return np.argsort(-self.mean_velocity, kind="stable")


def write_landscape_csv(land, path: Path) -> None:
    """landscape.csv, fastest first, of any landscape-like object (controllers, velocities,
    optimal flags, order()).
    """
    with open(path, "w") as f:
        f.write("controller,mean_velocity,std_velocity,optimal\n")
        for i in land.order():
            f.write(
                f"{land.controllers[i]},{land.mean_velocity[i]:.6g},"
                f"{land.std_velocity[i]:.6g},{int(land.optimal[i])}\n"
            )


def letters(codes: np.ndarray) -> list[str]:
    return ["".join(ACTION_LETTERS[a] for a in row) for row in codes]


def _digits(codes, n_active: int) -> np.ndarray:
    """(C, n_active) int32 actions of integer codes (the dtype the checkpoint digests)."""
    return codes_to_digits(codes, n_active).astype(np.int32)


def sampled_codes(n_active: int, limit: int, seed: int = 0) -> np.ndarray:
    """`limit` distinct controllers of 3^n_active drawn uniformly, as sorted integer codes."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(3**n_active, size=limit, replace=False).astype(np.int64))


def extra_codes(extra, sample: np.ndarray) -> np.ndarray:
    """The integer codes of the controllers named in `extra` that `sample` lacks, sorted."""
    return np.array(sorted({letters_to_code(e) for e in extra} - set(sample.tolist())), np.int64)


def controller_space(n_active: int, limit: int, extra=(), seed: int = 0):
    """(codes (C, k) int, enumerated): all 3^k controllers, or `limit` sampled plus extras."""
    space = 3**n_active
    if space <= limit:
        return np.array(list(itertools.product(range(3), repeat=n_active)), np.int32), True
    sample = sampled_codes(n_active, limit, seed)
    return _digits(np.sort(np.concatenate([sample, extra_codes(extra, sample)])), n_active), False


PARTIAL = "landscape.partial.npz"  # the checkpoint in a `landscape` output folder


class CheckpointError(ValueError):
    """A landscape checkpoint that belongs to another computation, or cannot be read."""


def _digest(*parts: bytes | np.ndarray) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else np.ascontiguousarray(p).tobytes())
    return h.hexdigest()[:16]


def _load_checkpoint(path: Path, settings: dict, n: int, periods: int):
    """(velocities so far, runs done, batch, seconds spent, calls) of a checkpoint of this
    computation, else raises.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            saved = json.loads(str(z["settings"]))
            out, done, batch = z["velocities"], int(z["done"]), int(z["batch"])
            # checkpoints from before these were kept: their time is unknown, counted as 0
            spent = float(z["spent_s"]) if "spent_s" in z.files else 0.0
            calls = int(z["calls"]) if "calls" in z.files else 1
    except (OSError, ValueError, KeyError) as e:
        raise CheckpointError(f"cannot read the landscape checkpoint {path}: {e}") from None
    differ = sorted(k for k in settings.keys() | saved.keys() if settings.get(k) != saved.get(k))
    if "config" in differ and _same_config(settings.get("config"), saved.get("config")):
        differ.remove("config")  # one config, its repr from before a field was added
    if differ:
        was = ", ".join(f"{k}={saved[k]!r}" if k in saved else f"no {k}" for k in differ
                        if k != "runs")  # fmt: skip
        was = f": it has {was}" if was else ""
        raise CheckpointError(
            f"the landscape checkpoint {path} was started with other settings "
            f"({', '.join(differ)} differ{was})"
        )
    if out.shape != (n, periods) or not 0 <= done <= n or batch < 1:
        raise CheckpointError(f"the landscape checkpoint {path} is damaged (shape {out.shape})")
    return out, done, batch, spent, calls


def _config_of(text) -> TrialConfig | None:
    """The TrialConfig a checkpoint's `repr` names (its keywords read as literals, never run);
    None where the text is no such repr.
    """
    try:
        call = ast.parse(str(text), mode="eval").body
        if not (isinstance(call, ast.Call) and getattr(call.func, "id", "") == "TrialConfig"):
            return None
        return TrialConfig(**{kw.arg: ast.literal_eval(kw.value) for kw in call.keywords})
    except (SyntaxError, ValueError, TypeError):
        return None


def _same_config(ours, theirs) -> bool:
    """Whether two checkpoints' trial configs are one: equal as TrialConfigs, so that the repr of
    a checkpoint written before a field was added (its default then implied) still matches.
    """
    a, b = _config_of(ours), _config_of(theirs)
    return a is not None and a == b


def checkpoint_progress(path: Path) -> tuple[int, int] | None:
    """(runs done, runs) of a landscape checkpoint; None where there is none to read."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(z["done"]), int(z["velocities"].shape[0])
    except (OSError, ValueError, KeyError):
        return None


def _save_checkpoint(
    path: Path, settings: dict, out: np.ndarray, done: int, batch: int, spent: float, calls: int
) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, velocities=out, done=done, batch=batch, settings=json.dumps(settings),
                 spent_s=spent, calls=calls)  # fmt: skip
    os.replace(tmp, path)  # a kill mid-write leaves the previous checkpoint whole


class Evaluator:
    """Runs fixed controllers of one robot in batches: one compiled program per batch size."""

    def __init__(self, morph: Morphology, physics: str, periods: int, config=None, warmup=0):
        self.morph = morph
        self.trial = Trial(build_robot(morph, physics), config or TrialConfig())
        self.periods = periods
        self.warmup = warmup
        self.active = np.flatnonzero(morph.active)
        self.earlier_s, self.calls = 0.0, 1  # of the last velocities(), see there
        self.batch = 0  # the batch size the last velocities() ran in
        self.peak_usage = np.zeros(2, np.int64)  # engine.usage's peaks over every batch run
        self._programs: dict[int, object] = {}  # compiled, by batch size (programs.py)

    def _batched(self, batch: int):
        """The vmapped evaluation of `batch` controllers (action, yaw[, warm]) -> velocities."""
        trial = self.trial.sized(batch)
        periods = self.periods
        qpos0 = jnp.asarray(trial.robot.mj_model.qpos0)

        def one(action, yaw, warm=None):
            # Turn the robot about the vertical through its spawn position, then settle.
            c, s = jnp.cos(yaw / 2), jnp.sin(yaw / 2)
            turn = jnp.array([c, 0.0, 0.0, s])
            quat = _quat_mul(turn, qpos0[3:7])
            qpos = qpos0.at[3:7].set(quat)
            d = trial.engine.make_data(trial.robot.mj_model, trial.mx, trial.worlds)
            d = d.replace(qpos=qpos.astype(d.qpos.dtype))
            d = mjx.forward(trial.mx, d)
            d = trial.run_physics(d, jnp.zeros(trial.n_modules, jnp.int32), trial.settle_steps)
            if warm is not None:  # the warm-up: a period of each of warm's (W, M) actions

                def warm_period(d, a):
                    return trial.run_physics(d, a, trial.period_steps), None

                d, _ = jax.lax.scan(warm_period, d, warm)

            def period(carry, _):
                d, peak = carry
                start = trial.com(d)
                d, used = trial.run_physics(d, action, trial.period_steps, usage=True)
                velocity = trial.distance(start, trial.com(d)) / trial.config.period_s
                return (d, jnp.maximum(peak, used)), velocity

            (_, peak), v = jax.lax.scan(period, (d, jnp.zeros(2, jnp.int32)), None, periods)
            return v, peak

        return trial, jax.vmap(one)

    def _run(self, a: np.ndarray, y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        args = (jnp.asarray(a), jnp.asarray(y)) + (() if w is None else (jnp.asarray(w),))
        trial = self.trial.sized(len(a))
        if len(a) not in self._programs:
            identity = f"{trial.fingerprint()}|{self.periods}"
            if self.warmup:
                identity += f"|warmup {self.warmup}"
            export = trial.engine.exportable and programs.exported_on(jax.default_backend())
            options = trial.engine.compiler_options if jax.default_backend() == "gpu" else {}
            _, fn = self._batched(len(a))
            self._programs[len(a)], _ = programs.compiled("landscape", identity, fn, args,
                                                          export=export,
                                                          compiler_options=options)  # fmt: skip
        velocities, peak = self._programs[len(a)](*args)
        peak = np.asarray(peak).max(axis=0)
        self.peak_usage = np.maximum(self.peak_usage, peak)
        trial.engine.check(peak, len(a))
        return np.asarray(velocities)

    def velocities(
        self,
        codes: np.ndarray,
        yaw: np.ndarray,
        batch: int,
        checkpoint: Path | None = None,
        settings: dict | None = None,
        save_every_s: float = 10.0,
        log: Callable[[str], None] | None = None,
        warm: np.ndarray | None = None,
    ) -> np.ndarray:
        """(C, periods) velocities of controllers codes (C, k), in batches of `batch`.

        checkpoint: a file to continue from (when it exists; its batch size is kept) and to
        save progress to; settings: what must match for a checkpoint to be continued.
        warm: (C, warmup, k) actions of the warm-up periods, when the evaluator has them.
        """
        n = len(codes)
        actions = np.zeros((n, self.morph.n_modules), np.int32)
        actions[:, self.active] = codes
        warm_actions = None
        if self.warmup:
            if warm is None or np.shape(warm) != (n, self.warmup, len(self.active)):
                raise ValueError(f"warm must be ({n}, {self.warmup}, {len(self.active)}) actions")
            warm_actions = np.zeros((n, self.warmup, self.morph.n_modules), np.int32)
            warm_actions[:, :, self.active] = warm
        out, start = np.zeros((n, self.periods), np.float32), 0
        # what a checkpoint continued from had recorded: seconds of earlier calls, calls so far
        self.earlier_s, self.calls = 0.0, 1
        if checkpoint is not None:
            runs = (codes, yaw) + (() if warm_actions is None else (warm_actions,))
            settings = dict(settings or {}, runs=_digest(*runs))
            if checkpoint.exists():
                out, start, batch, self.earlier_s, calls = _load_checkpoint(
                    checkpoint, settings, n, self.periods
                )
                self.calls = calls + 1
                if log:
                    log(f"continuing from {checkpoint.name}: {start:,} of {n:,} runs done")
        self.batch = batch
        t0, saved, first = time.perf_counter(), -math.inf, None  # the first batch is saved
        for s in range(start, n, batch):
            a, y = actions[s : s + batch], yaw[s : s + batch]
            w = None if warm_actions is None else warm_actions[s : s + batch]
            k = len(a)
            if k < batch:  # pad the last batch so every call uses one compiled shape
                a, y = _pad(a, batch), _pad(y, batch)
                w = None if w is None else _pad(w, batch)
            out[s : s + k] = self._run(a, y, w)[:k]
            now, done = time.perf_counter(), s + k
            if checkpoint is not None and (now - saved >= save_every_s or done == n):
                try:
                    spent = self.earlier_s + now - t0
                    _save_checkpoint(checkpoint, settings, out, done, batch, spent, self.calls)
                except OSError as e:  # computed all the same, only not resumable
                    if log:
                        log(f"cannot save the checkpoint {checkpoint}: {e.strerror}; going on")
                    checkpoint = None
                saved = now
                if log and done < n and first is None:
                    log(f"{done:,} of {n:,} runs ({done / n:.0%}), the first batch with its "
                        f"compile in {now - t0:.0f} s")  # fmt: skip
                elif log and done < n:  # the rate after the first batch, without its compile
                    left = (n - done) * (now - first[0]) / (done - first[1])
                    left = f"{left / 60:.0f} min" if left >= 120 else f"{left:.0f} s"
                    log(f"{done:,} of {n:,} runs ({done / n:.0%}), ~{left} left")
            if first is None:
                first = (time.perf_counter(), done)
        return out


def _pad(x: np.ndarray, n: int) -> np.ndarray:
    """The rows of x, its last one repeated up to n rows."""
    return np.concatenate([x, np.repeat(x[-1:], n - len(x), 0)])


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return jnp.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def checkpoint_files(checkpoint: Path) -> list[Path]:
    """The files a landscape checkpointed to `checkpoint` may leave: the sample's (or the
    enumeration's) and the extras'. The caller removes them once the landscape is written.
    """
    return [checkpoint, checkpoint.with_name(checkpoint.name.replace(".npz", ".extras.npz"))]


@dataclass
class _Part:
    codes: np.ndarray  # (C,) integer codes
    yaw: np.ndarray  # (C * repeats,) headings, run r of controller c at c * repeats + r
    checkpoint: Path | None
    settings: dict
    warm: np.ndarray | None = None  # (C * repeats, warmup, k) warm-up actions, or None


def warmup_actions(codes: np.ndarray, repeats: int, warmup: int, k: int, seed: int) -> np.ndarray:
    """(C * repeats, warmup, k) uniformly random actions, each run's from its code and repeat."""
    return np.stack([
        np.random.default_rng([seed + 3, int(c), r]).integers(0, 3, (warmup, k))
        for c in codes for r in range(repeats)
    ]).astype(np.int32).reshape(len(codes) * repeats, warmup, k)  # fmt: skip


def _plan(morph, physics, periods, repeats, limit, extra, seed, config, checkpoint, warmup=0):
    """(evaluator, parts, enumerated): what a landscape runs, in one or two checkpointed parts."""
    if periods < 2:
        raise ValueError("periods must be at least 2 (the first is dropped as the transient)")
    if warmup < 0:
        raise ValueError(f"warmup must be >= 0 periods, not {warmup}")
    k = int(morph.active.sum())
    ev = Evaluator(morph, physics, periods, config, warmup)
    settings = {
        "robot": morph.name,
        "morphology": _digest(json.dumps(morph.to_dict()).encode()),
        "physics": physics,
        "periods": periods,
        "repeats": repeats,
        "limit": limit,
        "seed": seed,
        "extras": len(extra),
        "config": repr(ev.trial.config),
    }
    if warmup:  # (absent at 0: the checkpoints of landscapes from before the warm-up match)
        settings["warmup"] = warmup
    kv = ev.trial.robot.preset.motor_kv
    if kv != UNRECORDED_MOTOR_KV:  # (absent at the old gain: the checkpoints from before match)
        settings["motor_kv"] = kv

    def warm(codes):
        return warmup_actions(codes, repeats, warmup, k, seed) if warmup else None

    two_pi = 2 * math.pi
    if 3**k <= limit:  # (the headings and settings of every landscape before the split)
        codes = np.arange(3**k, dtype=np.int64)
        yaw = np.random.default_rng(seed + 1).uniform(0, two_pi, len(codes) * repeats)
        return ev, [_Part(codes, yaw.astype(np.float32), checkpoint, settings, warm(codes))], True
    del settings["extras"]  # the sample does not depend on them
    sample = sampled_codes(k, limit, seed)
    yaw = np.random.default_rng(seed + 1).uniform(0, two_pi, len(sample) * repeats)
    parts = [_Part(sample, yaw.astype(np.float32), checkpoint, dict(settings, part="sample"),
                   warm(sample))]  # fmt: skip
    extras = extra_codes(extra, sample)
    if len(extras):  # each extra's headings depend on its code alone, not on the other extras
        yaw = np.concatenate(
            [np.random.default_rng([seed + 2, int(c)]).uniform(0, two_pi, repeats) for c in extras]
        )
        cp = checkpoint_files(checkpoint)[1] if checkpoint is not None else None
        parts.append(_Part(extras, yaw.astype(np.float32), cp, dict(settings, part="extras"),
                           warm(extras)))  # fmt: skip
    return ev, parts, False


def _run_part(ev, part, repeats, batch, save_every_s, log):
    """(velocities (C * repeats, periods), seconds of earlier calls, calls) of one part."""
    k = int(ev.morph.active.sum())
    codes = np.repeat(_digits(part.codes, k), repeats, axis=0)
    if batch <= 0:
        batch = min(len(codes), 64 if jax.default_backend() == "cpu" else 8192)
    v = ev.velocities(codes, part.yaw, batch, part.checkpoint, part.settings, save_every_s, log,
                      part.warm)  # fmt: skip
    return v, ev.earlier_s, ev.calls


def precompute_sample(
    morph: Morphology,
    physics: str = DEFAULT_PRESET,
    periods: int = 3,
    repeats: int = 2,
    limit: int = 729,
    batch: int = 0,
    seed: int = 0,
    config: TrialConfig | None = None,
    checkpoint: Path | None = None,
    save_every_s: float = 10.0,
    log: Callable[[str], None] | None = None,
) -> float:
    """Run the sample of a sampled landscape into `checkpoint` and leave it there, complete, for
    `compute_landscape` with the same settings (and any extras) to continue from. Returns the
    seconds of every call that computed it.
    """
    if checkpoint is None:
        raise ValueError("precompute_sample needs a checkpoint to leave the sample in")
    start = time.perf_counter()
    ev, parts, enumerated = _plan(morph, physics, periods, repeats, limit, (), seed, config,
                                  checkpoint)  # fmt: skip
    if enumerated:
        raise ValueError(f"{morph.name}: all {3 ** int(morph.active.sum())} controllers fit the "
                         f"limit of {limit}: there is no sample")  # fmt: skip
    _, earlier, _ = _run_part(ev, parts[0], repeats, batch, save_every_s, log)
    return earlier + time.perf_counter() - start


def compute_landscape(
    morph: Morphology,
    physics: str = DEFAULT_PRESET,
    periods: int = 3,
    repeats: int = 2,
    limit: int = 729,
    extra=(),
    tolerance: float = 0.10,
    batch: int = 0,
    seed: int = 0,
    config: TrialConfig | None = None,
    checkpoint: Path | None = None,
    save_every_s: float = 10.0,
    log: Callable[[str], None] | None = None,
    warmup: int = 0,
    refine_top: int = 0,
    refine_repeats: int = 10,
) -> Landscape:
    """Evaluate every controller (or a sample, then the extras it lacks) and mark the optimal set.

    checkpoint: continue from this file (and its extras' twin, `checkpoint_files`) when it holds
    a checkpoint of the same computation (else CheckpointError), and save progress there every
    save_every_s; the caller removes them once the landscape is written. warmup: periods of
    random controllers (each run's own, drawn from its code and repeat) between the settle and
    the controller, so that runs start from the poses a random robot reaches. refine_top > 0:
    the second stage (study/refine.py): the screen's refine_top best and every extra run
    refine_repeats more times from fresh headings, and the optimal set is cut from their means.
    """
    start = time.perf_counter()
    k = int(morph.active.sum())
    ev, parts, enumerated = _plan(morph, physics, periods, repeats, limit, extra, seed, config,
                                  checkpoint, warmup)  # fmt: skip
    runs = [_run_part(ev, parts[0], repeats, batch, save_every_s, log)]
    for part in parts[1:]:  # in the sample's batches (the checkpoint's, if it had one): one program
        runs.append(_run_part(ev, part, repeats, ev.batch, save_every_s, log))
    codes = np.concatenate([part.codes for part in parts])
    v = np.concatenate([r[0] for r in runs])
    n = len(codes)
    v = v[:, 1:].reshape(n, repeats * (periods - 1))
    order = np.argsort(codes, kind="stable")  # the sample and its extras in code order
    codes, v = codes[order], v[order]
    mean, std = v.mean(axis=1), v.std(axis=1)
    best = mean.max()
    optimal = mean >= best * (1 - tolerance)
    refinement = None
    if refine_top:
        extras = [letters_to_code(e) for e in extra if len(e) == k]
        refinement = refine(_refined_runs(ev, k, seed, warmup, batch, log), codes, mean,
                            refine_top, refine_repeats, extras, tolerance)  # fmt: skip
        optimal = np.isin(codes, refinement.codes[refinement.optimal])
    return Landscape(
        morph.name,
        physics,
        letters(_digits(codes, k)),
        mean,
        std,
        optimal,
        enumerated,
        3**k,
        tolerance,
        periods,
        repeats,
        sum(r[1] for r in runs) + time.perf_counter() - start,
        max(r[2] for r in runs),
        warmup,
        refinement,
    )


def refine_landscape(
    morph: Morphology,
    physics: str,
    periods: int,
    codes: np.ndarray,
    mean: np.ndarray,
    top_k: int = 32,
    repeats: int = 10,
    include=(),
    tolerance: float = 0.10,
    config: TrialConfig | None = None,
    known: Refinement | None = None,
    seed: int = 0,
    warmup: int = 0,
    batch: int = 0,
    log: Callable[[str], None] | None = None,
) -> tuple[Refinement, float]:
    """The second stage of a screened landscape on its own (study/refine.py): its top_k
    controllers by screened `mean` and every code of `include` run `repeats` times each, as
    compute_landscape's refine_top runs them (the same headings: each controller's from its
    code). known: an earlier refinement to complete (only the controllers it lacks run).
    Returns (refinement, seconds).
    """
    start = time.perf_counter()
    k = int(morph.active.sum())
    ev = Evaluator(morph, physics, periods, config, warmup)
    r = refine(_refined_runs(ev, k, seed, warmup, batch, log), np.asarray(codes, np.int64),
               np.asarray(mean), top_k, repeats, include, tolerance, known)  # fmt: skip
    return r, time.perf_counter() - start


def _refined_runs(ev: Evaluator, k: int, seed: int, warmup: int, batch: int, log):
    """evaluate(codes, repeats) for refine(): each run's mean velocity over its periods after
    the first, from headings (and warm-ups) of the second stage's own, drawn from each code.
    """

    def evaluate(codes: np.ndarray, repeats: int) -> np.ndarray:
        yaw = np.concatenate([np.random.default_rng([seed + 4, int(c)]).uniform(0, 2 * math.pi,
                                                                               repeats)
                              for c in codes]).astype(np.float32)  # fmt: skip
        warm = warmup_actions(codes, repeats, warmup, k, seed + 4) if warmup else None
        digits = np.repeat(_digits(codes, k), repeats, axis=0)
        size = batch or min(len(digits), 64 if jax.default_backend() == "cpu" else 8192)
        if log:
            log(f"second stage: {len(codes)} controllers x {repeats} runs ...")
        v = ev.velocities(digits, yaw, size, warm=warm)
        return v[:, 1:].mean(axis=1).reshape(len(codes), repeats)

    return evaluate


def plot_landscape(land: Landscape, path: Path, active_names: list[str]) -> None:
    """The velocity map: a 9x9 grid for 4 active modules (the paper's Fig. 2b), a 3x9 / 3x3 grid
    for 3 / 2, else the controllers ranked by velocity.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(land.controllers[0])
    fig, ax = plt.subplots(figsize=(7.5, 6))
    if land.enumerated and 2 <= k <= 4:
        # rows: modules 1 and 3 (or 1), columns: modules 2 and 4 (or 2, 3)
        rows_idx = [0, 2] if k == 4 else [0]
        cols_idx = [i for i in range(k) if i not in rows_idx]
        pairs = lambda n: ["".join(p) for p in itertools.product("LSR", repeat=n)]  # noqa: E731
        rl, cl = pairs(len(rows_idx)), pairs(len(cols_idx))
        lookup = dict(zip(land.controllers, land.mean_velocity, strict=True))
        opt = set(np.array(land.controllers)[land.optimal])

        def controller(r: str, c: str) -> str:
            letters = [""] * k
            for idx, ch in zip(rows_idx + cols_idx, r + c, strict=True):
                letters[idx] = ch
            return "".join(letters)

        grid = np.array([[lookup[controller(r, c)] for c in cl] for r in rl])
        im = ax.imshow(grid, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(cl)), cl)
        ax.set_yticks(range(len(rl)), rl)
        ax.set_xlabel("actions of " + " and ".join(active_names[i] for i in cols_idx))
        ax.set_ylabel("actions of " + " and ".join(active_names[i] for i in rows_idx))
        for i, r in enumerate(rl):
            for j, c in enumerate(cl):
                if controller(r, c) in opt:
                    ax.plot(j, i, marker="*", color="white", markersize=12, mec="black")
        fig.colorbar(im, ax=ax, label="velocity (m/s)")
    else:
        order = land.order()
        ax.plot(np.arange(len(order)), land.mean_velocity[order], lw=1)
        ax.fill_between(
            np.arange(len(order)),
            (land.mean_velocity - land.std_velocity)[order],
            (land.mean_velocity + land.std_velocity)[order],
            alpha=0.3,
        )
        n_opt = int(land.optimal.sum())
        ax.axvspan(-0.5, n_opt - 0.5, color="gold", alpha=0.3, label=f"optimal set ({n_opt})")
        ax.set_xlabel("controllers, fastest first")
        ax.set_ylabel("velocity (m/s)")
        ax.legend()
    how = "all" if land.enumerated else "a sample of"
    ax.set_title(
        f"{land.robot} ({land.physics}): {how} {len(land.controllers)} of "
        f"{land.space} controllers\nbest {land.controllers[land.order()[0]]} "
        f"{land.mean_velocity.max():.4f} m/s; stars: within {land.tolerance:.0%} of it"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_landscape(land: Landscape, morph: Morphology, out: Path) -> None:
    """landscape.csv (fastest first), landscape.png and landscape.json into folder `out`."""
    write_landscape_csv(land, out / "landscape.csv")
    active_names = morph.active_names
    plot_landscape(land, out / "landscape.png", active_names)
    order = land.order()
    meta = {
        "robot": land.robot,
        "physics": land.physics,
        "active_modules": active_names,
        "controllers_evaluated": len(land.controllers),
        "controller_space": land.space,
        "method": "enumerated" if land.enumerated else "sampled uniformly, plus extras",
        "periods": land.periods,
        "repeats": land.repeats,
        "warmup_periods": land.warmup,
        "tolerance": land.tolerance,
        "best": land.controllers[order[0]],
        "best_velocity": float(land.mean_velocity.max()),
        "optimal": [land.controllers[i] for i in order if land.optimal[i]],
        "wall_s": land.wall_s,
        "calls": land.calls,
        "morphology": morph.to_dict(),
    }
    r = land.refinement
    if r is not None:
        meta["refined"] = second_stage.summary(r, len(active_names))
        second_stage.write_csv(r, len(active_names), out / "landscape-refined.csv")
    (out / "landscape.json").write_text(json.dumps(meta, indent=2) + "\n")
