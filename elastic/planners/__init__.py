"""Planners: the :class:`Planner` protocol, :class:`Trajectory`, :class:`GlobalPlanner` (one
complete grid search for 1-3 joints, :func:`grid_search`, RRT-Connect beyond), the OMPL adapter,
and the certificates every plan passes (:func:`certify_path`, :func:`certify_motion`:
collision-free between rows, not only at them; :class:`SegmentChecker`, the planners' batched
segment certificate).
"""

from elastic.planners.certify import Certificate, bubble_bound, certify_motion, certify_path
from elastic.planners.cspace_grid import CSpace, cspace_grid
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.grid_search import grid_search
from elastic.planners.ompl_planner import OmplPlanner, OmplUnavailableError
from elastic.planners.protocol import Planner
from elastic.planners.rrt import RRTConnect
from elastic.planners.segments import SegmentChecker
from elastic.planners.trajectory import Trajectory

__all__ = [
    "CSpace",
    "Certificate",
    "GlobalPlanner",
    "OmplPlanner",
    "OmplUnavailableError",
    "Planner",
    "RRTConnect",
    "SegmentChecker",
    "Trajectory",
    "bubble_bound",
    "certify_motion",
    "certify_path",
    "cspace_grid",
    "grid_search",
]
