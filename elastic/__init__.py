"""elastic: real-time replanning of planar arm motion among moving obstacles with elastic strips.

The core layer: kinematics, scene geometry, trajectories, the global planner, the elastic strip and
the replanning loop. It depends on numpy and scipy only.
"""

from elastic.arm import PlanarArm
from elastic.certify import Certificate, certify_path
from elastic.errors import (
    ElasticError,
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
    UnreachableError,
)
from elastic.scene import Circle, Polygon, Scene
from elastic.trajectory import Trajectory

__all__ = [
    "Certificate",
    "Circle",
    "ElasticError",
    "InCollisionError",
    "InputError",
    "PlanarArm",
    "PlanningError",
    "Polygon",
    "Scene",
    "Trajectory",
    "UnknownOptionError",
    "UnreachableError",
    "certify_path",
]
