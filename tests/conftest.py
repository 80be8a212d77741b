"""Test-session setup: one persistent compilation cache for the tests and their subprocesses,
and the suite's shared programs compiled into it once for all pytest-xdist workers.
"""

import os
import resource
import tempfile
import time

import pytest

os.environ.setdefault("MJX_ATRON_CACHE_DIR", tempfile.mkdtemp(prefix="mjx-atron-test-cache-"))

import jax  # noqa: E402
import numpy as np  # noqa: E402
from cli_helpers import append_time_line, once_per_cache  # noqa: E402

from mjx_atron.batch.configure import configure  # noqa: E402
from mjx_atron.batch.runner import BatchRunner  # noqa: E402
from mjx_atron.core.learner import stack_params, strategy_params, trial_key  # noqa: E402
from mjx_atron.core.trial import Trial, TrialConfig  # noqa: E402
from mjx_atron.sim.model import build_robot  # noqa: E402
from mjx_atron.sim.morphology import get_robot  # noqa: E402
from mjx_atron.study.landscape import Evaluator  # noqa: E402

configure(cpu_devices=False)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """With MJX_ATRON_TEST_TIMES=FILE, each test's worker, wall-clock span and CPU seconds (its
    fixtures' setup and its commands included) as one JSON line beside cli_helpers' lines for
    its commands (benchmarks/test_times.py reads both).
    """
    start, cpu = time.time(), _cpu_seconds()
    try:
        return (yield)
    finally:
        append_time_line({"test": item.nodeid, "worker": os.environ.get("PYTEST_XDIST_WORKER", "-"),
                          "start": round(start, 2), "end": round(time.time(), 2),
                          "cpu": round(_cpu_seconds() - cpu, 2)})  # fmt: skip


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its ended subprocesses (the commands a test ran)."""
    usage = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return sum(u.ru_utime + u.ru_stime for u in usage)


def compile_run_programs(physics: str) -> None:
    """The init and chunk programs of cli_helpers.RUN's settings (two-wheeler, 1 s periods,
    chunks of 3, 8 lanes) under `physics`, into the cache: what `run`, `sweep` and the
    in-process runners of those settings load.
    """
    morph = get_robot("two-wheeler")
    trial = Trial(build_robot(morph, physics), TrialConfig(period_s=1.0))
    params = stack_params([strategy_params("accelerated", 0.1, 0.2, morph.n_modules)] * 8)
    keys = jax.vmap(lambda i: trial_key(0, i))(np.arange(8))
    runner = BatchRunner(trial, 3, 8)
    runner.programs(runner.put(keys, 0), runner.put(params, 0))


@pytest.fixture(scope="session")
def run_program():
    """cli_helpers.RUN's programs (realistic physics) compiled in this session's cache."""
    with once_per_cache("run-realistic") as first:
        if first:
            compile_run_programs("realistic")


@pytest.fixture(scope="session")
def ussr2008_run_program():
    """RUN's settings under the 2008 simulator's physics (10 ms steps), compiled in the cache."""
    with once_per_cache("run-ussr2008") as first:
        if first:
            compile_run_programs("ussr2008")


@pytest.fixture(scope="session")
def landscape_program():
    """The two-wheeler's landscape program of tests/study (realistic physics, the default 7 s
    periods, 2 periods a run, batches of 8), compiled in the cache.
    """
    with once_per_cache("landscape-two-wheeler") as first:
        if first:
            codes = np.zeros((8, 3), np.int32)
            Evaluator(get_robot("two-wheeler"), "realistic", 2).velocities(
                codes, np.zeros(8, np.float32), batch=8
            )
