"""``python -m sim.bench.bezier_n``: the n-link Bezier planner beside OMPL RRT-Connect.

:mod:`sim.bench.bezier_n.measure` makes the queries and times both planners on them;
``__main__`` prints and writes the report.
"""

from sim.bench.bezier_n.measure import ARMS, arm_for, queries, run

__all__ = ["ARMS", "arm_for", "queries", "run"]
