"""Which code ran: the package's version and a digest of its source (records, cache keys)."""

from __future__ import annotations

import hashlib
from pathlib import Path

__version__ = "0.1.0"  # the package's (pyproject.toml reads it from here)


def source_digest(package: Path | None = None) -> str:
    """SHA-256 (first 16 hex digits) of the package's source: every .py and .json file under it,
    by relative path and content. It names the code that ran where git cannot: a working tree
    with uncommitted changes, or a copy whose .git is at another commit (a device machine's).
    """
    root = Path(package or Path(__file__).resolve().parent.parent)
    h = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".json") and p.is_file()):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]
