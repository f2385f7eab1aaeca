"""``python -m sim.bench.ompl``: OMPL given the fastest honest validity checks, and its planners.

:mod:`sim.bench.ompl.checks` holds the checks OMPL's Python bindings allow (as ``OmplPlanner``
variants), :mod:`sim.bench.ompl.measure` times them and the planners beside Bezier, and
``__main__`` prints and writes the report.
"""

from sim.bench.ompl.checks import CHECKS, planner_with_check
from sim.bench.ompl.measure import PLANNER_ROWS, methods, queries, run

__all__ = ["CHECKS", "PLANNER_ROWS", "methods", "planner_with_check", "queries", "run"]
