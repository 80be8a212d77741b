"""Numbers for the report's tables: how they are written, their means and confidence intervals."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

from mjx_atron.analysis import stats as an


def fmt_num(x, digits: int = 4, thousands: bool = False) -> str:
    """A number for a table: '-' for missing."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:,.{digits}f}" if thousands else f"{x:.{digits}f}"


def fmt_ci(x, lo_hi, digits: int = 4) -> str:
    """A value with its interval, 'x (lo - hi)'; '-' for a missing value."""
    lo, hi = lo_hi
    if x is None or not math.isfinite(x):
        return "-"
    return f"{fmt_num(x, digits)} ({fmt_num(lo, digits)} - {fmt_num(hi, digits)})"


def fmt_p(p) -> str:
    """A P value: 2 significant digits, scientific below 1e-4; '-' for missing."""
    if p is None or not math.isfinite(p):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def fmt_pct(x) -> str:
    """A share as a whole percentage; '-' for missing."""
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.0f}%"


def mean_sd(x) -> tuple[float, float]:
    """Mean and sample sd (NaN where there are too few values)."""
    x = np.asarray(x, float)
    m = float(x.mean()) if x.size else float("nan")
    s = float(x.std(ddof=1)) if x.size > 1 else float("nan")
    return m, s


def mean_ci(x) -> tuple[float, float]:
    """Percentile bootstrap 95% CI of the mean; degenerate data give (x, x), n < 2 NaN."""
    return _bootstrap_ci(x, np.mean)


def median_ci(x) -> tuple[float, float]:
    """Percentile bootstrap 95% CI of the median; degenerate data give (x, x), n < 2 NaN."""
    return _bootstrap_ci(x, np.median)


def _bootstrap_ci(x, stat) -> tuple[float, float]:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return float("nan"), float("nan")
    if np.ptp(x) == 0:
        return float(x[0]), float(x[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return an.bootstrap_ci(x, stat=stat, n=5000)


def wilson_ci(k: int, n: int) -> tuple[float, float]:
    """Wilson 95% interval of the proportion k / n (NaN for n = 0)."""
    if n <= 0:
        return float("nan"), float("nan")
    ci = stats.binomtest(int(k), int(n)).proportion_ci(method="wilson")
    return float(ci.low), float(ci.high)
