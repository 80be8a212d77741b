"""A stop request (SIGTERM, as batch schedulers send before a job's time ends) that a run's
chunk loop and a sweep's group loop honour: the chunk in flight (or the compile before it) is
finished and written, then the run stops, ready for --resume; one that comes during a run's
last chunk lets the run join its chunks into its complete folder first. Outside them (a report,
a landscape) SIGTERM keeps its default: the process ends.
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
    """Inside, SIGTERM only requests a stop (see `check`); the main thread alone can catch it.
    Nested (a sweep's groups), the outermost one holds the request: an inner one keeps it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if signal.getsignal(signal.SIGTERM) is request:
        yield
        return
    REQUESTED.clear()
    old = signal.signal(signal.SIGTERM, request)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def check(done: str) -> None:
    """Raise StopRequested if a stop was requested; `done`: what is written (after a chunk, a
    sweep's group, a cluster's part).
    """
    if REQUESTED.is_set():
        raise StopRequested(f"stopped on request (SIGTERM) after {done}")
