"""A stop request (SIGTERM, as batch schedulers send before a job's time ends) that long runs
honour between chunks: the chunk in flight is finished and written, then the run stops, ready
for --resume.
"""

import signal
import threading

REQUESTED = threading.Event()
EXIT_CODE = 128 + signal.SIGTERM


class StopRequested(Exception):
    """Raised between chunks after a stop request; everything up to the last chunk is written."""


def request(signum=None, frame=None) -> None:
    REQUESTED.set()


def install() -> None:
    """Turn SIGTERM into a stop request (main thread only, as signal.signal requires)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, request)


def check(periods_done: int) -> None:
    """Raise StopRequested if a stop was requested (call after a chunk is written)."""
    if REQUESTED.is_set():
        raise StopRequested(f"stopped on request (SIGTERM) after {periods_done} periods")
