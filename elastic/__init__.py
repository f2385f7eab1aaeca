"""elastic: real-time replanning of planar arm motion among moving obstacles with elastic strips.

The core layer: kinematics, scene geometry, trajectories, the global planner, the elastic strip and
the replanning loop. It depends on numpy and scipy only (the optional OMPL planner backend imports
``ompl`` lazily, from the ``ompl`` extra). It measures nothing: the benchmarks are in ``sim.bench``.
"""

from elastic._validate import MAX_JOINT_ANGLE, MAX_JOINT_TRAVEL, RESOLUTION_DEG_RANGE
from elastic.arm import PlanarArm
from elastic.certify import Certificate, certify_motion, certify_path
from elastic.command import Command
from elastic.cspace import GlobalPlanner
from elastic.cspace_grid import CSpace, cspace_grid
from elastic.errors import (
    ElasticError,
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
    UnreachableError,
)
from elastic.events import EVENT_KINDS, Event
from elastic.ompl_planner import OmplPlanner, OmplUnavailableError
from elastic.packed import PackedScene
from elastic.params import ReplannerParams, StripParams
from elastic.replanner import Replanner
from elastic.scene import Circle, Polygon, Scene
from elastic.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    StripStatus,
)
from elastic.strip import ElasticStrip
from elastic.trajectory import Trajectory

__all__ = [
    "BLOCKED_AHEAD",
    "BROKEN_ATTACH",
    "BROKEN_COLLISION",
    "BROKEN_CONVERGENCE",
    "BROKEN_GAP",
    "BROKEN_GOAL",
    "EVENT_KINDS",
    "MAX_JOINT_ANGLE",
    "MAX_JOINT_TRAVEL",
    "RESOLUTION_DEG_RANGE",
    "CSpace",
    "Certificate",
    "Circle",
    "Command",
    "ElasticError",
    "ElasticStrip",
    "Event",
    "GlobalPlanner",
    "InCollisionError",
    "InputError",
    "OmplPlanner",
    "OmplUnavailableError",
    "PackedScene",
    "PlanarArm",
    "PlanningError",
    "Polygon",
    "Replanner",
    "ReplannerParams",
    "Scene",
    "StripParams",
    "StripStatus",
    "Trajectory",
    "UnknownOptionError",
    "UnreachableError",
    "certify_motion",
    "certify_path",
    "cspace_grid",
]
