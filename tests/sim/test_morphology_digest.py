"""Tests for mjx_atron.sim.morphology_digest: the lattice's symmetries and the structure digest."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mjx_atron.sim.morphology import AXES, get_robot, parse_morphology, robot_names
from mjx_atron.sim.morphology_digest import (
    LATTICE_SYMMETRIES,
    canonical_structure,
    structure_digest,
)

AXIS_NAME = {v: k for k, v in AXES.items()}
NEIGHBOUR_OFFSETS = {
    o for o in itertools.product((-1, 0, 1), repeat=3) if sorted(map(abs, o)) == [0, 1, 1]
}
SHIPPED = [n for n in robot_names() if not n.startswith("millipede")]


def copy_of(morph, g=None, shift=(0, 0, 0), order=None, names=None, flip=()):
    """The robot turned by g, moved by shift, its modules listed in `order`, renamed by `names`
    (old -> new) and with the modules in `flip` turned end for end (axis sign reversed).
    """
    g = np.eye(3, dtype=int) if g is None else g
    order = list(range(morph.n_modules)) if order is None else order
    names = names or {}
    d = morph.to_dict()
    modules = []
    for k in order:
        m = d["modules"][k]
        axis = tuple(int(c) for c in g @ np.asarray(AXES[m["axis"]]))
        if m["name"] in flip:
            axis = tuple(-c for c in axis)
        site = [int(c) for c in g @ np.asarray(m["lattice"]) + np.asarray(shift)]
        modules.append({"name": names.get(m["name"], m["name"]), "lattice": site,
                        "axis": AXIS_NAME[axis]})  # fmt: skip
    conns = [[names.get(a, a), names.get(b, b)] for a, b in d["connections"]]
    disabled = [names.get(n, n) for n in d["disabled"]]
    return parse_morphology({"name": "copy", "modules": modules, "connections": conns,
                             "disabled": disabled})  # fmt: skip


def test_symmetries_are_the_lattice_point_group():
    mats = {g.tobytes() for g in LATTICE_SYMMETRIES}
    assert len(mats) == 48
    dets = sorted(round(np.linalg.det(g)) for g in LATTICE_SYMMETRIES)
    assert dets.count(1) == 24 and dets.count(-1) == 24  # the 24 rotations and their mirrors
    for g in LATTICE_SYMMETRIES:
        assert (g @ g.T == np.eye(3)).all()
        assert {tuple(g @ np.asarray(o)) for o in NEIGHBOUR_OFFSETS} == NEIGHBOUR_OFFSETS
        assert {tuple(g @ np.asarray(a)) for a in AXES.values()} == set(AXES.values())
        for site in itertools.product(range(-2, 3), repeat=3):
            if sum(site) % 2 == 0:
                assert sum(g @ np.asarray(site)) % 2 == 0
    for a, b in itertools.product(LATTICE_SYMMETRIES, repeat=2):  # closed: a group
        assert (a @ b).tobytes() in mats
    # nothing else: of all 3^9 matrices with entries in {-1, 0, 1}, only they keep the set of
    # neighbour offsets
    every = np.asarray(list(itertools.product((-1, 0, 1), repeat=9))).reshape(-1, 3, 3)
    offsets = np.asarray(sorted(NEIGHBOUR_OFFSETS))  # (12, 3)
    moved = np.einsum("gij,oj->goi", every, offsets)  # (3^9, 12, 3)
    hits = (moved[:, :, None, :] == offsets[None, None]).all(-1).any(-1).all(-1)
    assert {g.astype(np.int64).tobytes() for g in every[hits]} == mats


@pytest.mark.parametrize("name", SHIPPED)
def test_digest_invariant_under_symmetries(name):
    morph = get_robot(name)
    digest = structure_digest(morph)
    assert len(digest) == 16 and int(digest, 16) >= 0
    for g in LATTICE_SYMMETRIES:
        assert structure_digest(copy_of(morph, g, shift=(3, -1, 2))) == digest


@pytest.mark.parametrize("name", SHIPPED)
def test_digest_invariant_under_renaming_and_reordering(name):
    morph = get_robot(name)
    rng = np.random.default_rng(7)
    order = [int(k) for k in rng.permutation(morph.n_modules)]
    # "wheel..." names keep their rubber dome (model.py), so keep that prefix when renaming
    names = {n: (n if n.startswith("wheel") else "q") + f"{k}" for k, n in
             enumerate(morph.names[::-1])}  # fmt: skip
    g = LATTICE_SYMMETRIES[int(rng.integers(48))]
    copy = copy_of(morph, g, order=order, names=names)
    assert copy.names != morph.names
    assert canonical_structure(copy) == canonical_structure(morph)
    assert structure_digest(copy) == structure_digest(morph)


def test_digest_invariant_under_turning_a_module_end_for_end():
    snake = get_robot("snake-4")
    assert structure_digest(copy_of(snake, flip={"snake1", "snake2"})) == structure_digest(snake)
    tw = get_robot("two-wheeler")
    assert structure_digest(copy_of(tw, flip={"axle"})) == structure_digest(tw)
    # a wheel's ends differ: its north dome is the rubber one
    assert structure_digest(copy_of(tw, flip={"wheel1"})) != structure_digest(tw)
    assert structure_digest(copy_of(tw, names={"wheel1": "hub1"})) != structure_digest(tw)


def placed(morph):
    """The robot's modules as (site relative to the lowest, axis line), without symmetry."""
    sites = sorted(m.lattice for m in morph.modules)
    low = np.asarray(sites[0])
    return frozenset((tuple(np.asarray(m.lattice) - low), m.axis[1]) for m in morph.modules)


