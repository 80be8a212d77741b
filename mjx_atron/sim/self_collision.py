"""Which hemispheres of a robot can touch one another as its joints turn: a conservative bound.

Two hemispheres can only touch if they lie in different rigid bodies and are not the two halves
of one module (those turn against each other on the module's joint, face to face). For the rest
the question is geometric. The joints turn without limit, so hemisphere h, seen from the body of
hemisphere g, can be anywhere in a set built one joint at a time along the tree path between the
two bodies. A turn about a joint keeps each point's axial coordinate t and its distance r from
the axis, so what a set sweeps about a joint is described exactly by its image in the (t, r)
half-plane (its meridian image): the swept set is that image turned about the axis. Each step of
the path takes the image about one joint, turns it, and takes the image of the result about the
next joint, all in the plane:

- a hemisphere starts as its section about its own module's axis (its dome is, up to its
  polygon, a solid of revolution about that axis), covered by discs on a fine grid,
- a set of discs is turned to angles close enough that every point of the full turn lies
  within the chord 2 r sin(pi / 2K) of a sampled one, and each disc grows by that chord,
- the turned points' images about the next joint are merged onto a grid, each disc growing
  by the cell's half diagonal,

so every place the hemisphere can be is inside the discs (the meridian map is 1-Lipschitz).
About each joint of the path the places h can be (seen from the body on h's side) must meet the
places g can be (seen from the body on g's side): each is a necessary condition, and a pair is
kept only if it passes those about the TESTS joints nearest the middle of the path (the two
sides' sets are smallest there; further out the tests cost more and turn away almost none). The
result is a superset of the pairs that can touch: a pair left out cannot touch; a pair kept may,
or may only come within the margins (a few millimetres across a joint or two, more where long
chains sweep large sets). Congruent turns (the same discs, the same relative placement of the
two joints) are computed once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from mjx_atron.sim.morphology import Morphology

__all__ = ["FINE_CELL", "contact_pairs"]

FINE_CELL = 0.0015  # m, the finest grid of a meridian image
MAX_CELLS = 120  # a meridian image is merged onto at most this many cells a side
MAX_TURNS = 360  # angles a set is turned to, at most (its discs grow instead)
ROUNDING = 1e-6  # m, more than float32 rounding of a point within metres of a joint
BANDS = 4  # a set is turned in bands of distance from the axis, each to its own angles
# joints of a path tested, those nearest its middle: further out each side's set has grown
# by the joints before it and a test there costs more for less (in 12 random robots of 9-12
# modules, every pair turned away was turned away by one of the two nearest the middle)
TESTS = 2


class _Image:
    """Discs in a meridian plane (t, r), all of one radius; `serial` names it in caches."""

    count = 0

    def __init__(self, centres: np.ndarray, radius: float, cell: float):
        self.centres, self.radius, self.cell = centres, radius, cell
        self._tree = None
        _Image.count += 1
        self.serial = _Image.count

    @property
    def tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.centres)
        return self._tree


def _merged(t: np.ndarray, r: np.ndarray, radius: float, cell: float = 0.0) -> _Image:
    """Discs of `radius` at points (t, r), merged onto a grid (of `cell`, or as fine as keeps
    it within MAX_CELLS a side): the occupied cells' centres, with the radius grown by a cell's
    half diagonal.
    """
    t0, t1, r0, r1 = float(t.min()), float(t.max()), float(r.min()), float(r.max())
    cell = cell or max(FINE_CELL, max(t1 - t0, r1 - r0) / MAX_CELLS)
    i = ((t - t0) / cell).astype(np.int64)
    j = ((r - r0) / cell).astype(np.int64)
    width = int(j.max()) + 1
    occupied = np.zeros((int(i.max()) + 1) * width, dtype=bool)
    occupied[i * width + j] = True
    used = np.flatnonzero(occupied)
    centres = np.stack([t0 + (used // width + 0.5) * cell, r0 + (used % width + 0.5) * cell], 1)
    # a point lies in its cell, up to the rounding of float32 points (ROUNDING)
    return _Image(centres, radius + cell * math.sqrt(0.5) + ROUNDING, cell)


def _section(profile: np.ndarray) -> _Image:
    """Discs on the fine grid covering the convex hull of profile points (t, r) and their feet
    (t, 0) on the axis: a hemisphere's section about its module's axis.
    """
    points = np.concatenate([profile, np.stack([profile[:, 0], 0 * profile[:, 0]], 1)])
    hull = ConvexHull(points)
    half = FINE_CELL * math.sqrt(0.5)
    lo, hi = points.min(0) - FINE_CELL, points.max(0) + FINE_CELL
    axes = [np.arange(a, b + FINE_CELL, FINE_CELL) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
    outside = grid @ hull.equations[:, :2].T + hull.equations[:, 2]
    return _Image(grid[outside.max(1) <= half], half, FINE_CELL)


def _turned(image: _Image, joint, onto, cache: dict) -> _Image:
    """The discs of `image` (about `joint`) turned a full turn about it, seen about `onto`.

    The result depends on the two joints only through the Gram matrix of their axes and the
    offset between their pivots (any isometry, a mirror included, carries one such pair onto
    another and the swept set with it), so congruent turns are computed once.
    """
    (p, a), (q, b) = joint, onto
    d = q - p
    key = (image.serial, *np.round([a @ b, d @ a, d @ b, d @ d], 9).tolist())
    if key not in cache:
        cache[key] = _turn(image, joint, onto)
    return cache[key]


def _turn(image: _Image, joint, onto) -> _Image:
    (p, a), (q, b) = joint, onto
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    e1 = np.cross(b, u if abs(u @ b) < 0.9 else v)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(b, e1)  # (b, e1, e2): onto's axis and two directions across it
    # bounds of the turned set's image give the grid it will be merged onto; turning the discs
    # finer than half that grid only costs time, so they are merged to it first
    t, r = image.centres[:, 0], image.centres[:, 1]
    w = (p - q)[None] + t[:, None] * a[None]  # (n, 3): each disc's foot on the axis, from q
    wb = w @ b
    tilt = math.hypot(float(u @ b), float(v @ b))
    off = np.sqrt(np.maximum((w * w).sum(1) - wb * wb, 0.0))  # the feet's distance from onto
    extent = max(float((wb + tilt * r).max() - (wb - tilt * r).min()),
                 float((off + r).max()) - max(0.0, float((off - r).min())))  # fmt: skip
    coarse = max(FINE_CELL, extent / MAX_CELLS) / 2
    if coarse > image.cell:
        image = _merged(t, r, image.radius, coarse)
        t, r = image.centres[:, 0], image.centres[:, 1]
        w = (p - q)[None] + t[:, None] * a[None]
    r_max = float(r.max())
    turns = int(min(MAX_TURNS, max(8, math.ceil(math.pi * r_max / image.cell))))
    chord = 2 * r_max * math.sin(math.pi / (2 * turns))
    # discs nearer the axis are turned to fewer angles, as many as keep their chord within it
    band = np.minimum((BANDS * r / max(r_max, 1e-12)).astype(np.int64), BANDS - 1)
    along, across = [], []
    for k in range(BANDS):
        inside = band == k
        if not inside.any():
            continue
        rb = r[inside]
        edge = float(rb.max())
        n = max(4, min(turns, math.ceil(math.pi / (2 * math.asin(min(1.0, chord / (2 * edge))))
                                        if edge > 0 else 4)))  # fmt: skip
        angle = 2 * math.pi * np.arange(n) / n
        ring = np.stack([np.cos(angle), np.sin(angle)])  # (2, K)
        # the turned point's coordinates along onto's axis and across it (no cancellation):
        # w + r (cos u + sin v), in float32 (the grid is millimetres, the error microns)
        wb = w[inside]
        coords = []
        for e in (b, e1, e2):
            coords.append(((wb @ e)[:, None] + rb[:, None] * ([u @ e, v @ e] @ ring)[None])
                          .astype(np.float32))  # fmt: skip
        along.append(coords[0].ravel())
        across.append(np.hypot(coords[1], coords[2]).ravel())
    return _merged(np.concatenate(along), np.concatenate(across), image.radius + chord)


def _meets(a: _Image, b: _Image) -> bool:
    """Whether two sets of discs in one meridian plane overlap."""
    small, large = (a, b) if len(a.centres) < len(b.centres) else (b, a)
    dist, _ = large.tree.query(small.centres, k=1, distance_upper_bound=a.radius + b.radius)
    return bool(np.isfinite(dist).any())


class _Reach:
    """The places each hemisphere can be, as meridian images, computed as they are asked for."""

    def __init__(self, morph: Morphology, profiles: Sequence[np.ndarray]):
        tree = morph.kinematic_tree()
        self.parent = tree.parent
        self.body = [int(b) for b in tree.body_of_hemisphere]
        self.joint = {}  # (body, adjacent body) -> the module whose joint links them
        for b in range(1, tree.n_bodies):
            k = int(tree.joint_module[b])
            self.joint[b, int(tree.parent[b])] = self.joint[int(tree.parent[b]), b] = k
        self.axes = [(m.position, m.axis_vector) for m in morph.modules]
        sections: dict[bytes, _Image] = {}
        self.section = []
        for profile in profiles:
            profile = np.asarray(profile, float)
            if profile.tobytes() not in sections:
                sections[profile.tobytes()] = _section(profile)
            self.section.append(sections[profile.tobytes()])
        self.turns: dict = {}
        self.memo: dict = {}

    def path(self, a: int, b: int) -> list[int]:
        """Bodies from a to b along the tree."""
        up_a, up_b = [a], [b]
        while up_a[-1] > 0:
            up_a.append(int(self.parent[up_a[-1]]))
        while up_b[-1] > 0:
            up_b.append(int(self.parent[up_b[-1]]))
        common = next(x for x in up_a if x in up_b)
        return up_a[: up_a.index(common) + 1] + up_b[: up_b.index(common)][::-1]

    def image(self, h: int, body: int, k: int) -> _Image:
        """Discs about joint k holding every place hemisphere h can be at, seen from `body`
        (one of the two bodies that k links).
        """
        key = (h, body, k)
        if key not in self.memo:
            home, own = self.body[h], h // 2
            if body == home:
                found = self.section[h]  # h is (inside) a solid of revolution about its own axis
                if k != own:
                    found = _turned(found, self.axes[own], self.axes[k], self.turns)
            else:
                before = self.path(body, home)[1]  # the next body toward h
                k_before = self.joint[body, before]
                found = self.image(h, before, k_before)  # seen from `body`: turned about k_before
                if k != k_before:
                    found = _turned(found, self.axes[k_before], self.axes[k], self.turns)
            self.memo[key] = found
        return self.memo[key]

    def may_touch(self, g: int, h: int) -> bool:
        """Whether hemispheres g and h (of different bodies and modules) may touch: about each
        joint of the tree path between their bodies, the places h can be, seen from the body on
        h's side, must meet the places g can be, seen from the body on g's side (each is
        necessary; the TESTS joints nearest the middle, the sharpest tests, are made).
        """
        path = self.path(self.body[g], self.body[h])
        links = list(zip(path[:-1], path[1:], strict=True))  # (g's side, h's side)
        middle = (len(links) - 1) / 2
        nearest = sorted(links, key=lambda link: abs(links.index(link) - middle))
        for side_g, side_h in nearest[:TESTS]:
            k = self.joint[side_g, side_h]
            if not _meets(self.image(h, side_h, k), self.image(g, side_g, k)):
                return False
        return True


def contact_pairs(morph: Morphology, profiles: Sequence[np.ndarray]) -> list[tuple[int, int]]:
    """Hemisphere pairs (h1 < h2, h = 2 i + side) that may touch as the joints turn.

    profiles[h]: points (t, r) in metres, t along module i's axis vector from its centre and r
    from that axis, whose convex hull with their feet (t, 0) holds the section of hemisphere h
    (a convex body) through its module's axis, at any angle about it.
    """
    reach = _Reach(morph, profiles)
    body = reach.body
    return [
        (g, h)
        for g in range(len(profiles))
        for h in range(g + 1, len(profiles))
        if body[g] != body[h] and g // 2 != h // 2 and reach.may_touch(g, h)
    ]
