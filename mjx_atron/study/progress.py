"""What a user sees while a group runs: a progress bar, and the velocity summary at the end."""

from __future__ import annotations

import contextlib
import sys
import threading
import time
import warnings

import numpy as np

SUMMARY_MINUTES = 10.0  # a run's "last minutes" where it does not reach the paper's window
PAPER_WINDOW_MIN = (50.0, 60.0)  # the paper's Fig. 4 window (paper_numbers.json: fig4_window_min)


def summary_window(n_periods: int, period_s: float) -> tuple[float, float]:
    """The minutes (lo, hi] whose periods' mean velocity sums a run up, in the CLI's summary and
    in the report alike: the paper's Fig. 4 window, minutes 50-60, where the run reaches it;
    else its last 10 minutes, or the second half of a run shorter than 20 minutes (whole periods).
    """
    end = n_periods * period_s / 60.0
    lo, hi = PAPER_WINDOW_MIN
    if end >= hi - period_s / 60.0:
        return lo, hi
    window = SUMMARY_MINUTES if end >= 2 * SUMMARY_MINUTES else end / 2
    k = max(1, int(round(window * 60.0 / period_s)))
    return max(0, n_periods - k) * period_s / 60.0, end


def window_periods(n_periods: int, period_s: float) -> np.ndarray:
    """Which periods the summary window holds: those ending in its (lo, hi] minutes."""
    lo, hi = summary_window(n_periods, period_s)
    end_s = (np.arange(n_periods) + 1.0) * period_s
    return (end_s > lo * 60.0 + 1e-9) & (end_s <= hi * 60.0 + 1e-9)


def summary_velocity(reward: np.ndarray, period_s: float) -> tuple[np.ndarray, float]:
    """(mean velocity of every trial over the summary window, the window's length in minutes);
    NaN for a trial that diverged before the window.
    """
    lo, hi = summary_window(reward.shape[1], period_s)
    inside = window_periods(reward.shape[1], period_s)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: diverged trials
        return np.nanmean(reward[:, inside], axis=1) / period_s, hi - lo


def window_text(n_periods: int, period_s: float) -> str:
    """The summary window as the user reads it, e.g. "minutes 50-60" or "minutes 2.0-4.0"."""
    a, b = summary_window(n_periods, period_s)
    whole = all(abs(x - round(x)) < 1e-9 for x in (a, b))
    return f"minutes {a:.0f}-{b:.0f}" if whole else f"minutes {a:.1f}-{b:.1f}"


class Bar:
    """A one-line progress bar on stderr (tqdm when it is there)."""

    def __init__(self, total: int, enabled: bool, desc: str, unit: str = "period"):
        self.enabled = enabled
        self.bar = None
        self.unit = unit
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)
            except ImportError:
                pass
        self.total, self.done, self.desc = total, 0, desc

    def update(self, n: int, info: str) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            self.bar.set_postfix_str(info)
        elif self.enabled:
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s, {info}", file=sys.stderr)

    def note(self, message: str) -> None:
        """A line above the bar."""
        if self.bar is not None:
            self.bar.write(message, file=sys.stderr)
        elif self.enabled:
            print(message, file=sys.stderr)

    @contextlib.contextmanager
    def ticking(self, what: str, every_s: float = 2.0):
        """While the block runs, the bar says `what` and the seconds it has taken so far (a long
        compile is not a frozen bar); then the same once more with the total.
        """
        if self.bar is None:
            yield
            return
        start, done = time.perf_counter(), threading.Event()

        def tick():
            while not done.wait(every_s):
                self.bar.set_postfix_str(f"{what} {time.perf_counter() - start:.0f} s")

        self.bar.set_postfix_str(f"{what} ...")
        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()
            self.bar.set_postfix_str(f"{what}: done in {time.perf_counter() - start:.1f} s")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def describe_velocity(v: np.ndarray) -> str:
    v = v[np.isfinite(v)]  # diverged trials have no velocity
    if len(v) == 0:
        return "no finite velocity (every trial diverged)"
    sd = v.std(ddof=1) if len(v) > 1 else 0.0
    return f"{v.mean():.4f} m/s (sd {sd:.4f}, min {v.min():.4f}, max {v.max():.4f})"
