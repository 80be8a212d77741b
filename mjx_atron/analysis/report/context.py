"""What every section of the report is given: the sweep, its analysed groups, the paper."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mjx_atron.analysis.report.groups import Group
from mjx_atron.study.results import SweepResults


@dataclass
class ReportContext:
    sweep: SweepResults
    groups: list[Group]  # the recorded groups, analysed, in the paper's robot order
    cells: list[dict]  # the sweep's cells, as planned (cells.csv)
    cell_rows: list[dict]  # their summaries (summary.csv)
    minutes: float  # the sweep's trial length
    paper: dict  # the paper's numbers (comparison.load_paper_numbers)
    missing: list[str]  # groups left out or unfinished, a line each
    out_dir: Path  # the report folder, where the figures go
    gallery: bool = False  # render the GIFs a section's gallery names (section 15's robots)

    @property
    def manifest(self) -> dict:
        """The sweep's sweep.json."""
        return self.sweep.manifest
