"""Test-session setup: one persistent compilation cache for the tests and their subprocesses."""

import os
import tempfile

os.environ.setdefault("MJX_ATRON_CACHE_DIR", tempfile.mkdtemp(prefix="mjx-atron-test-cache-"))

from mjx_atron.cli import enable_compilation_cache  # noqa: E402

enable_compilation_cache()
