"""Several robots' trials in one MJX world: one physics step for all of them, a learner each.

On a GPU a step of a few dozen trials costs about what one trial's does (it is bound by the
kernels a step launches, benchmarks/NOTES.md), so the robots of the paper's study, one after
another, cost each robot's step in turn. A packed world holds one trial of each member robot
and steps them in one program: on an H100, four of the paper's robots at 40 trials take 2.9 ms
a step together against 5.3 ms one after another (the world's larger solve takes back part of
the gain: eight robots take 6.5 against 10.3 ms). The robots stand on one floor but never
touch (hemispheres collide only with the floor), each where it would stand alone; the
constraint solver is the one coupling: one Newton solve of the whole world, with one line
search and one stopping test where each robot alone would have its own (benchmarks/packing.py
measures what that changes).

Each member keeps everything that makes its trial its own: its random stream (the trial's key
alone), learner state, reward (its own centre of mass) and period record, so a member's trial
in a pack is the same experiment as alone, up to the solver's tolerance and the chaos that
follows. One thing is shared: when the world's physics goes bad, every member of that world is
frozen (the robots share a solver, so a non-finite robot makes the whole world non-finite).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import os
from functools import cached_property
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjx_atron.batch import small_cholesky
from mjx_atron.core import learner
from mjx_atron.core.pytree import dataclass
from mjx_atron.core.trial import PeriodRecord, Trial, TrialConfig, freeze
from mjx_atron.sim.model import PACK_PREFIX, Robot, build_packed_mjcf


@dataclasses.dataclass(frozen=True)
class PackedRobot:
    """The robots of one world, compiled together; looks like a Robot to `Trial`'s physics."""

    members: tuple[Robot, ...]  # each compiled from the packed MJCF with its own name prefix

    @classmethod
    def build(cls, robots: list[Robot], collision: str = "dome") -> PackedRobot:
        presets = {r.preset for r in robots}
        if len(presets) != 1:
            raise ValueError("a packed world needs one physics preset for all its robots")
        preset = robots[0].preset
        mjcf = build_packed_mjcf([r.morph for r in robots], preset, collision)
        return cls(
            tuple(Robot(r.morph, preset, mjcf, PACK_PREFIX.format(i)) for i, r in enumerate(robots))
        )

    @property
    def preset(self):
        return self.members[0].preset

    @property
    def mjcf(self) -> str:
        return self.members[0].mjcf

    @cached_property
    def mj_model(self):
        return self.members[0].mj_model

    @property
    def n_modules(self) -> int:
        return sum(r.n_modules for r in self.members)

    @cached_property
    def module_ranges(self) -> list[tuple[int, int]]:
        """[start, stop) of each member's modules in the world's module order."""
        ends = np.cumsum([0] + [r.n_modules for r in self.members])
        return [(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:], strict=True)]

    @cached_property
    def joint_qpos(self) -> np.ndarray:
        return np.concatenate([r.joint_qpos for r in self.members])

    @cached_property
    def joint_dof(self) -> np.ndarray:
        return np.concatenate([r.joint_dof for r in self.members])

    @cached_property
    def hemisphere_geoms(self) -> np.ndarray:
        return np.concatenate([r.hemisphere_geoms for r in self.members])

    @cached_property
    def hemisphere_dof_mask(self) -> np.ndarray:
        return np.concatenate([r.hemisphere_dof_mask for r in self.members])

    @property
    def damping_coefficient(self) -> float:
        return self.members[0].damping_coefficient

    @cached_property
    def root_bodies(self) -> np.ndarray:
        """Body id of each member's root (its free joint's body)."""
        return np.asarray([_root_body(self.mj_model, r.prefix) for r in self.members])

    @cached_property
    def block_layout(self):
        """The world's dofs as one diagonal block per member (small_cholesky.BlockLayout)."""
        m = self.mj_model
        root_of_dof = m.body_rootid[m.dof_bodyid]
        blocks = [np.flatnonzero(root_of_dof == b) for b in self.root_bodies]
        return small_cholesky.BlockLayout.of(m.nv, blocks)

    @cached_property
    def root_xyz_qpos(self) -> np.ndarray:
        """The qpos indices of every member's root position (x, y, z): Trial.sane checks them."""
        return np.concatenate([r.root_xyz_qpos for r in self.members])


