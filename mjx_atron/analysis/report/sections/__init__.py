"""The report's sections, in order: each a function of the ReportContext that returns a Section.

Every section writes its own heading (its module's TITLE), text, tables and figures; a section
whose numbers go into summary.json too returns them in ``Section.summary``.
"""

from __future__ import annotations

from collections.abc import Callable

from mjx_atron.analysis.report.context import ReportContext
from mjx_atron.analysis.report.document import Section
from mjx_atron.analysis.report.sections import (
    alpha_epsilon,
    faults,
    landscapes,
    maps,
    mean_velocity,
    paper,
    physics,
    random_robots,
    reconfiguration,
    reward_path,
    scaling,
    setup,
    traces,
    transitions,
    velocity,
)

SECTIONS: tuple[Callable[[ReportContext], Section], ...] = (
    setup.setup_section,
    landscapes.landscapes_section,
    maps.maps_section,
    traces.traces_section,
    mean_velocity.mean_velocity_section,
    velocity.velocity_section,
    transitions.transitions_section,
    alpha_epsilon.alpha_epsilon_section,
    paper.paper_section,
    physics.physics_section,
    faults.faults_section,  # (only in sweeps with faults: not in SECTION_TITLES)
    reward_path.reward_path_section,  # (only with reward delay or noise: not in SECTION_TITLES)
    reconfiguration.reconfiguration_section,  # (only with carried cells: not in SECTION_TITLES)
    scaling.scaling_section,  # (only with 3+ millipede sizes: not in SECTION_TITLES)
    random_robots.random_robots_section,  # (only with 10+ robots: not in SECTION_TITLES)
)
SECTION_TITLES = tuple(
    m.TITLE
    for m in (setup, landscapes, maps, traces, mean_velocity, velocity, transitions,
              alpha_epsilon, paper, physics)
)  # fmt: skip  # the sections every report has

__all__ = ["SECTIONS", "SECTION_TITLES"]
