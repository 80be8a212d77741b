"""Running a sweep into its folder: every group through the group driver, resumable."""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

from mjx_atron.batch import cluster, stopping
from mjx_atron.study.driver import group_job, run_group, trial_config
from mjx_atron.study.group import group_result
from mjx_atron.study.progress import Bar, describe_velocity, window_text
from mjx_atron.study.results import (
    RunFolderError,
    call_record,
    command_line,
    create_run_folder,
    environment,
    folder_holds_only,
    resume_record,
    run_complete,
    table_fields,
    trial_periods_written,
    write_csv,
    write_errors,
    write_json,
)
from mjx_atron.study.spec import Sweep, cell_rows, group_specs, pack_groups

FORMAT = "mjx-atron-sweep/1"


def unstarted_sweep_folder(out: Path) -> bool:
    """Whether out is a sweep folder killed before it wrote its sweep.json (it holds only what
    _start_folder writes first): a resume starts it afresh.
    """
    return folder_holds_only(out, {"sweep.toml", "cells.csv", ".cells.csv.tmp", ".sweep.json.tmp"})


def resume_preview(out: Path, sweep: Sweep, source_text: str) -> list[str]:
    """What `--resume` would do with the folder `out` (lines to print), running nothing."""
    out = Path(out)
    if not (out / "sweep.json").is_file():
        return [f"{out} exists but is no sweep folder of ours (no sweep.json): a --resume would "
                "be refused, --force too unless it is an unstarted one"]  # fmt: skip
    if (out / "sweep.toml").read_text() != source_text:
        return [f"{out} was started from a different sweep file: a --resume would be refused"]
    manifest = json.loads((out / "sweep.json").read_text())
    lines, left = [], 0
    for g, cells in sweep.groups().items():
        total = sum(c.trials for c in cells) * sweep.n_periods
        done = trial_periods_written(out / "groups" / g) or 0
        status = manifest.get("groups", {}).get(g, {}).get("status")
        done = total if status == "complete" else min(done, total)
        left += total - done
        what = "complete" if done == total else f"{done:,} of {total:,} trial-periods written"
        lines.append(f"  {g}: {what}")
    head = (f"{out}: {manifest.get('status', '?')}; a --resume would run the remaining "
            f"{left:,} trial-periods:")  # fmt: skip
    return [head, *lines]


def _start_folder(out: Path, source_text: str, sweep: Sweep) -> None:
    """The new sweep folder's sweep.toml and cells.csv; if they cannot be written, the folder
    is taken away again (it holds nothing else), so the same command can simply be rerun.
    """
    rows = cell_rows(sweep)
    writes = {
        out / "sweep.toml": lambda f: f.write_text(source_text),
        out / "cells.csv": lambda f: write_csv(f, table_fields(rows, list(rows[0])), rows),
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
    overrides=(),
) -> Path:
    """Run every group of the sweep into `out` (or continue an interrupted sweep there with
    resume=True: complete groups are kept, the others continue from their last chunk). With
    pack=N the groups of each physics preset run N at a time in one world per trial (packed.py).
    Its engine is sweep.engine (None: this machine's default, physics.default_engine).
    overrides: the `--set KEY=VALUE` the sweep was loaded with, recorded in sweep.json (a resume
    must give the same).
    """
    out = Path(out)
    groups = sweep.groups()
    lead = cluster.is_leader()  # in a cluster process 0 alone writes the sweep's own files
    progress = progress and lead
    recorded = None
    if resume and (out / "sweep.json").is_file():
        recorded = json.loads((out / "sweep.json").read_text())
        if (out / "sweep.toml").read_text() != source_text:
            raise RunFolderError(f"{out} was started from a different sweep file; cannot resume")
        if recorded.get("overrides", []) != list(overrides):
            was = " ".join(f"--set {o}" for o in recorded.get("overrides", [])) or "no --set"
            raise RunFolderError(f"{out} was started with {was}; resume it with the same")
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
        "overrides": list(overrides),
        "engine": trial_config(sweep).engine,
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
    cluster.barrier("sweep started")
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
                    job = group_job(sweep, [groups[m] for m in members],
                                    [out / "groups" / m for m in members], meta, resume,
                                    lanes)  # fmt: skip
                    if not all(run_complete(out / "groups" / m) for m in members):
                        bar.note(f"{physics}: {len(members)} robots packed, {job.n_trials} trials "
                                 "in one batch; compiling ...")  # fmt: skip
                    results.update(zip(members, run_group(job, bar), strict=True))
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
                    (res,) = run_group(group_job(sweep, [cs], [folder], meta, resume, lanes), bar)
                    mark_complete(g, res)
                    ran = True
                save_manifest()
                offset = 0
                for c in cs:
                    v = res.velocity[offset : offset + c.trials]
                    offset += c.trials
                    lines.append(
                        f"  {robot:<20} {physics:<9} {c.strategy:<11} alpha {c.alpha:<5g} "
                        f"epsilon {f'{c.epsilon:g}' + c.extras_text().replace('/', ', '):<4} "
                        f"x{c.trials}: {describe_velocity(v)}"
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
        f"({sweep.trial_hours():.1f} trial-hours) in {wall:.1f} s; mean velocity over "
        f"{window_text(sweep.n_periods, sweep.period_s)} per cell:"
    )
    print("\n".join(lines))
    print(f"results in {out}")
    return out
