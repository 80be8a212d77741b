"""`from mjx_atron.sim.mjx import mjx`: MJX without its start-up chatter on stdout.

mujoco-mjx 3.17 prints "Failed to import warp" to stdout when the optional warp backend is
absent; that would land in our command's output, so the first import runs with stdout captured.
It also puts in MJX's constraint solver with fixed-trip loops (`mjx_atron.batch.solver_loop`), and
with MJX_ATRON_SMALL_CHOLESKY=1 the experimental one-kernel Cholesky (`small_cholesky`).
"""

import contextlib
import io
import os

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx

from mjx_atron.batch import solver_loop  # noqa: E402

solver_loop.install()
if os.environ.get("MJX_ATRON_SMALL_CHOLESKY") == "1":
    from mjx_atron.batch import small_cholesky

    small_cholesky.install(small=True)

__all__ = ["mjx"]
