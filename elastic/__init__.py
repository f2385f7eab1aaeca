"""elastic: real-time replanning of planar arm motion among moving obstacles with elastic strips.

The core layer: kinematics, scene geometry, trajectories, the global planner, the elastic strip and
the replanning loop. It depends on numpy and scipy only (the optional OMPL planner backend imports
``ompl`` lazily, from the ``ompl`` extra). It measures nothing: the benchmarks are in ``sim.bench``.

Layers, each importing only those before it: :mod:`elastic.geometry` (the arm, obstacles, scenes,
distances), :mod:`elastic.planners` (the :class:`Planner` protocol, trajectories, certificates,
the global planner), :mod:`elastic.strip` (the elastic strip and its forces),
:mod:`elastic.spacetime` (timed motions in (q, t) and their certificates, for the lookahead),
:mod:`elastic.control` (the replanning loop). :mod:`elastic.params`, :mod:`elastic.validate`,
:mod:`elastic.errors` and :mod:`elastic.jit` serve them all.
"""

from elastic import compat
from elastic.control.command import Command
from elastic.control.events import EVENT_KINDS, Event
from elastic.control.replanner import Replanner
from elastic.errors import (
    ElasticError,
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
    UnreachableError,
)
from elastic.geometry.arm import PlanarArm
from elastic.geometry.packed import PackedScene
from elastic.geometry.paths import ObstaclePath
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.params import ReplannerParams, StripParams
from elastic.planners.certify import Certificate, certify_motion, certify_path
from elastic.planners.cspace_grid import CSpace, cspace_grid
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.ompl_planner import OmplPlanner, OmplUnavailableError
from elastic.planners.protocol import Planner
from elastic.planners.trajectory import Trajectory
from elastic.spacetime.margin import Margin
from elastic.spacetime.params import LookaheadParams
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    StripStatus,
)
from elastic.validate import MAX_JOINT_ANGLE, MAX_JOINT_TRAVEL, RESOLUTION_DEG_RANGE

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
    "LookaheadParams",
    "Margin",
    "ObstaclePath",
    "OmplPlanner",
    "OmplUnavailableError",
    "PackedScene",
    "PlanarArm",
    "Planner",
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

compat.install()
