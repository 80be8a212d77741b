"""mjx_atron: ATRON modular robots that learn to move, thousands of trials at once in MuJoCo MJX."""

__version__ = "0.1.0"


def load_run(path, robot=None):
    """Load a run folder written by `mjx-atron run` (see results.py for the format)."""
    from mjx_atron.results import load_run as _load_run

    return _load_run(path, robot=robot)


__all__ = ["__version__", "load_run"]
