"""A sweep grid's `morphologies`: globs of morphology files, each a robot named by its file stem."""

from __future__ import annotations

import dataclasses
import glob
from collections import Counter
from pathlib import Path

from mjx_atron.sim.morphology import Morphology, MorphologyError, load_morphology

_MAGIC = "*?["  # a pattern with one of these is a glob, else a file


def morphology_patterns(value: object) -> list[str]:
    """The patterns of a grid's `morphologies`: one string, or a non-empty list of strings."""
    patterns = [value] if isinstance(value, str) else value
    if (
        not isinstance(patterns, list)
        or not patterns
        or not all(isinstance(p, str) and p.strip() for p in patterns)
    ):
        raise MorphologyError(f"morphologies must be a glob (\"DIR/*.json\") or a list of globs "
                              f"and files, not {value!r}")  # fmt: skip
    return patterns


def morphology_files(base: Path, value: object) -> list[Path]:
    """The files a grid's `morphologies` names, relative to `base` (the sweep file's folder):
    each glob's matches in name order, then the next pattern's; a file matched twice counts
    once. A glob matching nothing, or a named file that is missing, is an error.
    """
    out, seen = [], set()
    for pattern in morphology_patterns(value):
        path = base / pattern  # (an absolute pattern stays itself)
        if any(c in pattern for c in _MAGIC):
            matched = sorted(Path(p) for p in glob.glob(str(path)) if Path(p).is_file())
            if not matched:
                raise MorphologyError(f"morphologies {pattern!r} matches no file (in {base})")
        elif not path.is_file():
            raise MorphologyError(f"morphologies: no such file {path}")
        else:
            matched = [path]
        for f in matched:
            key = f.resolve()
            if key not in seen:
                seen.add(key)
                out.append(f)
    return out


def load_morphology_files(base: Path, value: object) -> list[Morphology]:
    """The robots of a grid's `morphologies`, each validated and named by its file's stem (its
    other fields, self_collision included, as the file has them). Raises MorphologyError, one
    line naming the file.
    """
    out = []
    for f in morphology_files(base, value):
        morph = load_morphology(f)
        if morph.name != f.stem:
            try:
                morph = dataclasses.replace(morph, name=f.stem)
            except MorphologyError as e:
                raise MorphologyError(f"{f}: its file stem is no robot name: {e}") from None
        out.append(morph)
    return out


def robots_summary(morphs) -> str:
    """One line on a sweep's robots: how many, how many of each module count, self-collision."""
    sizes = Counter(m.n_modules for m in morphs)
    histogram = ", ".join(f"{n} modules x{sizes[n]}" for n in sorted(sizes))
    colliding = sum(m.self_collision for m in morphs)
    return (f"{len(morphs)} robots: {histogram}; self-collision on in {colliding} of "
            f"{len(morphs)}")  # fmt: skip
