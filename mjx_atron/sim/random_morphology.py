"""Random lattice robots: grown a module at a time, valid, distinct up to symmetry, on the floor."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Container

import mujoco
import numpy as np

from mjx_atron.sim import actions
from mjx_atron.sim.model import build_robot
from mjx_atron.sim.morphology import (
    AXES,
    MAX_MODULES,
    Morphology,
    MorphologyError,
    parse_morphology,
)
from mjx_atron.sim.morphology_digest import structure_digest
from mjx_atron.sim.presets import DEFAULT_PRESET

__all__ = [
    "REST_S",
    "GenerationError",
    "RandomRobots",
    "floor_modules_settled",
    "grow",
    "random_name",
]

# s the robot is left, joints held at home, before its modules on the floor count: the settle
# before learning starts (core.defaults.SETTLE_S, a layer above)
REST_S = 2.0
FLOOR_CONTACT = 1e-3  # m: a hemisphere this close to the floor (or into it) is on it
PLACEMENT_TRIES = 100  # tries a module, per module of the robot, before a draw starts again
NAME_PREFIX = "random-"
_AXIS_NAMES = list(AXES)


class GenerationError(ValueError):
    """Fewer distinct robots than asked for could be found; one line."""


def _connector_sites(site: tuple[int, int, int], axis: str) -> list[tuple[int, int, int]]:
    """The 8 lattice sites a module's connectors face: one step along its axis (either way) and
    one step along either other axis (either way); a module there has that other axis.
    """
    k = "xyz".index(axis[1])
    sites = []
    for j in range(3):
        if j == k:
            continue
        for sk in (1, -1):
            for sj in (1, -1):
                offset = [0, 0, 0]
                offset[k], offset[j] = sk, sj
                sites.append(tuple(int(s + o) for s, o in zip(site, offset, strict=True)))
    return sites


def _robot(modules: list[dict], disabled: list[str], name: str = "draw") -> Morphology:
    return parse_morphology({"name": name, "modules": modules, "connections": "auto",
                             "disabled": disabled, "self_collision": True})  # fmt: skip


def grow(rng: np.random.Generator, n_modules: int, disabled_share: float) -> Morphology | None:
    """One random robot of n_modules, or None where growing it got stuck.

    The first module sits at the origin with a random axis; each next one goes to a random free
    site that a random module's connectors face, with the axis that site takes (the axis line
    is set by the site's offset; its sign is random), kept only if the robot stays valid. Every
    pair of lattice neighbours is connected ("auto"), so a placement that would close a loop
    through a joint is refused. round(disabled_share * n) modules, at most n - 1, are
    disabled, chosen at random.
    """
    modules = [{"name": "m0", "lattice": [0, 0, 0], "axis": _AXIS_NAMES[rng.integers(6)]}]
    occupied = {(0, 0, 0)}
    tries = 0
    while len(modules) < n_modules:
        tries += 1
        if tries > PLACEMENT_TRIES * n_modules:
            return None
        parent = modules[int(rng.integers(len(modules)))]
        sites = _connector_sites(tuple(parent["lattice"]), parent["axis"])
        site = sites[int(rng.integers(len(sites)))]
        sign = "+-"[int(rng.integers(2))]
        if site in occupied:
            continue
        offset = [s - p for s, p in zip(site, parent["lattice"], strict=True)]
        k = "xyz".index(parent["axis"][1])
        j = next(c for c in range(3) if c != k and offset[c] != 0)
        module = {"name": f"m{len(modules)}", "lattice": list(site), "axis": sign + "xyz"[j]}
        try:
            _robot([*modules, module], [])
        except MorphologyError:  # a loop of connections through a joint
            continue
        modules.append(module)
        occupied.add(site)
    n_disabled = min(int(round(disabled_share * n_modules)), n_modules - 1)
    picked = sorted(int(i) for i in rng.choice(n_modules, size=n_disabled, replace=False))
    return _robot(modules, [f"m{i}" for i in picked])


def floor_modules_settled(morph: Morphology) -> int:
    """How many modules touch the floor once the robot, spawned as assembled, has been left for
    REST_S with every joint held at home (C MuJoCo, the default physics; self-collision plays
    no part: a robot held at home is rigid). 0 where the physics went non-finite.
    """
    robot = build_robot(dataclasses.replace(morph, self_collision=False), DEFAULT_PRESET)
    model = robot.mj_model
    data = mujoco.MjData(model)
    qadr, dadr = robot.joint_qpos, robot.joint_dof
    for _ in range(int(round(REST_S / robot.preset.timestep))):
        q = data.qpos[qadr]
        home = actions.go_to(np, q + actions.wrap(np, -q), q)  # HomeStop's command
        data.ctrl[:] = actions.servo_ctrl(np, home, data.qvel[dadr], robot.preset.motor_kv)
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    if not np.isfinite(data.qpos).all():
        return 0
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    module_of = {int(g): h // 2 for h, g in enumerate(robot.hemisphere_geoms)}
    touching = set()
    for contact in data.contact[: data.ncon]:
        pair = {int(contact.geom1), int(contact.geom2)}
        if floor in pair and contact.dist <= FLOOR_CONTACT:
            touching.add(module_of[(pair - {floor}).pop()])
    return len(touching)


def random_name(digest: str) -> str:
    """The name (and file stem) of a generated robot: its structure digest."""
    return NAME_PREFIX + digest


@dataclasses.dataclass
class RandomRobots:
    """Draws of random robots, `count` of them distinct up to the lattice's symmetries."""

    count: int
    modules: tuple[int, int]  # fewest and most modules, each robot's size drawn uniformly
    seed: int
    disabled_share: float = 0.0
    floor_modules: int = 1  # at least this many modules on the floor after REST_S
    max_draws: int = 0  # draws before giving up (0: 1000 + 100 * count)
    draws: int = 0
    duplicates: int = 0
    off_floor: int = 0
    stuck: int = 0

    def __post_init__(self) -> None:
        lo, hi = self.modules
        if not 1 <= lo <= hi <= MAX_MODULES:
            raise GenerationError(f"modules must be 1 <= A <= B <= {MAX_MODULES}, not {lo}-{hi}")
        if not 0.0 <= self.disabled_share <= 1.0:
            raise GenerationError(f"disabled share must be in [0, 1], not {self.disabled_share}")
        if not 1 <= self.floor_modules <= hi:
            raise GenerationError(
                f"floor modules must be in [1, {hi}] (the most modules), not {self.floor_modules}"
            )

    def generate(self, taken: Container[str] = (), progress: Callable[[], None] | None = None
                 ) -> list[Morphology]:  # fmt: skip
        """The robots, named by their structure digest (random_name), in the order drawn; a
        digest in `taken` (robots already written) or drawn before is skipped. The same seed
        and `taken` give the same robots. GenerationError if max_draws run out first.
        """
        rng = np.random.default_rng(self.seed)
        limit = self.max_draws or 1000 + 100 * self.count
        found: list[Morphology] = []
        seen: set[str] = set()
        lo, hi = self.modules
        while len(found) < self.count:
            if self.draws >= limit:
                turned_away = [f"{self.duplicates} duplicates"] + (
                    [f"{self.off_floor} with fewer than {self.floor_modules} modules on the "
                     "floor"] if self.off_floor else []
                )  # fmt: skip
                raise GenerationError(
                    f"found {len(found)} distinct robots of {lo}-{hi} modules in {self.draws} "
                    f"draws, not {self.count} ({', '.join(turned_away)}); ask for fewer or "
                    "allow more modules"
                )
            self.draws += 1
            n = int(rng.integers(lo, hi + 1))
            morph = grow(rng, n, self.disabled_share)
            if morph is None:
                self.stuck += 1
                continue
            name = random_name(structure_digest(morph))
            if name in seen or name in taken:
                self.duplicates += 1
                continue
            on_floor = floor_modules_settled(morph)
            if on_floor < self.floor_modules:
                self.off_floor += 1
                continue
            seen.add(name)
            active = int(morph.active.sum())
            found.append(dataclasses.replace(
                morph, name=name,
                description=f"Random lattice robot of {n} modules ({active} active, {on_floor} "
                f"on the floor after the settle): mjx-atron morphologies random, seed {self.seed}, "
                f"draw {self.draws}.",
            ))  # fmt: skip
            if progress is not None:
                progress()
        return found
