"""Several robots' trials in one MJX world: one physics step for all of them, a learner each.

On a GPU a step of a few dozen trials costs about what one trial's does (it is bound by the
kernels a step launches), so the robots of a small study, one after another, cost each robot's
step in turn. A packed world holds one trial of each member robot and steps them in one program,
for about the price of the largest member's step (benchmarks/README.md has the measurements; the
world's larger solve takes back part of the gain). The robots stand on one floor but never touch
(hemispheres collide only with the floor), each where it would stand alone; the constraint
solver is the one coupling: one Newton solve of the whole world, with one line search and one
stopping test where each robot alone would have its own (benchmarks/packing.py measures what
that changes).

Each member keeps everything that makes its trial its own: its random stream (the trial's key
alone), learner state, reward (its own centre of mass) and period record, so a member's trial in
a pack is the same experiment as alone, up to the solver's tolerance and the chaos that follows.
One thing is shared: when the world's physics goes bad, every member of that world is frozen
(the robots share a solver, so a non-finite robot makes the whole world non-finite).
"""

from __future__ import annotations

import copy
import dataclasses
from functools import cached_property

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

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
    def root_xyz_qpos(self) -> np.ndarray:
        """The qpos indices of every member's root position (x, y, z): Trial.sane checks them."""
        return np.concatenate([r.root_xyz_qpos for r in self.members])


def _root_body(m, prefix: str) -> int:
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

    def __init__(self, robot: PackedRobot, config: TrialConfig | None = None):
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
        return repr((type(self).__name__, self.robot, self.config, self.physics.worlds))

    def coms(self, d) -> jax.Array:
        """(R, 3) every member's centre of mass."""
        return d.subtree_com[self._roots]

    def init(self, keys: jax.Array, params: tuple) -> PackedState:
        """The world as assembled, settled with every module holding home (as Trial.init)."""
        if any(p.faults is not None or p.path is not None for p in params):
            raise ValueError("a packed world runs no faults or reward path; run those alone")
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


