"""Running the mjx-atron command in a real subprocess, and checking its one-line errors."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cli(*args, cwd=None, **env_extra):
    """Run `python -m mjx_atron ARGS` from this checkout; returns the CompletedProcess."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore", **env_extra)
    return subprocess.run(
        [sys.executable, "-m", "mjx_atron", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=900,
    )


def assert_usage_error(result, *words):
    """Exit code 2, no traceback, one line on stderr holding every word."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    lines = [ln for ln in result.stderr.splitlines() if ln.strip() and "warp" not in ln]
    assert len(lines) == 1, result.stderr
    for w in words:
        assert w in lines[0], lines[0]
