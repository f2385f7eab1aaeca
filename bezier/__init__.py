"""bezier: the paper's fast trajectory generation with Bezier curves (initial plans).

Fixed public names: ``BezierPlanner`` here, ``PARK``, ``GOAL``, ``SCENARIOS`` in ``bezier.paper``.
"""

from bezier.candidates import BezierPlan
from bezier.curve import BezierCurve
from bezier.planner import BezierPlanner

__all__ = ["BezierCurve", "BezierPlan", "BezierPlanner"]
