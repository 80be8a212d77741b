"""mjx_atron: ATRON modular robots that learn to move, thousands of trials at once in MuJoCo MJX.

The package's face: `load_run` reads a run or sweep folder (study/results.py has the formats);
the layers are sim, core, batch, study, analysis and viz, with the command line on top.
"""

from mjx_atron.batch.provenance import __version__
from mjx_atron.study.results import load_run

__all__ = ["__version__", "load_run"]
