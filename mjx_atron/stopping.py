"""A stop request (SIGTERM, as batch schedulers send before a job's time ends) that a run's
chunk loop honours: the chunk in flight (or the compile before it) is finished and written,
then the run stops, ready for --resume. Outside the loop (a report, a landscape, a sweep between
groups) SIGTERM keeps its default: the process ends.
"""

import contextlib
import signal
import threading

REQUESTED = threading.Event()
EXIT_CODE = 128 + signal.SIGTERM


class StopRequested(Exception):
    """Raised between chunks after a stop request; everything up to the last chunk is written."""


def request(signum=None, frame=None) -> None:
    REQUESTED.set()


@contextlib.contextmanager
def deferred():
    """Inside, SIGTERM only requests a stop (see `check`); the main thread alone can catch it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    REQUESTED.clear()
    old = signal.signal(signal.SIGTERM, request)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def check(periods_done: int) -> None:
    """Raise StopRequested if a stop was requested (call after a chunk is written)."""
    if REQUESTED.is_set():
        raise StopRequested(f"stopped on request (SIGTERM) after {periods_done} periods")
