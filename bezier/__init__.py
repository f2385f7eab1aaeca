"""bezier: the paper's fast trajectory generation with Bezier curves (initial plans).

Fixed public names: ``BezierPlanner`` here, ``PARK``, ``GOAL``, ``SCENARIOS`` in ``bezier.paper``.
"""

from bezier.curve import BezierCurve
from bezier.planner import BezierPlan, BezierPlanner

__all__ = ["BezierCurve", "BezierPlan", "BezierPlanner"]
