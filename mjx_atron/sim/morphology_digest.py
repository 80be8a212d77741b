"""A digest of a robot's structure, the same for its rotated, reflected and relabelled copies."""

from __future__ import annotations

import hashlib
import itertools
import json

import numpy as np

from mjx_atron.sim.model import NORTH, SOUTH, hemisphere_scale
from mjx_atron.sim.morphology import Morphology

__all__ = ["DIGEST_LENGTH", "LATTICE_SYMMETRIES", "canonical_structure", "structure_digest"]

DIGEST_LENGTH = 16  # hex digits of SHA-256 kept


def _point_group() -> tuple[np.ndarray, ...]:
    """The 48 signed permutation matrices: every integer orthogonal 3x3 matrix. They are the
    point group of the lattice (m-3m, the cube's 24 rotations and their 24 mirror images):
    each maps sites (x + y + z even) to sites, neighbour offsets to neighbour offsets and
    coordinate axes to coordinate axes, and nothing else that fixes a site does.
    """
    ops = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            g = np.zeros((3, 3), dtype=np.int64)
            for row, (col, s) in enumerate(zip(perm, signs, strict=True)):
                g[row, col] = s
            g.setflags(write=False)
            ops.append(g)
    return tuple(ops)


LATTICE_SYMMETRIES = _point_group()


def _hemispheres(morph: Morphology) -> list[tuple[tuple[int, int, int], float]]:
    """(outward direction, mesh scale) of hemisphere h = 2 i + side."""
    out = []
    for i, module in enumerate(morph.modules):
        axis = np.asarray(module.axis_vector, dtype=np.int64)
        for side in (NORTH, SOUTH):
            direction = -axis if side == NORTH else axis
            out.append((tuple(int(c) for c in direction), hemisphere_scale(morph, i, side)))
    return out


def _form(morph: Morphology, g: np.ndarray, hemis) -> tuple:
    sites = np.asarray([m.lattice for m in morph.modules], dtype=np.int64) @ g.T
    order = np.lexsort(sites.T[::-1])
    sites = sites - sites[order[0]]  # the lowest site (x, then y, then z) at the origin
    site = [tuple(int(c) for c in s) for s in sites]
    modules = []
    for i, module in enumerate(morph.modules):
        pair = []
        for side in (NORTH, SOUTH):
            direction, scale = hemis[2 * i + side]
            turned = tuple(int(c) for c in g @ np.asarray(direction))
            pair.append((turned, scale))
        modules.append((site[i], tuple(sorted(pair)), module.disabled))
    links = [tuple(sorted((site[i], site[j]))) for i, j in morph.connections]
    return (tuple(sorted(modules)), tuple(sorted(links)))


def canonical_structure(morph: Morphology) -> tuple:
    """The least, over the lattice's 48 symmetries, of the robot's structure written without
    names or order: per module its site (relative to the lowest), its two hemispheres as an
    unordered pair of (outward direction, mesh scale) and whether it is disabled, and the
    connections as pairs of sites.

    A module's two hemispheres are a pair without order because turning a module end for end
    (axis +x for -x) changes nothing physical: the domes are alike and the joint angle is the
    south hemisphere's turn about +axis relative to the north, the same turn read from either
    end. The mesh scale keeps apart the one case where the ends differ: a module named
    "wheel..." (its north dome is the rubber one, model.py).
    """
    hemis = _hemispheres(morph)
    return min(_form(morph, g, hemis) for g in LATTICE_SYMMETRIES)


def structure_digest(morph: Morphology) -> str:
    """DIGEST_LENGTH hex digits of SHA-256 of `canonical_structure`: equal for a robot and its
    rotated, reflected, translated, renamed or reordered copies; names, description and
    self-collision (a modelling choice, not structure) do not enter it.
    """
    text = json.dumps(canonical_structure(morph), separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:DIGEST_LENGTH]
