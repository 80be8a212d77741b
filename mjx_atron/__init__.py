"""mjx_atron: ATRON modular robots that learn to move, thousands of trials at once in MuJoCo MJX."""

__version__ = "0.1.0"


def load_run(path, robot=None, physics=None):
    """Load a run folder (a Run) or a sweep folder (SweepResults, or one robot's Run with robot=).

    See results.py for the formats.
    """
    from mjx_atron.study.results import load_run as _load_run

    return _load_run(path, robot=robot, physics=physics)


__all__ = ["__version__", "load_run"]
