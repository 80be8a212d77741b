"""The check of the tests that compare two runs: the same numbers, bit for bit."""

from pathlib import Path

import numpy as np

from mjx_atron.study.results import ARRAYS, load_run


def assert_same_runs(a, b, trials: bool = False) -> None:
    """a, b: run folders or loaded runs. Every result array is equal bit for bit (and, with
    trials, so is the list of trials and their cells).
    """
    a, b = (load_run(x) if isinstance(x, str | Path) else x for x in (a, b))
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if trials:
        assert a.trials == b.trials