def _root_body(m, prefix: str) -> int:
    import mujoco

    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{prefix}body0")


@dataclass
class MemberState:
    learner: learner.LearnerState
    key: jax.Array  # the member trial's learner stream, as TrialState.key
    com: jax.Array  # (3,) the member's centre of mass at the start of the current period


@dataclass
class PackedState:
    data: object  # mjx.Data of the whole world
    members: tuple  # MemberState per member robot
    diverged_at: jax.Array  # () int32: the period whose physics went bad, -1 while sane


class PackedTrial:
    """init(keys, params) -> state and step(state, params) -> (state, records) of one world:
    keys (R,) and params (a LearnerParams per member), one PeriodRecord per member.
    """

    def __init__(
        self, robot: PackedRobot, config: TrialConfig | None = None, block_solve: bool | None = None
    ):
        """block_solve: factor and solve the world's matrices robot by robot (small_cholesky;
        default: MJX_ATRON_BLOCK_SOLVE=1), else MJX's dense factorization of the whole world.
        """
        if block_solve is None:
            block_solve = os.environ.get("MJX_ATRON_BLOCK_SOLVE") == "1"
        self.block_solve = block_solve
        if block_solve:
            small_cholesky.install()
        self.robot = robot
        self.config = config = config or TrialConfig()
        self.physics = Trial(robot, config)  # the step, controller and damping of the world
        self.engine = self.physics.engine
        self.mx = self.physics.mx
        self.n_members = len(robot.members)
        self.n_modules = robot.n_modules
        self.period_steps = self.physics.period_steps
        self.settle_steps = self.physics.settle_steps
        self.dt = self.physics.dt
        self._ranges = robot.module_ranges
        self._roots = jnp.asarray(robot.root_bodies)

    def sized(self, worlds: int) -> PackedTrial:
        """The pack for programs that batch `worlds` worlds (Trial.sized)."""
        physics = self.physics.sized(worlds)
        if physics is self.physics:
            return self
        other = copy.copy(self)
        other.physics = physics
        return other

    def fingerprint(self) -> str:
        """Everything the world's programs are traced from besides the code (programs.py)."""
        return repr((type(self).__name__, self.robot, self.config, self.block_solve,
                     self.physics.worlds))  # fmt: skip

    def _solving(self):
        """The context the world's physics is traced in (block-wise factorizations or not)."""
        if self.block_solve:
            return small_cholesky.block_diagonal(self.robot.block_layout)
        return contextlib.nullcontext()

    def coms(self, d) -> jax.Array:
        """(R, 3) every member's centre of mass."""
        return d.subtree_com[self._roots]

    def init(self, keys: jax.Array, params: tuple) -> PackedState:
        """The world as assembled, settled with every module holding home (as Trial.init)."""
        with self._solving():
            d = self.physics.settled()
        coms = self.coms(d)
        members = []
        for r in range(self.n_members):
            k_learn, k_order = jax.random.split(keys[r])
            members.append(MemberState(learner.init(k_order, params[r]), k_learn, coms[r]))
        return PackedState(d, tuple(members), jnp.array(-1, jnp.int32))

    def step(self, state: PackedState, params: tuple):
        """One learning period of every member (Trial.step's rules, per member)."""
        chosen = []
        for r, (ms, (a, b)) in enumerate(zip(state.members, self._ranges, strict=True)):
            ls = ms.learner
            draws = learner.draw(jax.random.fold_in(ms.key, ls.period), b - a)
            chosen.append(learner.select(ls, params[r], draws))
        with self._solving():
            d, used = self.physics.run_physics(state.data, jnp.concatenate(chosen),
                                               self.period_steps, usage=True)  # fmt: skip
        coms = self.coms(d)
        period = state.members[0].learner.period  # the same in every member
        frozen, diverged_at = freeze(state.diverged_at, self.physics.sane(d), period)
        keep = lambda old, new: jnp.where(frozen, old, new)  # noqa: E731
        members, records = [], []
        for r, ms in enumerate(state.members):
            ls = ms.learner
            reward = self.physics.distance(ms.com, coms[r])
            new_ls = learner.update(ls, params[r], chosen[r], reward)
            new_ls = jax.tree.map(keep, ls, new_ls).replace(period=ls.period + 1)
            com = keep(ms.com, coms[r])
            reward = jnp.where(frozen, jnp.nan, reward)
            records.append(PeriodRecord(reward, chosen[r], new_ls.q, com, frozen, used))
            members.append(ms.replace(learner=new_ls, com=com))
        d = self.engine.keep(frozen, state.data, d)
        state = state.replace(data=d, members=tuple(members), diverged_at=diverged_at)
        return state, tuple(records)


