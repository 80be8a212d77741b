"""`mjx-atron runs DIR`: the run and sweep folders under a folder, with status, progress,
size, when they were last written and command, read from their run.json / sweep.json alone (no
arrays loaded).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from mjx_atron.study.results import trial_periods_written

MAX_DEPTH = 4  # folders below DIR searched for runs and sweeps


@dataclass
class Entry:
    path: Path
    kind: str  # "run" or "sweep"
    status: str
    done: int  # trial-periods written
    total: int
    command: str
    size_bytes: int
    written: float  # the newest file's modification time (a "running" folder long unwritten
    # was stopped: a SIGTERM or a lost machine leaves its status as it was)

    @property
    def progress(self) -> str:
        return f"{100 * self.done / self.total:.0f}%" if self.total else "-"


def folder_stats(path: Path) -> tuple[int, float]:
    """(bytes in the folder's files, the newest file's modification time)."""
    stats = [f.stat() for f in path.rglob("*") if f.is_file()]
    return sum(s.st_size for s in stats), max((s.st_mtime for s in stats), default=0.0)


def _run_entry(path: Path) -> Entry:
    meta = json.loads((path / "run.json").read_text())
    cfg = meta.get("config", {})
    total = int(cfg.get("n_trials", 0)) * int(cfg.get("n_periods", 0))
    return Entry(path, "run", meta.get("status", "?"), trial_periods_written(path) or 0, total,
                 cfg.get("command", ""), *folder_stats(path))  # fmt: skip


def _sweep_entry(path: Path) -> Entry:
    meta = json.loads((path / "sweep.json").read_text())
    n_periods = int(meta.get("n_periods", 0))
    done = total = 0
    for g, info in meta.get("groups", {}).items():
        folder = path / info.get("folder", f"groups/{g}")
        if (folder / "run.json").is_file():
            cfg = json.loads((folder / "run.json").read_text()).get("config", {})
            total += int(cfg.get("n_trials", 0)) * n_periods
            done += trial_periods_written(folder) or 0
    total = max(total, int(meta.get("n_trials", 0)) * n_periods)
    return Entry(path, "sweep", meta.get("status", "?"), done, total, meta.get("command", ""),
                 *folder_stats(path))  # fmt: skip


def find_runs(root: Path) -> list[Entry]:
    """Every run and sweep folder under root (a sweep's group folders are its own, not listed)."""
    root = Path(root)
    out: list[Entry] = []

    def visit(folder: Path, depth: int) -> None:
        try:
            if (folder / "sweep.json").is_file():
                out.append(_sweep_entry(folder))
                return
            if (folder / "run.json").is_file():
                out.append(_run_entry(folder))
                return
        except (OSError, ValueError):  # a folder mid-write or not ours: not listed
            return
        if depth < MAX_DEPTH:
            for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
                visit(sub, depth + 1)

    visit(root, 0)
    return out


def describe(entries: list[Entry], root: Path, now: float | None = None) -> list[str]:
    """The table `mjx-atron runs` prints (ages of the last write counted back from `now`)."""
    if not entries:
        return [f"no run or sweep folder under {root}"]
    now = time.time() if now is None else now
    rows = [("folder", "kind", "status", "progress", "size", "last written", "command")]
    for e in entries:
        rel = e.path.relative_to(root) if e.path != root else Path(".")
        rows.append((str(rel), e.kind, e.status, e.progress, _size(e.size_bytes),
                     _age(now - e.written), e.command))  # fmt: skip
    n = len(rows[0]) - 1  # (the command last, unpadded)
    widths = [max(len(r[i]) for r in rows) for i in range(n)]
    return ["  ".join(c.ljust(w) for c, w in zip(r[:n], widths, strict=True)) + "  " + r[n]
            for r in rows]  # fmt: skip


def _age(seconds: float) -> str:
    s = max(seconds, 0.0)
    for unit, size in (("d", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s / size:.0f} {unit} ago"
    return f"{s:.0f} s ago"


def _size(n: int) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} B"
