"""The paper's robot, scenarios and published timings, transcribed as data.

Source: "Fast trajectory generation using Bezier curves" (the seed paper; its thesis is [Fix03]).
The robot is a 2-link planar arm with its base at the origin and link lengths 10 and 7; every
test moves from the park configuration (pi/2, pi/4) to (3 pi/4, pi/2) (radians, joint 2 relative
to link 1). Tables 1a, 1b, 2a and 2b give the mean of five runs, in seconds, of the Bezier method
and of a simple configuration-space ("global") planner at 13 trajectory resolutions.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene

ARM = PlanarArm((10.0, 7.0))
"""The paper's manipulator: links of 10 and 7 units, base at the origin, segment links."""


def _read_only(values: tuple[float, ...]) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


PARK = _read_only((np.pi / 2, np.pi / 4))
"""The park (initial) configuration ``(2,)`` rad: Figure 2 of the paper."""

GOAL = _read_only((3 * np.pi / 4, np.pi / 2))
"""The goal configuration ``(2,)`` rad used in every test of the paper."""

_CORNERS = ((-12.0, 12.0), (12.0, 12.0), (12.0, -12.0), (-12.0, -12.0))

SCENARIOS: MappingProxyType[str, Scene] = MappingProxyType(
    {
        "1a": Scene([Circle((-13.0, 13.0), 1.0)]),
        "1b": Scene([Circle((-8.0, 8.0), 1.0)]),
        "2a": Scene([Circle(c, 0.5) for c in _CORNERS]),
        "2b": Scene([Circle(c, 2.0) for c in _CORNERS]),
    }
)
"""The paper's four workspaces (Figures 4 and 5): one circle of radius 1 at (-13, 13) or (-8, 8);
four circles at (+-12, +-12) of radius 0.5 or 2."""

RESOLUTIONS_DEG: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 8, 9, 10, 12, 15, 18, 20)
"""The trajectory resolutions (degrees) of the paper's tables."""

PLATFORM = (
    "Pentium IV 1.7 GHz, 256 MB RAM, student version of Matlab under Windows XP; "
    "each duration is the mean of 5 runs"
)
"""The machine the paper's timings were measured on."""

_RES = RESOLUTIONS_DEG


def _table(bezier: tuple[float, ...], global_: tuple[float, ...]) -> MappingProxyType:
    assert len(bezier) == len(global_) == len(_RES)
    return MappingProxyType(dict(zip(_RES, zip(bezier, global_, strict=True), strict=True)))


PAPER_TABLES: MappingProxyType[str, MappingProxyType[int, tuple[float, float]]] = MappingProxyType(
    {
        "1a": _table(
            (0.5062, 0.2312, 0.1564, 0.1312, 0.1064, 0.0936, 0.0782,
             0.0626, 0.0656, 0.0624, 0.0408, 0.0468, 0.0406),
            (84.8908, 21.2438, 9.4686, 5.3624, 3.4468, 2.4064, 1.3686,
             1.0814, 0.8842, 0.6250, 0.4032, 0.2906, 0.2562),
        ),
        "1b": _table(
            (0.7686, 0.4126, 0.2718, 0.2248, 0.1876, 0.1592, 0.1342,
             0.1250, 0.1344, 0.1124, 0.1124, 0.1062, 0.1064),
            (80.6000, 20.1312, 11.7906, 5.1094, 3.3250, 2.3250, 1.3062,
             1.0530, 0.8438, 0.5938, 0.3938, 0.2688, 0.2280),
        ),
        "2a": _table(
            (1.8030, 0.9312, 0.7564, 0.4780, 0.3626, 0.3220, 0.2626,
             0.2844, 0.2218, 0.2218, 0.1190, 0.1186, 0.1186),
            (84.1220, 21.1532, 9.5280, 5.3408, 3.4406, 2.3970, 1.3718,
             1.0784, 0.8906, 0.6250, 0.4062, 0.2906, 0.2344),
        ),
        "2b": _table(
            (1.7970, 0.9220, 0.5938, 0.5312, 0.3564, 0.3092, 0.2376,
             0.2094, 0.2250, 0.1656, 0.1438, 0.1438, 0.1312),
            (82.2876, 20.7562, 9.2500, 5.2312, 3.3624, 2.3470, 1.3468,
             1.0562, 0.8750, 0.6156, 0.4000, 0.2906, 0.2344),
        ),
    }
)  # fmt: skip
"""``PAPER_TABLES[scene][resolution_deg] = (bezier_s, global_s)``: mean durations (s)."""
