"""The tick benchmark (``python -m sim.bench.tick``): what a control tick of the strip costs.

- :mod:`~sim.bench.tick.scenes`: seeded circles drifting near the paper arm's path, and the
  straight-line strips and planners of the benchmark;
- :mod:`~sim.bench.tick.measure`: the timed grid (:func:`run`, :func:`run_cell`,
  :func:`profile_cell`);
- :mod:`~sim.bench.tick.analysis`: scaling slopes, pooled planners, targets;
- :mod:`~sim.bench.tick.text`: the report's tables and text.
"""

from sim.bench.tick.analysis import analyse, loglog_slope, pooled_planners, slopes, targets
from sim.bench.tick.measure import LABELS, PLANNERS, profile_cell, run, run_cell, summary
from sim.bench.tick.scenes import (
    DriftingCircles,
    FixedPlanner,
    ResampledPlanner,
    drifting_circles,
    path_configs,
    resample_to,
    straight_strip,
)
from sim.bench.tick.text import planner_table, report_text, table

__all__ = [
    "LABELS",
    "PLANNERS",
    "DriftingCircles",
    "FixedPlanner",
    "ResampledPlanner",
    "analyse",
    "drifting_circles",
    "loglog_slope",
    "path_configs",
    "planner_table",
    "pooled_planners",
    "profile_cell",
    "report_text",
    "resample_to",
    "run",
    "run_cell",
    "slopes",
    "straight_strip",
    "summary",
    "table",
    "targets",
]
