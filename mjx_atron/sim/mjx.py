"""`from mjx_atron.sim.mjx import mjx`: MJX without its start-up chatter on stdout.

mujoco-mjx 3.17 prints "Failed to import warp" to stdout when the optional warp backend is
absent; that would land in our command's output, so the first import runs with stdout captured.
"""

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx

__all__ = ["mjx"]
