"""ATRON robot morphologies: lattice layout, JSON files, validation and the kinematic tree."""

from __future__ import annotations

import dataclasses
import json
import numbers
import re
import reprlib
from collections import deque
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

__all__ = [
    "AXES",
    "LATTICE_UNIT",
    "MAX_COORD",
    "MAX_MODULES",
    "ROBOT_DIR",
    "KinematicTree",
    "Module",
    "Morphology",
    "MorphologyError",
    "get_robot",
    "load_morphology",
    "millipede",
    "parse_morphology",
    "robot_names",
]

LATTICE_UNIT = 0.08  # metres per lattice unit; neighbours are sqrt(2) * LATTICE_UNIT apart
MAX_MODULES = 64
MAX_COORD = 1000  # |lattice coordinate| limit (80 m), keeps positions finite and sane
MAX_MILLIPEDE = 12
AXES: dict[str, tuple[int, int, int]] = {
    "+x": (1, 0, 0),
    "-x": (-1, 0, 0),
    "+y": (0, 1, 0),
    "-y": (0, -1, 0),
    "+z": (0, 0, 1),
    "-z": (0, 0, -1),
}
NORTH, SOUTH = 0, 1

_TOP_KEYS = ("name", "description", "modules", "connections", "disabled", "self_collision")
_REQUIRED_TOP = ("name", "modules", "connections")
_MODULE_KEYS = ("name", "lattice", "axis")
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,63}")
_MILLIPEDE_RE = re.compile(r"millipede-([0-9]{1,3})")

_repr = reprlib.Repr()
_repr.maxstring = 40
_repr.maxother = 40
_repr.maxlevel = 2
_repr.maxlist = _repr.maxtuple = _repr.maxdict = 4


def _short(value: object) -> str:
    """Return a bounded, single-line repr of arbitrary user data for error messages."""
    try:
        text = _repr.repr(value)
    except Exception:  # a hostile __repr__ must not escape
        text = f"<{type(value).__name__}>"
    return text.replace("\n", "\\n").replace("\r", "\\r")


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _is_seq(value: object) -> bool:
    return isinstance(value, (list, tuple))


class MorphologyError(ValueError):
    """An invalid morphology description; the message is one line naming the culprit."""


def _is_neighbour_offset(offset: tuple[int, int, int]) -> bool:
    return sorted(abs(c) for c in offset) == [0, 1, 1]


def _axis_index(axis: str) -> int:
    return "xyz".index(axis[1])


