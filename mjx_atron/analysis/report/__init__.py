"""`mjx-atron report`: one self-contained report of a sweep folder, beside the paper's numbers.

``write_report(sweep_dir, out_dir=None)`` writes into ``out_dir`` (default ``sweep_dir/report``,
which must not exist yet):

    report.html   self-contained: figures embedded as base64 data URIs, no external assets
    report.md     the same text, linking the PNG figures beside it
    *.png         the figures
    summary.json  landscapes, one entry per cell and per trial, Table 1, the paper comparison
    summary.csv   one row per cell

The report is the list ``SECTIONS`` (``sections/``), each a function of a ``ReportContext``
returning its ``Section``. The ground truth of every (robot, physics) group is its controller
landscape, read from or computed into ``sweep_dir/landscapes/`` by
``mjx_atron.study.ground_truth``; its optimal set defines convergence (``groups``). Paper figures
come from ``paper_numbers.json`` beside this file, each with its source (``comparison``).

    document.py    the document's blocks, rendered as Markdown and HTML; the statuses
    numbers.py     how the tables write numbers; means and confidence intervals
    groups.py      the sweep's groups: ground truth, trials analysed, cells, landscape check
    figures.py     the PNG figures (heatmaps.py: section 8's ALPHA x EPSILON maps)
    settings_region.py  the settings that serve every robot: section 8's written answers
    fault_recovery.py   faults against their paired fault-free trials: section 11's numbers
    reward_levels.py    reward delay / noise levels, the noise the best gaits blur at: section 12
    comparison.py  the rows comparing the sweep with the paper
    context.py     what every section is given
    sections/      one file per section, and SECTIONS
    writer.py      write_report
"""

from mjx_atron.analysis.report.comparison import load_paper_numbers
from mjx_atron.analysis.report.sections import SECTION_TITLES, SECTIONS
from mjx_atron.analysis.report.writer import write_report
from mjx_atron.study.ground_truth import ReportError

__all__ = ["SECTIONS", "SECTION_TITLES", "ReportError", "load_paper_numbers", "write_report"]