def test_mirror_images_share_a_digest():
    # a chain whose three bonds span space: no rotation turns it into its mirror image
    chiral = parse_morphology({"name": "c", "modules": [
        {"name": "a", "lattice": [0, 0, 0], "axis": "+x"},
        {"name": "b", "lattice": [1, 1, 0], "axis": "+y"},
        {"name": "c", "lattice": [1, 2, 1], "axis": "+z"},
        {"name": "d", "lattice": [2, 2, 2], "axis": "+x"},
    ], "connections": "auto"})  # fmt: skip
    mirror = copy_of(chiral, np.diag([1, 1, -1]))
    rotations = [g for g in LATTICE_SYMMETRIES if round(np.linalg.det(g)) == 1]
    assert len(rotations) == 24
    assert all(placed(copy_of(chiral, g)) != placed(mirror) for g in rotations)
    snake = get_robot("snake-4")  # flat: a rotation turns it into its mirror image
    flat_mirror = placed(copy_of(snake, np.diag([1, 1, -1])))
    assert any(placed(copy_of(snake, g)) == flat_mirror for g in rotations)
    assert structure_digest(mirror) == structure_digest(chiral)


def test_different_robots_differ():
    digests = {structure_digest(get_robot(n)) for n in SHIPPED}
    assert len(digests) == len(SHIPPED)
    chain = {"name": "c", "connections": "auto"}
    straight = parse_morphology({**chain, "modules": [
        {"name": "a", "lattice": [0, 0, 0], "axis": "+x"},
        {"name": "b", "lattice": [1, 1, 0], "axis": "+y"},
        {"name": "c", "lattice": [2, 2, 0], "axis": "+x"},
    ]})  # fmt: skip
    # the same sites as `straight`'s first two; the third module's site and so its axis differ
    bent = parse_morphology({**chain, "modules": [
        {"name": "a", "lattice": [0, 0, 0], "axis": "+x"},
        {"name": "b", "lattice": [1, 1, 0], "axis": "+y"},
        {"name": "c", "lattice": [1, 2, 1], "axis": "+z"},
    ]})  # fmt: skip
    assert structure_digest(straight) != structure_digest(bent)
    snake = get_robot("snake-4")
    ends = {structure_digest(snake.with_disabled([n])) for n in ("snake0", "snake3")}
    middles = {structure_digest(snake.with_disabled([n])) for n in ("snake1", "snake2")}
    assert len(ends) == 1 and len(middles) == 1  # the chain's two ends are alike, and its middles
    assert ends != middles and structure_digest(snake) not in ends | middles
    # a missing connection between neighbours is another robot
    ring = get_robot("quadrupedal")
    d = ring.to_dict()
    open_ring = parse_morphology({**d, "connections": d["connections"][1:]})
    assert structure_digest(open_ring) != structure_digest(ring)
