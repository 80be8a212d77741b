"""Tests for mjx_atron.sim.random_morphology and `mjx-atron morphologies random`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli_inline

from mjx_atron.sim.morphology import get_robot, load_morphology, parse_morphology
from mjx_atron.sim.morphology_digest import structure_digest
from mjx_atron.sim.random_morphology import (
    GenerationError,
    RandomRobots,
    floor_modules_settled,
    grow,
    random_name,
)


def test_every_drawn_robot_is_valid_and_distinct():
    robots = RandomRobots(8, (3, 7), seed=1).generate()
    assert len(robots) == 8
    digests = [structure_digest(m) for m in robots]
    assert len(set(digests)) == 8  # distinct up to the lattice's symmetries
    for morph, digest in zip(robots, digests, strict=True):
        assert morph.name == random_name(digest)
        assert 3 <= morph.n_modules <= 7
        assert morph.self_collision
        again = parse_morphology(json.loads(morph.to_json()))  # what a file holds validates
        assert again.to_dict() == morph.to_dict()
        # every pair of lattice neighbours is connected, as "auto" would
        auto = parse_morphology({**morph.to_dict(), "connections": "auto"})
        assert auto.connections == morph.connections
        assert floor_modules_settled(morph) >= 1


def test_the_same_seed_draws_the_same_robots():
    a = [m.to_json() for m in RandomRobots(4, (4, 6), seed=5).generate()]
    b = [m.to_json() for m in RandomRobots(4, (4, 6), seed=5).generate()]
    c = [m.to_json() for m in RandomRobots(4, (4, 6), seed=6).generate()]
    assert a == b and a != c


def test_robots_already_taken_are_skipped():
    first = RandomRobots(4, (4, 6), seed=2).generate()
    taken = {m.name for m in first[:2]}
    gen = RandomRobots(4, (4, 6), seed=2)
    second = gen.generate(taken)
    assert [m.name for m in second[:2]] == [m.name for m in first[2:]]
    assert not taken & {m.name for m in second} and gen.duplicates >= 2


def test_disabled_share():
    rng = np.random.default_rng(0)
    for n in (1, 2, 5, 8):
        for share, expected in ((0.0, 0), (0.5, min(round(0.5 * n), n - 1)), (1.0, n - 1)):
            morph = grow(rng, n, share)
            assert morph is not None and morph.n_modules == n
            assert int((~morph.active).sum()) == expected


def test_floor_modules_settled():
    assert floor_modules_settled(get_robot("snake-4")) == 4  # it lies flat
    assert floor_modules_settled(get_robot("quadrupedal")) == 4  # on its four legs, ring above
    gen = RandomRobots(3, (5, 8), seed=3, floor_modules=4)
    robots = gen.generate()
    assert all(floor_modules_settled(m) >= 4 for m in robots)
    assert gen.off_floor > 0  # the rule turned robots away


def test_too_few_distinct_robots_is_an_error():
    # one module has one shape (and 2 modules one more): three distinct robots do not exist
    with pytest.raises(GenerationError, match="found 2 distinct robots"):
        RandomRobots(3, (1, 2), seed=0, max_draws=60).generate()
    with pytest.raises(GenerationError, match="floor modules"):
        RandomRobots(3, (2, 3), seed=0, floor_modules=4)


def test_cli_writes_valid_files_named_by_digest(tmp_path):
    out = tmp_path / "robots"
    args = ["morphologies", "random", "--count", "3", "--modules", "4-6", "--seed", "9",
            "--quiet", "--out", out]  # fmt: skip
    r = cli_inline(*args)
    assert r.returncode == 0, r.stderr
    assert f"wrote 3 robots of 4-6 modules to {out}" in r.stdout
    files = sorted(out.glob("*.json"))
    assert len(files) == 3
    for f in files:
        morph = load_morphology(f)
        assert f.stem == morph.name == random_name(structure_digest(morph))
    first = {f.name: f.read_text() for f in files}
    # again into the same folder: three more, the first three untouched, none written twice
    assert cli_inline(*args).returncode == 0
    assert len(list(out.glob("*.json"))) == 6
    assert all((out / name).read_text() == text for name, text in first.items())
    # the same seed into a new folder: the same files
    assert cli_inline(*args[:-1], tmp_path / "again").returncode == 0
    assert {f.name: f.read_text() for f in (tmp_path / "again").glob("*.json")} == first


@pytest.mark.parametrize(
    "flags,words",
    [
        (["--modules", "6-4"], ["--modules", "6-4"]),
        (["--modules", "4-6", "--floor-modules", "7"], ["--floor-modules 7"]),
        (["--modules", "4-6", "--disabled-share", "1.5"], ["--disabled-share", "1.5"]),
    ],
)
def test_cli_bad_input_is_one_line(tmp_path, flags, words):
    args = ["morphologies", "random", "--count", "2", "--quiet", "--out", tmp_path / "o"]
    assert_usage_error(cli_inline(*args, *flags), *words)
    assert not (tmp_path / "o").exists()
