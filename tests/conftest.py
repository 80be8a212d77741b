"""Test-session setup: one persistent compilation cache for the tests and their subprocesses."""

import os
import tempfile
import time

import pytest

os.environ.setdefault("MJX_ATRON_CACHE_DIR", tempfile.mkdtemp(prefix="mjx-atron-test-cache-"))

from cli_helpers import append_time_line  # noqa: E402

from mjx_atron.batch.configure import configure  # noqa: E402

configure(cpu_devices=False)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """With MJX_ATRON_TEST_TIMES=FILE, each test's worker and wall-clock span (its fixtures'
    setup included) as one JSON line beside cli_helpers' lines for its commands
    (benchmarks/test_times.py reads both).
    """
    start = time.time()
    try:
        return (yield)
    finally:
        append_time_line({"test": item.nodeid, "worker": os.environ.get("PYTEST_XDIST_WORKER", "-"),
                          "start": round(start, 2), "end": round(time.time(), 2)})  # fmt: skip
