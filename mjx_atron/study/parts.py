"""A group over every process of a jax.distributed cluster: blocks dealt out, parts joined.

Every process runs the same command. The trials of a group are cut into the blocks of `lanes`
that a one-process run would use; block b goes to process b % processes, which runs its blocks
as an ordinary run folder, GROUP/parts/pNNN (resumable like any run). When all parts are
complete, process 0 joins them in trial order into GROUP itself and deletes parts/. Each block
is the same one-device program on the same trials in the same lanes as in a one-process run, so
the numbers are identical whatever the number of processes (tests/study/test_distributed.py).
The run folder must be on a file system that every host sees (one machine, or NFS and the like).
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import jax
import numpy as np

from mjx_atron.batch import stopping
from mjx_atron.batch.cluster import agree_min, barrier, process_count
from mjx_atron.batch.runner import BatchRunner, choose_lanes, plan_chunks
from mjx_atron.core.trial import Trial
from mjx_atron.sim.model import build_robot
from mjx_atron.study.group import execute_group, group_result
from mjx_atron.study.results import (
    ARRAYS,
    FORMAT,
    TRIAL_FIELDS,
    RunFolderError,
    create_run_folder,
    load_run,
    run_complete,
    table_fields,
    write_csv,
    write_json,
    write_npy,
)
from mjx_atron.study.spec import spec_params, trial_keys


def blocks_of(process: int, n_trials: int, lanes: int, processes: int) -> list[int]:
    """The blocks (of `lanes` trials, in trial order) that `process` runs."""
    return [b for b in range(-(-n_trials // lanes)) if b % processes == process]


def part_trials(process: int, n_trials: int, lanes: int, processes: int) -> list[int]:
    """The trial indices of one process's part, in its order."""
    out = []
    for b in blocks_of(process, n_trials, lanes, processes):
        out += range(b * lanes, min(n_trials, (b + 1) * lanes))
    return out


def _part(out: Path, process: int) -> Path:
    return out / "parts" / f"p{process:03d}"


def execute_group_parts(out, morph, physics, config, specs, n_periods, chunk_periods, meta, bar,
                        resume=False, lanes=0):  # fmt: skip
    """execute_group over every process of the cluster (see the module docstring)."""
    out = Path(out)
    me, n_proc = jax.process_index(), process_count()
    if resume and (out / "run.json").is_file():
        recorded = json.loads((out / "run.json").read_text())
        if recorded.get("status") == "complete":
            raise RunFolderError(f"{out} is already complete; nothing to resume")
        if recorded.get("layout") != "parts" or recorded.get("processes") != n_proc:
            raise RunFolderError(
                f"{out} was started with {recorded.get('processes', 1)} processes, not {n_proc}; "
                "resume it with the same number"
            )
        lanes = recorded["lanes"]
    else:
        lanes = choose_lanes(len(specs), jax.device_count(), jax.default_backend(), lanes)
        if jax.default_backend() != "cpu":
            lanes = agree_min("lanes", _memory_lanes(morph, physics, config, specs,
                                                     chunk_periods, n_periods, lanes))  # fmt: skip
        if me == 0:
            create_run_folder(out, allow_empty=resume)
            head = {"format": FORMAT, "status": "running", "layout": "parts",
                    "processes": n_proc, "lanes": lanes,
                    "config": meta.get("config", {})}  # fmt: skip
            write_json(out / "run.json", head)
    barrier("started")
    mine = part_trials(me, len(specs), lanes, n_proc)
    part = _part(out, me)
    if mine and not run_complete(part):
        execute_group(part, morph, physics, config, [specs[t] for t in mine], n_periods,
                      chunk_periods, meta, bar, resume=resume,
                      lanes=lanes, size_to_memory=False)  # fmt: skip
    # a stop request in this part's last chunk let it finish; the other parts may have stopped
    # before theirs, so stop here too rather than wait for them at the barrier
    stopping.check(f"process {me}'s part was complete")
    barrier("parts complete")
    if me == 0:
        _join(out, specs, lanes, n_proc)
    barrier("joined")
    return group_result(out, config.period_s)


def _memory_lanes(morph, physics, config, specs, chunk_periods, n_periods, lanes) -> int:
    """The block width that fits this process's first device (GPU), at most lanes."""
    _, chunk = plan_chunks(n_periods, chunk_periods)
    runner = BatchRunner(Trial(build_robot(morph, physics), config), chunk, lanes,
                         jax.local_devices())  # fmt: skip
    return runner.memory_lanes(trial_keys(specs), spec_params(specs, morph))


def _join(out: Path, specs, lanes: int, n_proc: int) -> None:
    """Process 0: the complete parts as one run folder in `out` (trial order), parts deleted."""
    trials = {p: part_trials(p, len(specs), lanes, n_proc) for p in range(n_proc)}
    parts = {p: load_run(_part(out, p)) for p, t in trials.items() if t}
    first = parts[min(parts)]
    order = np.empty(len(specs), int)  # global trial -> row in the concatenated parts
    rows = np.concatenate([trials[p] for p in parts])
    order[rows] = np.arange(len(rows))
    arrays = {}
    for name in ARRAYS:
        arrays[name] = np.concatenate([getattr(parts[p], name) for p in parts])[order]
        write_npy(out / f"{name}.npy", arrays[name])
    rows = [s.as_dict() for s in specs]
    write_csv(out / "trials.csv", table_fields(rows, TRIAL_FIELDS), rows)
    shutil.copyfile(_part(out, min(parts)) / "modules.csv", out / "modules.csv")
    timings = [parts[p].meta["timing"] for p in parts]
    wall = max(t["wall_s"] for t in timings)
    steps = sum(t["physics_steps"] for t in timings)
    # the parts' chunks ran side by side: the cluster's rate is all steps over the slowest
    # part's chunk time (compilation excluded, as for one process)
    run_s = max(t["physics_steps"] / t["steps_per_s"] if (t["steps_per_s"] or 0) > 0 else 0.0
                for t in timings)  # fmt: skip
    meta = dict(first.meta)
    meta["config"] = dict(meta["config"], n_trials=len(specs))
    meta.update(
        processes=n_proc,
        lanes=lanes,
        diverged_trials=np.flatnonzero(arrays["diverged"].any(axis=1)).tolist(),
        timing=dict(
            timings[0],
            wall_s=wall,
            compile_s=max(t["compile_s"] or 0.0 for t in timings) if steps else None,
            physics_steps=steps,
            steps_per_s=steps / run_s if run_s > 0 else None,
            resumed_from_trial_periods=sum(t["resumed_from_trial_periods"] for t in timings),
            per_process=[dict(t, process=p) for p, t in zip(parts, timings, strict=True)],
        ),
        joined_at=time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    )
    meta.pop("calls", None)
    meta.pop("untimed_trial_periods", None)
    calls = [parts[p].meta.get("calls") for p in parts]
    # the parts ran in the same commands: the group's call is the slowest part's, all trials
    if all(calls) and len({len(c) for c in calls}) == 1:
        meta["calls"] = [
            dict(
                same[0],
                wall_s=max(c["wall_s"] for c in same),
                trial_periods=sum(c["trial_periods"] for c in same),
            )  # fmt: skip
            for same in zip(*calls, strict=True)
        ]
        meta["untimed_trial_periods"] = sum(
            int(parts[p].meta.get("untimed_trial_periods") or 0) for p in parts
        )
    write_json(out / "run.json", meta)
    shutil.rmtree(out / "parts")
