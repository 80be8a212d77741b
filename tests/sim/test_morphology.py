"""Tests for mjx_atron.sim.morphology: validation, kinematic tree, shipped robots, fuzzing."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjx_atron.sim.morphology import (
    AXES,
    LATTICE_UNIT,
    MAX_MODULES,
    ROBOT_DIR,
    Module,
    Morphology,
    MorphologyError,
    get_robot,
    load_morphology,
    millipede,
    parse_morphology,
    robot_names,
)

DATA = Path(__file__).resolve().parent.parent / "data" / "ussr-builders.json"
BUILDERS = json.loads(DATA.read_text())["robots"]
USSR_AXES = {"EW": "+x", "WE": "-x", "NS": "-y", "SN": "+y", "DU": "+z", "UD": "-z"}
SHIPPED = {
    "two-wheeler": "TWOWHEELER",
    "snake-4": "SNAKE4",
    "bipedal": "CRAWLER3",
    "tripedal": "CRAWLER2",
    "crawler": "CRAWLER1",
    "quadrupedal": "WALKER1",
    "walker": "WALKER2",
}
# LOOP8 closes a loop through joints. LOOP4 and LOOP7 do not: LOOP4 is exactly WALKER1's ring
# (every module meets both ring neighbours with its south hemisphere), LOOP7 is two such rings
# joined by one module's joint; both are rigid loops and therefore valid.
JOINT_LOOP_BUILDERS = {"LOOP8"}


def builder_dict(key: str, connections: str | None = None) -> dict:
    """Convert a USSR builder (+y up) to a morphology dict in MuJoCo lattice coords (+z up)."""
    robot = BUILDERS[key]
    names = [m["name"] for m in robot["modules"]]
    modules = []
    for m in robot["modules"]:
        x, y, z = m["lattice_xyz_y_up"]
        modules.append({"name": m["name"], "lattice": [x, -z, y], "axis": USSR_AXES[m["axis"]]})
    conns = connections or [[names[i], names[j]] for i, j in robot["connections"]]
    return {"name": key, "modules": modules, "connections": conns}


def mod(name, lattice, axis):
    return {"name": name, "lattice": list(lattice), "axis": axis}


def robot(modules, connections="auto", **extra):
    return {"name": "t", "modules": modules, "connections": connections, **extra}


def check_tree(m: Morphology) -> None:
    """Structural invariants of the kinematic tree."""
    t = m.kinematic_tree()
    n = m.n_modules
    b = t.n_bodies
    assert b == n + 1  # a tree of rigid bodies with one joint per module
    assert t.body_of_hemisphere.shape == (2 * n,)
    assert t.parent.shape == t.joint_module.shape == t.joint_child_side.shape == (b,)
    assert t.parent[0] == -1 and t.joint_module[0] == -1 and t.joint_child_side[0] == -1
    assert all(t.parent[k] < k for k in range(1, b))
    # every non-root body hangs from exactly one joint, every module's joint used exactly once
    assert sorted(t.joint_module[1:].tolist()) == list(range(n))
    for body in range(1, b):
        k, side = int(t.joint_module[body]), int(t.joint_child_side[body])
        assert side in (0, 1)
        assert t.body_of_hemisphere[2 * k + side] == body
        assert t.body_of_hemisphere[2 * k + 1 - side] == t.parent[body]
    assert set(t.body_of_hemisphere.tolist()) == set(range(b))
    for i, j in m.connections:  # connections are rigid
        hi, hj = 2 * i + m.meeting_side(i, j), 2 * j + m.meeting_side(j, i)
        assert t.body_of_hemisphere[hi] == t.body_of_hemisphere[hj]
    counts = np.bincount(t.body_of_hemisphere, minlength=b)
    assert counts[0] == counts.max()
    assert m.kinematic_tree() is t  # cached


# -- valid morphologies ------------------------------------------------------------------------


def test_module_geometry():
    m = Module("a", (1, 1, 0), "-y")
    np.testing.assert_allclose(m.position, [LATTICE_UNIT, LATTICE_UNIT, 0.0])
    assert m.position.dtype == np.float64 and m.axis_vector.dtype == np.float64
    np.testing.assert_array_equal(m.axis_vector, [0.0, -1.0, 0.0])
    assert set(AXES) == {"+x", "-x", "+y", "-y", "+z", "-z"}


def test_two_wheeler_tree():
    m = get_robot("two-wheeler")
    assert m.names == ["axle", "wheel1", "wheel2"]
    # the axle meets both wheels with its south hemisphere, and they meet it with theirs
    assert m.meeting_side(0, 1) == m.meeting_side(0, 2) == 1
    assert m.meeting_side(1, 0) == m.meeting_side(2, 0) == 1
    t = m.kinematic_tree()
    assert t.n_bodies == 4
    root = {h for h in range(6) if t.body_of_hemisphere[h] == 0}
    assert root == {1, 3, 5}  # all south hemispheres
    assert t.parent.tolist() == [-1, 0, 0, 0]
    assert t.joint_module.tolist() == [-1, 0, 1, 2]
    assert t.joint_child_side.tolist() == [-1, 0, 0, 0]
    check_tree(m)


def test_meeting_side_examples():
    m = parse_morphology(robot([mod("a", (0, 0, 0), "+x"), mod("b", (-1, 1, 0), "+y")]))
    assert m.meeting_side(0, 1) == 0  # b lies toward -x: a's north hemisphere
    assert m.meeting_side(1, 0) == 0  # a lies toward -y from b: b's north hemisphere
    with pytest.raises(MorphologyError, match="not lattice neighbours"):
        get_robot("snake-4").meeting_side(0, 2)


def test_quadrupedal_ring_is_rigid():
    m = get_robot("quadrupedal")
    t = m.kinematic_tree()
    ring = [m.names.index(n) for n in ("x1", "x2", "x3", "x4")]
    bodies = {int(t.body_of_hemisphere[2 * i + 1]) for i in ring}
    assert bodies == {0}  # the four south hemispheres form the root body
    assert np.bincount(t.body_of_hemisphere)[0] == 4
    check_tree(m)


def test_rigid_ring_of_four_is_valid():
    mods = [
        mod("a", (0, 0, 0), "+y"),
        mod("b", (1, 1, 0), "+x"),
        mod("c", (2, 0, 0), "-y"),
        mod("d", (1, -1, 0), "-x"),
    ]
    with pytest.raises(MorphologyError, match="closes through its joint"):
        parse_morphology(robot(mods))  # each module meets its neighbours on opposite sides
    mods = [
        mod("a", (0, 0, 0), "+x"),
        mod("b", (1, 1, 0), "-y"),
        mod("c", (2, 0, 0), "-x"),
        mod("d", (1, -1, 0), "+y"),
    ]
    m = parse_morphology(robot(mods))  # each module meets both neighbours with one hemisphere
    assert len(m.connections) == 4 and m.kinematic_tree().n_bodies == 5


def test_disabled_and_active():
    m = parse_morphology(
        robot([mod("a", (0, 0, 0), "+x"), mod("b", (1, 1, 0), "+y")], disabled=["b"])
    )
    assert m.active.tolist() == [True, False]
    assert m.active.dtype == bool
    assert m.active_names == ["a"]
    assert m.modules[1].disabled
    assert parse_morphology(m.to_dict()) == m


def test_single_module():
    m = parse_morphology(robot([mod("solo", (0, 0, 0), "+z")]))
    t = m.kinematic_tree()
    assert t.n_bodies == 2 and t.joint_module.tolist() == [-1, 0]
    assert t.body_of_hemisphere.tolist() == [0, 1]  # tie: lowest hemisphere (north) is the root


@pytest.mark.parametrize("name", [*sorted(SHIPPED), "millipede-3"])
def test_to_dict_round_trip(name):
    m = get_robot(name)
    d = m.to_dict()
    assert isinstance(d["connections"], list)
    assert parse_morphology(json.loads(json.dumps(d))) == m
    assert parse_morphology(json.loads(m.to_json())) == m


def test_self_collision_field():
    m = get_robot("snake-4")
    assert not m.self_collision and "self_collision" not in m.to_dict()  # written as before
    assert "self_collision" not in m.to_json()
    on = parse_morphology({**m.to_dict(), "self_collision": True})
    assert on.self_collision and on.to_dict()["self_collision"] is True
    assert parse_morphology(json.loads(on.to_json())) == on
    assert on.with_disabled(["snake0"]).self_collision
    assert parse_morphology({**m.to_dict(), "self_collision": False}) == m
    with pytest.raises(MorphologyError, match="'self_collision' must be true or false"):
        parse_morphology({**m.to_dict(), "self_collision": 1})


def test_connections_sorted():
    m = get_robot("walker")
    assert list(m.connections) == sorted(m.connections)
    assert all(i < j for i, j in m.connections)


@pytest.mark.parametrize("n", range(1, 13))
def test_millipede(n):
    m = millipede(n)
    assert m.name == f"millipede-{n}" and m.n_modules == 5 * n
    assert get_robot(f"millipede-{n}") == m
    # spine-arm rings are rigid: 4 connections per segment between spines and arms, +2 legs
    assert len(m.connections) == 4 * n - 2 + 2 * n
    check_tree(m)


@pytest.mark.parametrize("n", [0, 13, -1, 2.0, True, "3"])
def test_millipede_bad_n(n):
    with pytest.raises(MorphologyError, match="millipede"):
        millipede(n)


# -- shipped robots and the 2008 builders --------------------------------------------------------


@pytest.mark.parametrize("key", sorted(BUILDERS))
def test_builders_convert(key):
    explicit = builder_dict(key)
    if key in JOINT_LOOP_BUILDERS:
        with pytest.raises(MorphologyError, match="loop of connections closes through its joint"):
            parse_morphology(explicit)
        return
    m = parse_morphology(explicit)
    # the builders' explicit connections are exactly the lattice-neighbour pairs ("auto")
    assert parse_morphology(builder_dict(key, "auto")).connections == m.connections
    check_tree(m)


def test_loop4_is_walker1_ring():
    loop4 = builder_dict("LOOP4")
    walker1 = builder_dict("WALKER1")
    assert loop4["modules"] == walker1["modules"][:4]
    ring = [c for c in walker1["connections"] if c[0][0] == c[1][0] == "x"]
    assert loop4["connections"] == ring
    assert parse_morphology(loop4).kinematic_tree().n_bodies == 5


def test_loop8_names_a_joint():
    with pytest.raises(MorphologyError, match=r"module 'y2': a loop of connections closes"):
        parse_morphology(builder_dict("LOOP8"))


@pytest.mark.parametrize("stem", sorted(SHIPPED))
def test_shipped_file_matches_builder(stem):
    path = ROBOT_DIR / f"{stem}.json"
    m = load_morphology(path)
    expected = parse_morphology(builder_dict(SHIPPED[stem]))
    assert m.name == stem
    assert SHIPPED[stem] in m.description
    assert m.modules == expected.modules
    assert m.connections == expected.connections
    raw = json.loads(path.read_text())
    assert isinstance(raw["connections"], list)  # topology written out, not "auto"
    assert get_robot(stem) == m
    check_tree(m)


def test_robot_names():
    names = robot_names()
    assert set(names[:7]) == set(SHIPPED) and len(names) == 10
    assert names[7:] == ["millipede-2", "millipede-6", "millipede-12"]
    counts = [get_robot(n).n_modules for n in names[:7]]
    assert counts == sorted(counts)
    for n in names:
        get_robot(n)


@pytest.mark.parametrize("name", ["nope", "millipede-0", "millipede-13", "", "../walker", 3])
def test_get_robot_unknown(name):
    with pytest.raises(MorphologyError, match=r"known: .*two-wheeler"):
        get_robot(name)


# -- validation errors ---------------------------------------------------------------------------

A = mod("a", (0, 0, 0), "+x")
B = mod("b", (1, 1, 0), "+y")

BAD = {
    "off lattice": (
        robot([A, mod("m3", (1, 0, 0), "+y")]),
        r"module 'm3': lattice site \[1, 0, 0\]"
        r" is off the lattice \(x\+y\+z must be even\)",
    ),
    "overlap": (robot([A, mod("b", (0, 0, 0), "+y")]), "module 'a' and module 'b' overlap"),
    "parallel same": (
        robot([A, mod("b", (1, 1, 0), "+x")]),
        "module 'a' and module 'b' are neighbours with parallel axes",
    ),
    "parallel opposite": (
        robot([A, mod("b", (1, -1, 0), "-x")]),
        "module 'a' and module 'b' are neighbours with parallel axes",
    ),
    "not facing": (
        robot([A, mod("b", (1, 1, 0), "+z")]),
        "module 'a' and module 'b' are neighbours but no connectors face each other",
    ),
    "not facing unconnected": (
        robot([A, B, mod("c", (0, 1, 1), "+y")], [["a", "b"], ["b", "c"]]),
        "module 'a' and module 'c' are neighbours but no connectors face",
    ),
    "not neighbours": (
        robot([A, mod("b", (2, 0, 0), "+y")], [["a", "b"]]),
        "module 'a' and module 'b' are connected but are not lattice neighbours",
    ),
    "unknown connection": (robot([A, B], [["a", "zz"]]), "unknown module 'zz'"),
    "self connection": (
        robot([A, B], [["a", "b"], ["b", "b"]]),
        "module 'b' is connected to itself",
    ),
    "duplicate connection": (
        robot([A, B], [["a", "b"], ["b", "a"]]),
        "duplicate connection between module 'b' and module 'a'",
    ),
    "unknown disabled": (robot([A, B], disabled=["q"]), "'disabled' names unknown module 'q'"),
    "disabled twice": (robot([A, B], disabled=["a", "a"]), "module 'a' twice"),
    "disconnected": (robot([A, B, mod("far", (4, 0, 0), "+x")]), "module 'far' is not connected"),
    "disconnected explicit": (robot([A, B], []), "module 'b' is not connected"),
    "joint loop": (
        robot(
            [
                mod("a", (0, 0, 0), "+y"),
                mod("b", (1, 1, 0), "+x"),
                mod("c", (2, 0, 0), "-y"),
                mod("d", (1, -1, 0), "-x"),
            ]
        ),
        "module 'd': a loop of connections closes through its joint",
    ),
    "duplicate name": (robot([A, dict(B, name="a")]), "module 'a': duplicate module name"),
    "bad axis": (robot([A, dict(B, axis="y")]), "module 'b': 'axis' must be one of"),
    "bool lattice": (
        robot([A, dict(B, lattice=[True, True, 0])]),
        "module 'b': 'lattice' must be a list of 3 integers",
    ),
    "float lattice": (
        robot([A, dict(B, lattice=[1.0, 1, 0])]),
        "module 'b': 'lattice' must be a list of 3 integers",
    ),
    "short lattice": (
        robot([A, dict(B, lattice=[1, 1])]),
        "module 'b': 'lattice' must be a list of 3 integers",
    ),
    "huge lattice": (robot([A, dict(B, lattice=[10**9, 10**9, 0])]), "module 'b': .*out of range"),
    "module key typo": (
        robot([A, {"name": "b", "lattice": [1, 1, 0], "axes": "+y"}]),
        "module 'b': unknown key 'axes'",
    ),
    "module missing key": (
        robot([A, {"name": "b", "lattice": [1, 1, 0]}]),
        "module 'b': missing key 'axis'",
    ),
    "module not object": (robot([A, "b"]), r"modules\[1\] must be an object"),
    "module bad name": (robot([A, dict(B, name="")]), r"modules\[1\]: 'name' must be"),
    "top key typo": (dict(robot([A]), conections="auto"), "unknown key 'conections'"),
    "missing modules": ({"name": "t", "connections": "auto"}, "missing key 'modules'"),
    "missing connections": ({"name": "t", "modules": [A]}, "missing key 'connections'"),
    "empty name": (dict(robot([A]), name=""), "'name' must be a non-empty string"),
    "empty modules": (robot([]), "'modules' must be a non-empty list"),
    "bad connections": (robot([A, B], "all"), "'connections' must be \"auto\" or a list"),
    "bad pair": (robot([A, B], [["a", "b", "c"]]), r"connections\[0\] must be a pair"),
    "not object": ([A], "top level must be a JSON object"),
    "bad description": (dict(robot([A]), description=3), "'description' must be a string"),
    "too many": (
        robot([mod(f"m{i}", (2 * i, 0, 0), "+x") for i in range(MAX_MODULES + 1)]),
        "too many modules",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_validation_errors(case):
    data, pattern = BAD[case]
    with pytest.raises(MorphologyError, match=pattern) as info:
        parse_morphology(copy.deepcopy(data), "bad.json")
    msg = str(info.value)
    assert msg.startswith("bad.json: ") and "\n" not in msg
    assert isinstance(info.value, ValueError)


def test_max_modules_ok():
    mods = [mod(f"s{i}", (-2 * i, 0, 0), "+x") for i in range(32)]
    mods += [mod(f"a{i}", (-2 * i + 1, 1, 0), "-y") for i in range(32)]
    m = parse_morphology(robot(mods))
    assert m.n_modules == MAX_MODULES
    check_tree(m)


def test_load_errors(tmp_path):
    with pytest.raises(MorphologyError, match="cannot read"):
        load_morphology(tmp_path / "missing.json")
    with pytest.raises(MorphologyError, match="cannot read"):
        load_morphology(tmp_path)
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(MorphologyError, match="invalid JSON"):
        load_morphology(bad)
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(MorphologyError):
        load_morphology(bad)
    bad.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(MorphologyError):
        load_morphology(bad)
    bad.write_text(json.dumps(robot([A, B])))
    assert load_morphology(str(bad)).n_modules == 2


# -- fuzzing -------------------------------------------------------------------------------------

SCALARS = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.integers(-3, 3)
    | st.floats(allow_nan=True)
    | st.text(max_size=6)
    | st.sampled_from(["auto", "a", "b", "s0", "a0l", "x1", "+x", "-y", "+z", "name", ""])
)
JSON_LIKE = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(["name", "modules", "connections", "lattice", "axis", "disabled"])
            | st.text(max_size=4),
            inner,
            max_size=4,
        )
    ),
    max_leaves=12,
)
VALID = [get_robot(n).to_dict() for n in ("two-wheeler", "quadrupedal", "tripedal")]
VALID.append(millipede(2).to_dict())


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for k, v in enumerate(obj):
            yield from _paths(v, (*prefix, k))


@st.composite
def mutated_valid(draw):
    data = copy.deepcopy(draw(st.sampled_from(VALID)))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))[1:]
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        key = path[-1]
        kind = draw(st.sampled_from(["replace", "delete", "tweak", "axis", "dup"]))
        if kind == "delete":
            del parent[key]
        elif kind == "tweak" and isinstance(parent[key], int):
            parent[key] += draw(st.sampled_from([-2, -1, 1, 2]))
        elif kind == "axis":
            parent[key] = draw(st.sampled_from(list(AXES)))
        elif kind == "dup" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        else:
            parent[key] = draw(JSON_LIKE)
    return data


def _check_outcome(data) -> None:
    try:
        m = parse_morphology(data, "fuzz")
    except MorphologyError as err:
        assert "\n" not in str(err)
        return
    assert isinstance(m, Morphology)
    assert parse_morphology(m.to_dict()) == m
    check_tree(m)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    JSON_LIKE
    | st.fixed_dictionaries({"name": JSON_LIKE, "modules": JSON_LIKE, "connections": JSON_LIKE})
)
def test_fuzz_random_structures(data):
    _check_outcome(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_valid())
def test_fuzz_mutated_valid(data):
    _check_outcome(data)


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=64) | st.text(max_size=64).map(str.encode))
def test_fuzz_load_bytes(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("fuzz") / "robot.json"
    path.write_bytes(blob)
    try:
        m = load_morphology(path)
    except MorphologyError:
        return
    assert isinstance(m, Morphology)
