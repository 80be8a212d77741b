"""The group driver: every group of trials (a run, a sweep's group, a pack of groups, a part of
a cluster) is a GroupJob, and run_group picks how it runs: packed in one world, dealt out over
the processes of a cluster, or in this process.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from mjx_atron.batch import cluster
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.morphology import Morphology
from mjx_atron.sim.physics import default_engine
from mjx_atron.study.group import GroupResult, execute_group
from mjx_atron.study.pack import execute_pack
from mjx_atron.study.parts import execute_group_parts
from mjx_atron.study.progress import Bar
from mjx_atron.study.results import RunFolderError
from mjx_atron.study.spec import Cell, Sweep, TrialSpec, group_specs


@dataclass
class GroupJob:
    """One batched program's trials: one robot, or several packed in one world (most trials
    first), of one physics preset, each robot into its own run folder.
    """

    outs: list[Path]
    morphs: list[Morphology]
    physics: str
    config: TrialConfig
    specs: list[list[TrialSpec]]  # each robot's trials
    n_periods: int
    chunk_periods: int
    metas: list[dict] = field(default_factory=list)
    resume: bool = False
    lanes: int = 0
    carry_root: Path | None = None  # where the run folders are that carried trials continue

    @property
    def n_trials(self) -> int:
        return sum(len(s) for s in self.specs)


def trial_config(sweep: Sweep) -> TrialConfig:
    """The static configuration (what fixes the compiled programs) of a sweep's trials."""
    return TrialConfig(period_s=sweep.period_s, settle_s=sweep.settle_s, reward=sweep.reward,
                       engine=sweep.engine or default_engine(), contacts=sweep.max_contacts,
                       rows=sweep.max_rows)  # fmt: skip


def group_job(sweep: Sweep, groups: list[list[Cell]], outs: list[Path], meta: dict,
              resume: bool = False, lanes: int = 0) -> GroupJob:  # fmt: skip
    """The job of one group's cells (or of several groups' cells, packed)."""
    config = trial_config(sweep)
    if any(c.carry_from for cells in groups for c in cells):  # (their modules differ in age)
        config = dataclasses.replace(config, module_clocks=True)
    return GroupJob(
        outs=[Path(o) for o in outs],
        morphs=[sweep.morphologies[cells[0].robot] for cells in groups],
        physics=groups[0][0].physics,
        config=config,
        specs=[group_specs(sweep, cells) for cells in groups],
        n_periods=sweep.n_periods,
        chunk_periods=sweep.chunk_periods,
        metas=[meta] * len(groups),
        resume=resume,
        lanes=lanes,
        carry_root=Path(outs[0]).parent,  # (a sweep's groups/ folder)
    )


def run_group(job: GroupJob, bar: Bar) -> list[GroupResult]:
    """Run (or, with job.resume, continue) the job into its folders: a GroupResult per robot."""
    if len(job.morphs) > 1:
        return execute_pack(job.outs, job.morphs, job.physics, job.config, job.specs,
                            job.n_periods, job.chunk_periods, job.metas, bar, resume=job.resume,
                            lanes=job.lanes)  # fmt: skip
    if cluster.process_count() > 1:
        if any(s.carry_from for s in job.specs[0]):
            raise RunFolderError(f"{job.outs[0].name}: carried trials (carry_from) run in one "
                                 "process; leave out --processes")  # fmt: skip
        return [execute_group_parts(job.outs[0], job.morphs[0], job.physics, job.config,
                                    job.specs[0], job.n_periods, job.chunk_periods,
                                    job.metas[0], bar, resume=job.resume, lanes=job.lanes)]
    return [execute_group(job.outs[0], job.morphs[0], job.physics, job.config, job.specs[0],
                          job.n_periods, job.chunk_periods, job.metas[0], bar,
                          resume=job.resume, lanes=job.lanes, carry_root=job.carry_root)]
