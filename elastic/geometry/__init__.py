"""The arm and what it moves among: kinematics, obstacles, scenes and their distances.

:class:`PlanarArm` (forward kinematics, Jacobians, limits, per-link radii: :mod:`.kinematics`;
the named :data:`PRESETS`: :mod:`.arm`), :class:`Circle` and :class:`Polygon` (moving at a
velocity or along a predicted :class:`ObstaclePath`), the :class:`Scene` snapshot
(``clearance``, ``distances``, ``predict``), the one point-segment, capsule-disc and
capsule-polygon distance (the numpy reference :mod:`.primitives`, built on :mod:`.segment_point`
and :mod:`.polygon_distance`; its compiled twin :mod:`.distance_kernels`), the batched
:class:`ClearanceKernel` (:mod:`.clearance`, with :mod:`.clearance_reference` and the compiled
:mod:`.clearance_kernels`, :mod:`.clearance_witness_kernels`) and the arm's self-distance
(:mod:`.self_collision`).
"""

from elastic.geometry.angles import TWO_PI, joint_motion, wrap_angle, wrap_joints
from elastic.geometry.arm import ELBOWS, PRESETS, PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.obstacles import Circle, Obstacle, Polygon
from elastic.geometry.packed import PackedScene
from elastic.geometry.paths import ObstaclePath
from elastic.geometry.primitives import (
    PolygonAxes,
    SegmentDistance,
    inv_length2,
    point_segment,
    point_segment_xy,
    polygon_area,
    polygon_axes,
    polygon_is_convex,
    polygon_witness_xy,
    segment_circle,
    segment_circle_xy,
    segment_offset_xy,
    segment_polygon,
    segment_polygon_witness_xy,
    segment_polygon_xy,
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
    "PolygonAxes",
    "Scene",
    "SegmentDistance",
    "inv_length2",
    "joint_motion",
    "point_segment",
    "point_segment_xy",
    "polygon_area",
    "polygon_axes",
    "polygon_is_convex",
    "polygon_witness_xy",
    "segment_circle",
    "segment_circle_xy",
    "segment_offset_xy",
    "segment_polygon",
    "segment_polygon_witness_xy",
    "segment_polygon_xy",
    "wrap_angle",
    "wrap_joints",
]
