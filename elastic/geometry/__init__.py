"""The arm and what it moves among: kinematics, obstacles, scenes and their distances.

:class:`PlanarArm` (forward kinematics, Jacobians, limits, per-link radii), :class:`Circle` and
:class:`Polygon` (moving at a velocity or along a predicted :class:`ObstaclePath`), the
:class:`Scene` snapshot (``clearance``, ``distances``, ``predict``), the one capsule-disc and
capsule-polygon distance (:mod:`.primitives`, its batched kernel :mod:`.clearance` with the
compiled :mod:`.clearance_kernels` beside it) and the arm's self-distance (:mod:`.self_collision`).
"""

from elastic.geometry.angles import TWO_PI, joint_motion, wrap_angle, wrap_joints
from elastic.geometry.arm import ELBOWS, PRESETS, PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.obstacles import Circle, Obstacle, Polygon
from elastic.geometry.packed import PackedScene
from elastic.geometry.paths import ObstaclePath
from elastic.geometry.primitives import (
    SegmentDistance,
    point_segment,
    polygon_area,
    polygon_is_convex,
    segment_circle,
    segment_circle_xy,
    segment_polygon,
)
from elastic.geometry.scene import LinkDistances, Scene
from elastic.geometry.witnesses import LinkWitnesses

__all__ = [
    "ELBOWS",
    "PRESETS",
    "TWO_PI",
    "Circle",
    "ClearanceKernel",
    "LinkDistances",
    "LinkWitnesses",
    "Obstacle",
    "ObstaclePath",
    "PackedScene",
    "PlanarArm",
    "Polygon",
    "Scene",
    "SegmentDistance",
    "joint_motion",
    "point_segment",
    "polygon_area",
    "polygon_is_convex",
    "segment_circle",
    "segment_circle_xy",
    "segment_polygon",
    "wrap_angle",
    "wrap_joints",
]