@dataclass(frozen=True)
class Module:
    """One ATRON module: two hemispheres (north at -axis, south at +axis) and one joint."""

    name: str
    lattice: tuple[int, int, int]
    axis: str
    disabled: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.fullmatch(self.name):
            raise MorphologyError(
                f"module name {_short(self.name)} must be 1-64 letters, digits, '_', '.' or '-'"
                " (not starting with '.' or '-')"
            )
        if (
            not _is_seq(self.lattice)
            or len(self.lattice) != 3
            or not all(_is_int(c) for c in self.lattice)
        ):
            raise MorphologyError(
                f"module {self.name!r}: 'lattice' must be a list of 3 integers,"
                f" got {_short(self.lattice)}"
            )
        lattice = tuple(int(c) for c in self.lattice)
        object.__setattr__(self, "lattice", lattice)
        if any(abs(c) > MAX_COORD for c in lattice):
            raise MorphologyError(
                f"module {self.name!r}: lattice site {list(lattice)} is out of range"
                f" (|coordinate| <= {MAX_COORD})"
            )
        if sum(lattice) % 2:
            raise MorphologyError(
                f"module {self.name!r}: lattice site {list(lattice)} is off the lattice"
                " (x+y+z must be even)"
            )
        if not isinstance(self.axis, str) or self.axis not in AXES:
            raise MorphologyError(
                f"module {self.name!r}: 'axis' must be one of {', '.join(AXES)},"
                f" got {_short(self.axis)}"
            )
        if not isinstance(self.disabled, (bool, np.bool_)):
            raise MorphologyError(f"module {self.name!r}: 'disabled' must be a bool")
        object.__setattr__(self, "disabled", bool(self.disabled))

    @property
    def position(self) -> np.ndarray:
        """Return the centre in metres, float64 (3,)."""
        return np.asarray(self.lattice, dtype=np.float64) * LATTICE_UNIT

    @property
    def axis_vector(self) -> np.ndarray:
        """Return the unit joint axis (local +z), float64 (3,)."""
        return np.asarray(AXES[self.axis], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """Rigid bodies (clusters of hemispheres) linked by module joints into a tree.

    Bodies are numbered in BFS order from the root, so ``parent[b] < b``. The root (body 0) is
    the rigid cluster with the most hemispheres, ties broken by the lowest hemisphere index.
    BFS visits a body's joints in increasing module index. Hemisphere ``h = 2*i + side``
    (side 0 north, 1 south). Arrays are read-only.
    """

    body_of_hemisphere: np.ndarray  # int (2*M,)
    parent: np.ndarray  # int (B,), -1 for the root
    joint_module: np.ndarray  # int (B,), module whose joint links body b to its parent; -1 root
    joint_child_side: np.ndarray  # int (B,), side of joint_module lying in body b; -1 root

    @property
    def n_bodies(self) -> int:
        return int(self.parent.shape[0])


def _find(uf: list[int], a: int) -> int:
    while uf[a] != a:
        uf[a] = uf[uf[a]]
        a = uf[a]
    return a


@dataclass(frozen=True)
class Morphology:
    """A validated ATRON robot: modules on the FCC lattice plus rigid connections."""

    name: str
    modules: tuple[Module, ...]
    connections: tuple[tuple[int, int], ...]  # sorted pairs (i < j), sorted
    description: str = ""
    self_collision: bool = False  # hemispheres that can reach each other collide (model.py)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise MorphologyError("'name' must be a non-empty string")
        if not isinstance(self.description, str):
            raise MorphologyError("'description' must be a string")
        if not isinstance(self.self_collision, bool):
            raise MorphologyError("'self_collision' must be true or false")
        if not _is_seq(self.modules) or not all(isinstance(m, Module) for m in self.modules):
            raise MorphologyError("modules must be a sequence of Module")
        object.__setattr__(self, "modules", tuple(self.modules))
        if not self.modules:
            raise MorphologyError("a robot needs at least one module")
        if len(self.modules) > MAX_MODULES:
            raise MorphologyError(
                f"too many modules ({len(self.modules)} > MAX_MODULES = {MAX_MODULES})"
            )
        n = len(self.modules)
        if not _is_seq(self.connections) or not all(
            _is_seq(c) and len(c) == 2 and all(_is_int(k) for k in c) for c in self.connections
        ):
            raise MorphologyError("connections must be a sequence of (i, j) index pairs")
        conns = tuple((int(i), int(j)) for i, j in self.connections)
        object.__setattr__(self, "connections", conns)
        if any(not 0 <= i < j < n for i, j in conns) or list(conns) != sorted(set(conns)):
            raise MorphologyError("connections must be sorted, unique index pairs (i < j)")
        self._check_layout()
        self._check_connections()
        object.__setattr__(self, "_tree", self._build_tree())

    # -- validation ----------------------------------------------------------------------------

    def _check_layout(self) -> None:
        seen_names: dict[str, int] = {}
        seen_sites: dict[tuple[int, int, int], int] = {}
        for i, m in enumerate(self.modules):
            if m.name in seen_names:
                raise MorphologyError(f"module {m.name!r}: duplicate module name")
            seen_names[m.name] = i
            if m.lattice in seen_sites:
                other = self.modules[seen_sites[m.lattice]].name
                raise MorphologyError(
                    f"module {other!r} and module {m.name!r} overlap at lattice site"
                    f" {list(m.lattice)}"
                )
            seen_sites[m.lattice] = i
        for i, a in enumerate(self.modules):
            for b in self.modules[i + 1 :]:
                offset = tuple(q - p for p, q in zip(a.lattice, b.lattice, strict=True))
                if not _is_neighbour_offset(offset):
                    continue
                ka, kb = _axis_index(a.axis), _axis_index(b.axis)
                if ka == kb:
                    raise MorphologyError(
                        f"module {a.name!r} and module {b.name!r} are neighbours with parallel"
                        f" axes ({a.axis} and {b.axis})"
                    )
                if offset[ka] == 0 or offset[kb] == 0:
                    raise MorphologyError(
                        f"module {a.name!r} and module {b.name!r} are neighbours but no"
                        " connectors face each other"
                    )

    def _check_connections(self) -> None:
        mods = self.modules
        for i, j in self.connections:
            offset = tuple(q - p for p, q in zip(mods[i].lattice, mods[j].lattice, strict=True))
            if not _is_neighbour_offset(offset):
                raise MorphologyError(
                    f"module {mods[i].name!r} and module {mods[j].name!r} are connected but are"
                    f" not lattice neighbours (offset {list(offset)})"
                )
        adj: list[list[int]] = [[] for _ in mods]
        for i, j in self.connections:
            adj[i].append(j)
            adj[j].append(i)
        reached = [False] * len(mods)
        reached[0] = True
        queue = deque([0])
        while queue:
            i = queue.popleft()
            for j in adj[i]:
                if not reached[j]:
                    reached[j] = True
                    queue.append(j)
        for i, ok in enumerate(reached):
            if not ok:
                raise MorphologyError(
                    f"module {mods[i].name!r} is not connected to module {mods[0].name!r}"
                    " (the robot must be one connected piece)"
                )

    def _build_tree(self) -> KinematicTree:
        n = len(self.modules)
        uf = list(range(2 * n))
        for i, j in self.connections:
            a = _find(uf, 2 * i + self.meeting_side(i, j))
            b = _find(uf, 2 * j + self.meeting_side(j, i))
            uf[max(a, b)] = min(a, b)
        roots = [_find(uf, h) for h in range(2 * n)]
        for k in range(n):
            if roots[2 * k] == roots[2 * k + 1]:
                raise MorphologyError(
                    f"module {self.modules[k].name!r}: a loop of connections closes through its"
                    " joint (both hemispheres are in one rigid body)"
                )
        # Body graph must be a tree: add joints in module order, the first closing a cycle is named.
        uf_b = list(range(2 * n))
        for k in range(n):
            a, b = _find(uf_b, roots[2 * k]), _find(uf_b, roots[2 * k + 1])
            if a == b:
                raise MorphologyError(
                    f"module {self.modules[k].name!r}: a loop of connections closes through its"
                    " joint (the joints form a cycle between rigid bodies)"
                )
            uf_b[max(a, b)] = min(a, b)
        # Clusters are identified by their smallest hemisphere (the union-find root above).
        size: dict[int, int] = {}
        for r in roots:
            size[r] = size.get(r, 0) + 1
        root_cluster = min(size, key=lambda r: (-size[r], r))
        incident: dict[int, list[tuple[int, int, int]]] = {r: [] for r in size}
        for k in range(n):
            cn, cs = roots[2 * k], roots[2 * k + 1]
            incident[cn].append((k, cs, SOUTH))
            incident[cs].append((k, cn, NORTH))
        body_index = {root_cluster: 0}
        parent, joint_module, joint_side = [-1], [-1], [-1]
        queue = deque([root_cluster])
        while queue:
            c = queue.popleft()
            for k, other, side in incident[c]:  # already in module order
                if other in body_index:
                    continue
                body_index[other] = len(parent)
                parent.append(body_index[c])
                joint_module.append(k)
                joint_side.append(side)
                queue.append(other)

        def ro(values: list[int]) -> np.ndarray:
            arr = np.asarray(values, dtype=np.int64)
            arr.setflags(write=False)
            return arr

        return KinematicTree(
            body_of_hemisphere=ro([body_index[r] for r in roots]),
            parent=ro(parent),
            joint_module=ro(joint_module),
            joint_child_side=ro(joint_side),
        )

    # -- queries -------------------------------------------------------------------------------

    @property
    def n_modules(self) -> int:
        return len(self.modules)

    @property
    def active(self) -> np.ndarray:
        """Return bool (M,): True where the joint is driven (module not in ``disabled``)."""
        return np.array([not m.disabled for m in self.modules], dtype=bool)

    @property
    def names(self) -> list[str]:
        return [m.name for m in self.modules]

    @property
    def active_names(self) -> list[str]:
        """The driven modules' names, in module order (a controller's letters follow it)."""
        return [m.name for m in self.modules if not m.disabled]

    def index(self, name: str) -> int:
        """Return the index of the module called ``name``."""
        for i, m in enumerate(self.modules):
            if m.name == name:
                return i
        raise MorphologyError(f"no module named {_short(name)} in {self.name!r}")

    def meeting_side(self, i: int, j: int) -> int:
        """Which hemisphere of module i (0 north / 1 south) meets lattice neighbour j."""
        a, b = self.modules[i], self.modules[j]
        offset = tuple(q - p for p, q in zip(a.lattice, b.lattice, strict=True))
        if not _is_neighbour_offset(offset):
            raise MorphologyError(
                f"module {a.name!r} and module {b.name!r} are not lattice neighbours"
            )
        dot = sum(o * x for o, x in zip(offset, AXES[a.axis], strict=True))
        return NORTH if dot < 0 else SOUTH

    def kinematic_tree(self) -> KinematicTree:
        """Return the rigid-body tree (computed once, at construction)."""
        return self._tree  # type: ignore[attr-defined]

    def to_dict(self) -> dict:
        """Return a JSON-ready dict that round-trips through ``parse_morphology``; the key
        ``self_collision`` only where it is on (a robot without it is written as before).
        """
        d = {
            "name": self.name,
            "description": self.description,
            "modules": [
                {"name": m.name, "lattice": list(m.lattice), "axis": m.axis} for m in self.modules
            ],
            "connections": [
                [self.modules[i].name, self.modules[j].name] for i, j in self.connections
            ],
            "disabled": [m.name for m in self.modules if m.disabled],
        }
        if self.self_collision:
            d["self_collision"] = True
        return d

    def with_disabled(self, names) -> Morphology:
        """The robot with the named modules held at home, renamed NAME-Kactive (K active)."""
        unknown = sorted(set(names) - set(self.names))
        if unknown:
            raise MorphologyError(f"robot {self.name!r} has no module {unknown[0]!r} to disable")
        modules = tuple(
            dataclasses.replace(m, disabled=m.disabled or m.name in names) for m in self.modules
        )
        active = sum(not m.disabled for m in modules)
        return dataclasses.replace(self, name=f"{self.name}-{active}active", modules=modules)

    def to_json(self) -> str:
        """Return readable JSON text of ``to_dict()``: one module per line."""
        d = self.to_dict()
        mods = ",\n".join(f"    {json.dumps(m)}" for m in d["modules"])
        per_line = 6
        rows = [
            ", ".join(json.dumps(c) for c in d["connections"][k : k + per_line])
            for k in range(0, len(d["connections"]), per_line)
        ]
        conns = ",\n".join(f"    {r}" for r in rows)
        return (
            "{\n"
            f'  "name": {json.dumps(d["name"])},\n'
            f'  "description": {json.dumps(d["description"])},\n'
            f'  "modules": [\n{mods}\n  ],\n'
            f'  "connections": [\n{conns}\n  ],\n'
            f'  "disabled": {json.dumps(d["disabled"])}'
            + (',\n  "self_collision": true' if self.self_collision else "")
            + "\n}\n"
        )


def _neighbour_pairs(modules: list[Module]) -> list[tuple[int, int]]:
    pairs = []
    for i, a in enumerate(modules):
        for j in range(i + 1, len(modules)):
            b = modules[j]
            offset = tuple(q - p for p, q in zip(a.lattice, b.lattice, strict=True))
            if _is_neighbour_offset(offset):
                pairs.append((i, j))
    return pairs


def _parse(data: object) -> Morphology:
    if not isinstance(data, dict):
        raise MorphologyError(f"top level must be a JSON object, got {type(data).__name__}")
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise MorphologyError(f"unknown key {_short(unknown[0])} (allowed: {', '.join(_TOP_KEYS)})")
    for key in _REQUIRED_TOP:
        if key not in data:
            raise MorphologyError(f"missing key {key!r}")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise MorphologyError(f"'name' must be a non-empty string, got {_short(name)}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise MorphologyError(f"'description' must be a string, got {_short(description)}")
    self_collision = data.get("self_collision", False)
    if not isinstance(self_collision, bool):
        raise MorphologyError(
            f"'self_collision' must be true or false, got {_short(self_collision)}"
        )
    raw_modules = data["modules"]
    if not _is_seq(raw_modules) or not raw_modules:
        raise MorphologyError(f"'modules' must be a non-empty list, got {_short(raw_modules)}")
    if len(raw_modules) > MAX_MODULES:
        raise MorphologyError(
            f"too many modules ({len(raw_modules)} > MAX_MODULES = {MAX_MODULES})"
        )

    disabled = data.get("disabled", [])
    if not _is_seq(disabled) or not all(isinstance(d, str) for d in disabled):
        raise MorphologyError(f"'disabled' must be a list of module names, got {_short(disabled)}")

    modules: list[Module] = []
    index: dict[str, int] = {}
    for k, raw in enumerate(raw_modules):
        if not isinstance(raw, dict):
            raise MorphologyError(
                f"modules[{k}] must be an object with keys {', '.join(_MODULE_KEYS)},"
                f" got {_short(raw)}"
            )
        mname = raw.get("name")
        where = (
            f"module {mname!r}"
            if isinstance(mname, str) and _NAME_RE.fullmatch(mname)
            else (f"modules[{k}]")
        )
        extra = [key for key in raw if key not in _MODULE_KEYS]
        if extra:
            raise MorphologyError(
                f"{where}: unknown key {_short(extra[0])} (allowed: {', '.join(_MODULE_KEYS)})"
            )
        for key in _MODULE_KEYS:
            if key not in raw:
                raise MorphologyError(f"{where}: missing key {key!r}")
        if not isinstance(mname, str) or not _NAME_RE.fullmatch(mname):
            raise MorphologyError(
                f"modules[{k}]: 'name' must be 1-64 letters, digits, '_', '.' or '-'"
                f" (not starting with '.' or '-'), got {_short(mname)}"
            )
        if mname in index:
            raise MorphologyError(
                f"module {mname!r}: duplicate module name (modules[{index[mname]}] and"
                f" modules[{k}])"
            )
        index[mname] = k
        lattice = raw["lattice"]
        if not _is_seq(lattice) or len(lattice) != 3 or not all(_is_int(c) for c in lattice):
            raise MorphologyError(
                f"module {mname!r}: 'lattice' must be a list of 3 integers, got {_short(lattice)}"
            )
        modules.append(Module(mname, tuple(lattice), raw["axis"], mname in disabled))

    seen: set[str] = set()
    for d in disabled:
        if d not in index:
            raise MorphologyError(f"'disabled' names unknown module {_short(d)}")
        if d in seen:
            raise MorphologyError(f"'disabled' lists module {d!r} twice")
        seen.add(d)

    raw_conns = data["connections"]
    if isinstance(raw_conns, str) and raw_conns == "auto":
        conns = _neighbour_pairs(modules)
    elif _is_seq(raw_conns):
        found: dict[tuple[int, int], int] = {}
        for k, pair in enumerate(raw_conns):
            if not _is_seq(pair) or len(pair) != 2 or not all(isinstance(p, str) for p in pair):
                raise MorphologyError(
                    f"connections[{k}] must be a pair [name, name], got {_short(pair)}"
                )
            for p in pair:
                if p not in index:
                    raise MorphologyError(f"connections[{k}]: unknown module {_short(p)}")
            a, b = index[pair[0]], index[pair[1]]
            if a == b:
                raise MorphologyError(
                    f"connections[{k}]: module {pair[0]!r} is connected to itself"
                )
            key = (min(a, b), max(a, b))
            if key in found:
                raise MorphologyError(
                    f"connections[{k}]: duplicate connection between module {pair[0]!r} and"
                    f" module {pair[1]!r} (also connections[{found[key]}])"
                )
            found[key] = k
        conns = sorted(found)
    else:
        raise MorphologyError(
            f"'connections' must be \"auto\" or a list of [name, name] pairs, got"
            f" {_short(raw_conns)}"
        )
    return Morphology(name, tuple(modules), tuple(conns), description, self_collision)


def parse_morphology(data: object, source: str = "<morphology>") -> Morphology:
    """Validate a JSON-like description (see docs); any problem raises ``MorphologyError``."""
    try:
        return _parse(data)
    except MorphologyError as err:
        raise MorphologyError(f"{source}: {err}") from None
    except RecursionError:
        raise MorphologyError(f"{source}: input is nested too deeply") from None


def load_morphology(path: str | PathLike) -> Morphology:
    """Read and validate a morphology JSON file."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
        data = json.loads(text)
    except (OSError, UnicodeDecodeError) as err:
        raise MorphologyError(f"{source}: cannot read file ({type(err).__name__})") from None
    except (ValueError, RecursionError) as err:  # JSONDecodeError is a ValueError
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise MorphologyError(f"{source}: invalid JSON ({msg})") from None
    return parse_morphology(data, source)


def millipede(n: int) -> Morphology:
    """Build a millipede of ``n`` segments (1..12), 5 modules each: spine, two arms, two legs.

    Segment i: spine ``s{i}`` at (-2i, 0, 0) axis +x, arms ``a{i}l`` (-2i+1, 1, 0) axis -y and
    ``a{i}r`` (-2i+1, -1, 0) axis +y, legs ``l{i}l`` (-2i+1, 2, -1) and ``l{i}r`` (-2i+1, -2, -1)
    axis +z. Connections are "auto"; each spine-arm ring is a rigid loop.
    """
    if not _is_int(n) or not 1 <= n <= MAX_MILLIPEDE:
        raise MorphologyError(
            f"millipede needs 1 <= n <= {MAX_MILLIPEDE} segments, got {_short(n)}"
        )
    n = int(n)
    modules = []
    for i in range(n):
        x = -2 * i
        modules += [
            {"name": f"s{i}", "lattice": [x, 0, 0], "axis": "+x"},
            {"name": f"a{i}l", "lattice": [x + 1, 1, 0], "axis": "-y"},
            {"name": f"a{i}r", "lattice": [x + 1, -1, 0], "axis": "+y"},
            {"name": f"l{i}l", "lattice": [x + 1, 2, -1], "axis": "+z"},
            {"name": f"l{i}r", "lattice": [x + 1, -2, -1], "axis": "+z"},
        ]
    data = {
        "name": f"millipede-{n}",
        "description": f"Millipede with {n} segments (spine, two arms, two legs each).",
        "modules": modules,
        "connections": "auto",
    }
    return parse_morphology(data, f"millipede({n})")


_PACKAGE = Path(__file__).resolve().parent.parent  # mjx_atron/ (an install ships the robots there)
ROBOT_DIR = (
    _PACKAGE / "morphologies"
    if (_PACKAGE / "morphologies").is_dir()
    else (_PACKAGE.parent / "morphologies")
)
_MILLIPEDE_EXAMPLES = ("millipede-2", "millipede-6", "millipede-12")


def _shipped() -> dict[str, Path]:
    if not ROBOT_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(ROBOT_DIR.glob("*.json")) if p.is_file()}


def robot_names() -> list[str]:
    """List shipped robots (by module count, then name), then examples of ``millipede-N``.

    ``get_robot`` accepts ``millipede-N`` for any N in 1..12, not only the listed examples.
    """
    shipped = _shipped()
    counts = {stem: load_morphology(path).n_modules for stem, path in shipped.items()}
    return sorted(shipped, key=lambda s: (counts[s], s)) + list(_MILLIPEDE_EXAMPLES)


def get_robot(name: str) -> Morphology:
    """Return a shipped robot by file stem, or ``millipede-N`` (1 <= N <= 12)."""
    shipped = _shipped()
    if isinstance(name, str):
        if name in shipped:
            return load_morphology(shipped[name])
        match = _MILLIPEDE_RE.fullmatch(name)
        if match and 1 <= int(match.group(1)) <= MAX_MILLIPEDE:
            return millipede(int(match.group(1)))
    known = [*sorted(shipped), f"millipede-N (N = 1..{MAX_MILLIPEDE})"]
    raise MorphologyError(f"unknown robot {_short(name)}; known: {', '.join(known)}")
