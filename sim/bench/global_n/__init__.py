"""The GlobalPlanner for n links against OMPL RRT-Connect: :mod:`sim.bench.global_n.measure`."""

from sim.bench.global_n.measure import DEFAULT_ARMS, PLANNERS, arm_named, queries, run

__all__ = ["DEFAULT_ARMS", "PLANNERS", "arm_named", "queries", "run"]