class PackWriter:
    """run_blocks' writer for a pack: each member's records go to its own run folder (a
    RunWriter each); the world's checkpoint goes to member 0's, the member with the most trials
    (so it has every block), written last, so that it never runs ahead of another member.
    """

    def __init__(self, writers):
        self.writers = writers
        self.lanes = writers[0].lanes
        self.n_blocks = writers[0].n_blocks

    def _of(self, block: int):
        return [(r, w) for r, w in enumerate(self.writers) if block < w.n_blocks]

    def periods_done(self, block: int) -> int:
        return min(w.periods_done(block) for _, w in self._of(block))

    def checkpoint_path(self, block: int):
        return self.writers[0].checkpoint_path(block)

    def block_trials(self, block: int) -> tuple[int, int]:
        """(0, real trials of all members in the block): run_blocks counts trials with it."""
        return 0, sum(b - a for _, w in self._of(block) for a, b in [w.block_trials(block)])

    def add_chunk(self, block: int, start: int, records, checkpoint) -> None:
        for r, w in reversed(self._of(block)):
            if w.periods_done(block) <= start:  # a member past it already: killed mid-write
                w.add_chunk(block, start, records[r], checkpoint if r == 0 else {})


def pack_order(trial_counts: list[int]) -> list[int]:
    """The members' order in the world: most trials first (stable)."""
    return sorted(range(len(trial_counts)), key=lambda i: -trial_counts[i])


