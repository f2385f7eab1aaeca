"""The one point-segment distance (numpy reference), on which every capsule distance is built.

For the segment ``a -> a + e`` (``e`` its vector, length ``l = |e|``) and a point ``p``,

    s = clip(((p - a) . e) / l^2, 0, 1),   g = a + s e - p,   d = |g| = sqrt(g . g),

the orthogonal projection of ``p`` on the segment's line clamped to the segment (Ericson,
*Real-Time Collision Detection*, 2005, sec. 5.1.2). A capsule (the segment grown by ``r_k``) is at
``d(c) - r - r_k`` from a disc ``(c, r)``; the segment-polygon distance
(:mod:`elastic.geometry.polygon_distance`) compares end points to edges and vertices to the
segment; two segments (self-collision) compare end points to segments. The compiled twin, the
same operations in the same order, is :func:`elastic.geometry.distance_kernels.point_segment`.

Every function broadcasts its arguments (coordinates as separate arrays, cheaper than ``(..., 2)``
pairs) and propagates NaN: a NaN anywhere in ``p``, ``a`` or ``e`` gives ``s``, ``g`` and ``d`` NaN.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

Coordinate = NDArray | float
"""One coordinate of points or vectors: an array (broadcast with the others) or a number."""

TINY_LEN2 = 1e-300
"""The least squared length (length units^2) divided by: a zero-length segment has ``s = 0``."""


class SegmentDistance(NamedTuple):
    """Signed distance from a segment ``a -> b`` to an obstacle, with its witnesses.

    Shapes are the broadcast batch shape ``(...)`` and ``(..., 2)`` for points and normals.
    """

    distance: NDArray
    """(...): signed distance (length units); negative means overlap by that depth."""
    s: NDArray
    """(...): fraction along the segment of its witness point, in [0, 1]."""
    point_segment: NDArray
    """(..., 2): witness point on the segment, ``a + s (b - a)``."""
    point_obstacle: NDArray
    """(..., 2): witness point on the obstacle's boundary."""
    normal: NDArray
    """(..., 2): unit vector from the obstacle toward the segment (d distance / d point_segment)."""


def inv_length2(ex: Coordinate, ey: Coordinate) -> NDArray:
    """``1 / max(ex^2 + ey^2, TINY_LEN2)`` (1 / length units^2): the ``1 / l^2`` of the module
    docstring, finite for a zero-length segment."""
    ex, ey = np.asarray(ex, dtype=float), np.asarray(ey, dtype=float)
    return 1.0 / np.maximum(ex * ex + ey * ey, TINY_LEN2)


def segment_offset_xy(
    px: Coordinate,
    py: Coordinate,
    ax: Coordinate,
    ay: Coordinate,
    ex: Coordinate,
    ey: Coordinate,
    inv_len2: Coordinate | None = None,
) -> tuple[NDArray, NDArray, NDArray]:
    """``(s, gx, gy)``: the fraction ``s`` along the segment ``a -> a + e`` of its point nearest
    to ``p``, and the offset ``g = a + s e - p`` from ``p`` to it (module docstring).

    ``inv_len2`` is ``1 / l^2`` (:func:`inv_length2` when None); all arguments broadcast.
    """
    if inv_len2 is None:
        inv_len2 = inv_length2(ex, ey)
    wx = np.subtract(px, ax)
    wy = np.subtract(py, ay)
    s = np.multiply(wx, ex)
    t = np.multiply(wy, ey)
    if isinstance(s, np.ndarray) and s.ndim and np.shape(t) == s.shape:
        try:  # in place: fewer temporaries, the same operations in the same order
            s += t
            s *= inv_len2
            return _clip_offset(s, wx, wy, ex, ey, t)
        except ValueError:  # an inv_len2 of more dimensions than the rest
            s = np.multiply(wx, ex)
    s = np.asarray((s + t) * inv_len2)
    return _clip_offset(s, wx, wy, ex, ey)


def _clip_offset(
    s: NDArray, wx: Coordinate, wy: Coordinate, ex: Coordinate, ey: Coordinate, buf: Any = None
) -> tuple[NDArray, NDArray, NDArray]:
    """``(clip(s, 0, 1), s e_x - w_x, s e_y - w_y)``, ``s`` clipped in place (by two ufuncs;
    NaN stays NaN), ``buf`` (``s``'s shape) reused for ``g_y``."""
    np.maximum(s, 0.0, out=s)
    np.minimum(s, 1.0, out=s)
    gx = s * ex
    gx -= wx
    gy = np.multiply(s, ey, out=buf) if buf is not None else s * ey
    gy -= wy
    return s, gx, gy


def point_segment_xy(
    px: Coordinate,
    py: Coordinate,
    ax: Coordinate,
    ay: Coordinate,
    ex: Coordinate,
    ey: Coordinate,
    inv_len2: Coordinate | None = None,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(d, s, gx, gy)``: the distance ``d = sqrt(g . g)`` from ``p`` to the segment
    ``a -> a + e`` with :func:`segment_offset_xy`'s ``s`` and ``g``; arguments as there."""
    s, gx, gy = segment_offset_xy(px, py, ax, ay, ex, ey, inv_len2)
    d = gx * gx
    d += gy * gy
    return (np.sqrt(d, out=d) if isinstance(d, np.ndarray) else np.sqrt(d)), s, gx, gy
