"""Tests for mjx_atron.sim.self_collision and the self-collision pairs of the model."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import mujoco
import numpy as np
import pytest
from cli_helpers import cli_inline

from mjx_atron.core.packed import PackedRobot
from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim import physics
from mjx_atron.sim.model import (
    NORTH,
    SOUTH,
    build_mjcf,
    build_robot,
    hemisphere_profile,
    self_contact_pairs,
)
from mjx_atron.sim.morphology import get_robot, parse_morphology, robot_names
from mjx_atron.sim.morphology_digest import structure_digest
from mjx_atron.sim.native import native_rollout
from mjx_atron.sim.presets import PRESETS
from mjx_atron.sim.random_morphology import RandomRobots, grow
from mjx_atron.sim.self_collision import contact_pairs

SHIPPED = [n for n in robot_names() if not n.startswith("millipede")]
# SHA-256 (first 16 hex digits) of the shipped robots' MJCF (realistic physics, dome shape) as
# built at fc37bea, before self-collision existed: a robot without it must build the same model
BEFORE = {
    "two-wheeler": "b4fefc4249fe9b58",
    "snake-4": "7ddd84932015df5a",
    "bipedal": "4f641b7df9770200",
    "crawler": "4b9a209396ee4a73",
    "tripedal": "4030a2d91536605b",
    "quadrupedal": "c11a02fcaabb76b6",
    "walker": "74b17d812040a213",
}
# m3 hangs from m0's south side through m1 and m2; m4 sits on m0's north side. Turning m1's
# joint a quarter turn swings m3 (two lattice steps from m1's axis, level with it) round to the
# site beside m0's north side, and a quarter turn of m0's joint then carries it onto m4's site.
FIVE = {
    "name": "five",
    "modules": [
        {"name": "m0", "lattice": [0, 0, 0], "axis": "+x"},
        {"name": "m1", "lattice": [1, -1, 0], "axis": "-y"},
        {"name": "m2", "lattice": [1, -2, -1], "axis": "-z"},
        {"name": "m3", "lattice": [1, -1, -2], "axis": "+y"},
        {"name": "m4", "lattice": [-1, 0, 1], "axis": "+z"},
    ],
    "connections": "auto",
    "self_collision": True,
}
OVERLAP = {"m0": -np.pi / 2, "m1": -np.pi / 2 + 0.2}  # m3 (nearly) on m4's site


def pairs_of(morph, collision="dome"):
    profiles = [hemisphere_profile(morph, h // 2, h % 2, collision)
                for h in range(2 * morph.n_modules)]  # fmt: skip
    return contact_pairs(morph, profiles)


def candidates(morph):
    """Hemisphere pairs of different bodies and modules: those the bound decides on."""
    body = morph.kinematic_tree().body_of_hemisphere
    n = 2 * morph.n_modules
    return [(g, h) for g in range(n) for h in range(g + 1, n)
            if body[g] != body[h] and g // 2 != h // 2]  # fmt: skip


def touching_in_samples(morph, samples: int, seed: int = 0) -> set[tuple[int, int]]:
    """Hemisphere pairs (of different modules) that C MuJoCo finds in contact at random joint
    angles, every pair of hemispheres allowed to collide.
    """
    xml = build_mjcf(dataclasses.replace(morph, self_collision=False), PRESETS["realistic"])
    xml = xml.replace('contype="0" conaffinity="1"', 'contype="2" conaffinity="3"')
    xml = xml.replace('<flag eulerdamp="disable"/>',
                      '<flag eulerdamp="disable" filterparent="disable"/>')  # fmt: skip
    robot = dataclasses.replace(build_robot(morph), mjcf=xml)
    model, data = robot.mj_model, mujoco.MjData(robot.mj_model)
    geom = {int(g): h for h, g in enumerate(robot.hemisphere_geoms)}
    rng = np.random.default_rng(seed)
    found = set()
    for _ in range(samples):
        data.qpos[robot.joint_qpos] = rng.uniform(0, 2 * np.pi, morph.n_modules)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        for c in data.contact[: data.ncon]:
            g, h = geom.get(int(c.geom1)), geom.get(int(c.geom2))
            if g is not None and h is not None and g // 2 != h // 2:
                found.add((min(g, h), max(g, h)))
    return found


def test_two_modules_cannot_touch():
    # a's south meets b's north. a's north lies at x <= 0 and turns about the x axis, while all
    # of b (its rim reaches down to x = 0.08 - 0.0577) stays at x > 0.02; b's south, turning about
    # b's axis (y), lies at y >= 0.08 beyond a's rim at |y| <= 0.0577
    two = parse_morphology({"name": "two", "connections": "auto", "modules": [
        {"name": "a", "lattice": [0, 0, 0], "axis": "+x"},
        {"name": "b", "lattice": [1, 1, 0], "axis": "+y"},
    ]})  # fmt: skip
    assert candidates(two) == [(0, 2), (0, 3), (1, 3)]
    assert pairs_of(two) == []


def test_three_modules_cannot_touch():
    # A module's two neighbours either meet one of its hemispheres (then they are rigidly
    # joined) or lie on either side of its joint, one lattice step (0.08 m) along its axis each
    # way; each spans at most 0.0577 m along that axis (a rim) however it turns, and turning
    # about that axis keeps the 0.16 - 2 x 0.0577 m between them. Their own joints only spin
    # their domes in place. So no robot of three modules touches itself.
    rng = np.random.default_rng(0)
    shapes = {}
    for _ in range(60):
        morph = grow(rng, 3, 0.0)
        shapes.setdefault(structure_digest(morph), morph)
    assert len(shapes) >= 3  # straight, bent in the plane, bent out of it
    for morph in shapes.values():
        assert candidates(morph) and pairs_of(morph) == []


def test_five_modules_exactly_the_pair_that_swings_together():
    five = parse_morphology(FIVE)
    m3, m4 = 2 * 3, 2 * 4
    expected = [(m3 + a, m4 + b) for a in (NORTH, SOUTH) for b in (NORTH, SOUTH)]
    assert pairs_of(five) == expected
    # the turn that brings them together: there they touch, through the model's pairs
    robot = build_robot(five)
    model, data = robot.mj_model, mujoco.MjData(robot.mj_model)
    assert model.npair == 4
    for name, angle in OVERLAP.items():
        data.qpos[robot.joint_qpos[five.index(name)]] = angle
    mujoco.mj_forward(model, data)
    geom = {int(g): h for h, g in enumerate(robot.hemisphere_geoms)}
    touching = {
        tuple(sorted((geom[int(c.geom1)], geom[int(c.geom2)])))
        for c in data.contact[: data.ncon]
        if c.geom1 in geom and c.geom2 in geom
    }
    assert touching and touching <= set(expected)
    # at random angles C MuJoCo finds all four touching, and no other pair
    assert touching_in_samples(five, 600) == set(expected)


@pytest.mark.parametrize("name", ["quadrupedal", "random"])
def test_what_touches_in_samples_is_within_the_bound(name):
    morph = (RandomRobots(1, (7, 7), seed=7).generate()[0] if name == "random"
             else get_robot(name))  # fmt: skip
    bound = set(pairs_of(morph))
    found = touching_in_samples(morph, 300)
    assert found <= bound
    assert len(bound) < len(candidates(morph)) / 4  # decided per pair, not all of them
    if name == "random":
        assert len(found) >= 4  # a robot that does touch itself


def test_self_collision_needs_a_dome_shape():
    five = parse_morphology(FIVE)
    with pytest.raises(ValueError, match="self-collision needs a dome shape"):
        build_robot(five, collision="sphere")
    assert build_robot(dataclasses.replace(five, self_collision=False), collision="sphere")


def test_models_without_self_collision_are_unchanged():
    preset = PRESETS["realistic"]
    for name in SHIPPED:
        morph = get_robot(name)
        off = build_mjcf(morph, preset)
        assert hashlib.sha256(off.encode()).hexdigest()[:16] == BEFORE[name]
        assert "<contact>" not in off and build_robot(morph).mj_model.npair == 0
        assert self_contact_pairs(morph) == ()
    # turned on, the pairs and nothing else are added
    five = parse_morphology(FIVE)
    on = build_mjcf(five, preset)
    head, block = on.split("\n  <contact>\n")
    assert head + "\n</mujoco>\n" == build_mjcf(dataclasses.replace(five, self_collision=False),
                                                  preset)  # fmt: skip
    assert block.count("<pair ") == len(self_contact_pairs(five)) == 4


def test_pairs_in_packed_worlds_and_budgets():
    five = parse_morphology(FIVE)
    world = PackedRobot.build([build_robot(five), build_robot(get_robot("two-wheeler"))])
    model = world.mj_model
    assert model.npair == 4
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
             for g in (*model.pair_geom1, *model.pair_geom2)}  # fmt: skip
    assert names == {f"r0/m{i}/{s}" for i in (3, 4) for s in ("north", "south")}
    robot = build_robot(five)
    # warp: room for 4 contacts for each hemisphere with the floor and for each pair
    assert physics.budget_for(robot).contacts == 4 * (10 + 4)
    assert physics.budget_for(world).contacts == 4 * (10 + 6 + 4)


def test_self_collision_keeps_modules_from_passing_through_each_other():
    # a random robot of 7 modules that folds onto itself under whole turns (7 s periods)
    morph = RandomRobots(1, (7, 7), seed=7).generate()[0]
    actions = np.random.default_rng(0).integers(1, 3, (3, morph.n_modules))  # Right/LeftRotate
    model = build_robot(morph).mj_model
    pairs = list(zip(model.pair_geom1, model.pair_geom2, strict=True))
    assert len(pairs) >= 4
    deepest = {}
    for on in (True, False):
        robot = build_robot(dataclasses.replace(morph, self_collision=on))
        qpos, _ = native_rollout(robot, TrialConfig(period_s=7.0), actions)
        assert np.isfinite(qpos).all()
        data = mujoco.MjData(model)
        gaps = []
        for q in qpos[::5]:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            gaps += [mujoco.mj_geomDistance(model, data, int(a), int(b), 0.1, None)
                     for a, b in pairs]  # fmt: skip
        deepest[on] = min(gaps)
    assert deepest[True] > -0.01  # soft contact: a few millimetres at most
    assert deepest[False] < -0.03  # without it, the domes pass through each other


def test_cli_self_collision_flag(tmp_path):
    plain = {**FIVE, "self_collision": False}
    (tmp_path / "five.json").write_text(json.dumps(plain))
    for flags, pairs in (([], 0), (["--self-collision"], 4)):
        out = tmp_path / f"five{len(flags)}.xml"
        r = cli_inline("show", "--morphology", tmp_path / "five.json", "--mjcf", out, *flags)
        assert r.returncode == 0, r.stderr
        assert out.read_text().count("<pair ") == pairs