def execute_pack(
    outs,
    morphs,
    physics: str,
    config,
    specs,
    n_periods: int,
    chunk_periods: int,
    metas,
    bar,
    resume: bool = False,
    lanes: int = 0,
) -> list:
    """Run the trials of several robots (one physics) packed into one world per trial, each
    robot's into its own run folder (as `run.execute_group` would write it), or continue them
    with resume=True. outs, morphs, specs (TrialSpec lists) and metas: one per robot, in the
    world's order (`pack_order`). Returns a GroupResult per robot.
    """  # fmt: skip
    import time

    from mjx_atron.batch.runner import (
        BatchRunner,
        choose_lanes,
        pad_lanes,
        plan_chunks,
        run_blocks,
        spec_params,
        trial_keys,
    )
    from mjx_atron.sim.model import build_robot
    from mjx_atron.study.results import (
        MANIFEST,
        RunFolderError,
        RunWriter,
        create_run_folder,
        environment,
        run_complete,
        write_errors,
    )
    from mjx_atron.study.run import (
        finish_group,
        group_meta,
        group_result,
        jax_backend,
        module_rows,
        resume_check,
        usage_record,
    )

    counts = [len(s) for s in specs]
    if pack_order(counts) != list(range(len(counts))):
        raise ValueError("a pack's members must come most trials first (pack_order)")
    robots = [build_robot(m, physics) for m in morphs]
    packed = PackedRobot.build(robots)
    trial = PackedTrial(packed, config)
    _, chunk = plan_chunks(n_periods, chunk_periods)
    names = [Path(o).name for o in outs]
    solve = {"solve": "blocks"} if trial.block_solve else {}  # (dense: as recorded before)
    metas = [
        group_meta(m, morph, robot, config, n_periods, chunk, n, trial)
        | {"pack": {"members": names, "index": r} | solve}
        for r, (m, morph, robot, n) in enumerate(zip(metas, morphs, robots, counts, strict=True))
    ]
    done = [run_complete(o) for o in outs]
    if any(done):  # killed while finishing (members finish last to first): finish the rest
        results = []
        for o, m, d, morph in zip(outs, metas, done, morphs, strict=True):
            if not d:
                rec = resume_check(Path(o), m)
                shape = (m["config"]["n_trials"], n_periods, morph.n_modules)
                w = RunWriter(Path(o), m | {"environment": environment()}, [], [], shape,
                              lanes=rec["lanes"], resume=True)  # fmt: skip
                if any(w.periods_done(b) < n_periods for b in range(w.n_blocks)):
                    raise RunFolderError(
                        f"{o}: its pack is part complete, part not; cannot resume it"
                    )
                finish_group(w, morph.name, config, bar, 0.0, 0.0, float("nan"), 0, 0)
            results.append(group_result(Path(o), config.period_s))
            bar.update(len(results[-1].velocity) * n_periods, f"{Path(o).name}: complete, kept")
        return results
    n_worlds = counts[0]
    recorded = [resume_check(Path(o), m) if resume else None for o, m in
                zip(outs, metas, strict=True)]  # fmt: skip
    started = [r for r in recorded if r is not None]
    # Killed while its members' folders were being started (before any chunk, so before any
    # manifest.json): the others start now, in the lanes the started ones recorded.
    if (
        started
        and len(started) != len(outs)
        and (
            any((Path(o) / MANIFEST).is_file() for o in outs)
            or len({r["lanes"] for r in started}) > 1
        )
    ):
        raise RunFolderError(f"{outs[0]}: only some members of its pack were started; cannot "
                             "resume the pack")  # fmt: skip
    if started:
        lanes = started[0]["lanes"]
    else:
        for o in outs:
            create_run_folder(Path(o), allow_empty=resume)
        lanes = choose_lanes(n_worlds, 1, jax_backend(), lanes)
    keys, params = [], []
    for s, morph in zip(specs, morphs, strict=True):
        k, p = pad_lanes(trial_keys(s), spec_params(s, morph), n_worlds)
        keys.append(k)
        params.append(p)
    keys = jax.numpy.stack(keys, axis=1)  # (worlds, members)
    params = tuple(params)
    env = environment()
    with write_errors(Path(outs[0])):
        writers = [
            RunWriter(
                Path(o),
                m | {"environment": env},
                [x.as_dict() for x in s],
                module_rows(morph),
                (len(s), n_periods, morph.n_modules),
                lanes=lanes,
                resume=bool(started),
            )  # fmt: skip
            for o, m, s, morph in zip(outs, metas, specs, morphs, strict=True)
        ]
        writer = PackWriter(writers)
        already = sum(w.trial_periods_done() for w in writers)
        if already:
            bar.update(already, "pack: resumed")
        runner = BatchRunner(trial, chunk, lanes)
        if not started and jax_backend() != "cpu":
            fit = runner.memory_lanes(keys, params)
            if fit < lanes:
                bar.note(f"pack: {lanes} lanes do not fit the device's memory; using {fit}")
                runner = BatchRunner(trial, chunk, fit)
                for w in writers:
                    w.set_lanes(fit)
                writer = PackWriter(writers)
        start = time.perf_counter()

        def on_chunk(n_real, periods, prog):
            bar.update(n_real * periods, f"pack of {len(outs)}: "
                       f"{BatchRunner.steps_per_s(prog):,.0f} trial-steps/s")  # fmt: skip

        prog = run_blocks(runner, keys, params, n_periods, writer, on_chunk)
        wall = time.perf_counter() - start
        rate = BatchRunner.steps_per_s(prog)
        results = [None] * len(outs)
        pack = {"members": names, "worlds": n_worlds,
                "world_steps_per_s": rate * n_worlds / sum(counts) if prog.physics_steps
                else None}  # fmt: skip
        for r in reversed(range(len(outs))):  # member 0, holding the checkpoints, last
            share = prog.physics_steps * counts[r] // sum(counts)  # its trials' part
            results[r] = finish_group(writers[r], morphs[r].name, config, bar, wall,
                                      prog.compile_s, rate, share, already, pack=pack,
                                      **usage_record(runner))  # fmt: skip
        return results
