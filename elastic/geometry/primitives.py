"""Distances between line segments (link centrelines) and points, circles or convex polygons.

The package's one numpy reference of its capsule distances, by two building blocks: the
point-segment distance (:mod:`elastic.geometry.segment_point`) and the segment-polygon distance
(:mod:`elastic.geometry.polygon_distance`), re-exported here; this module adds the point and
circle forms and the polygon checks. Their compiled twins are in
:mod:`elastic.geometry.distance_kernels`.

All functions broadcast over leading dimensions. Distances are signed: positive is the gap between
the shapes, negative the penetration depth (for polygons the minimum translation distance from the
separating axis theorem). Each result carries the witness points and the unit normal pointing from
the obstacle toward the segment: the direction in which pushing the segment increases the distance,
i.e. the gradient of the distance with respect to the segment's witness point.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.polygon_distance import (
    PolygonAxes,
    polygon_axes,
    polygon_witness_xy,
    segment_polygon,
    segment_polygon_witness_xy,
    segment_polygon_xy,
)
from elastic.geometry.segment_point import (
    SegmentDistance,
    inv_length2,
    point_segment_xy,
    segment_offset_xy,
)

__all__ = [
    "PolygonAxes",
    "SegmentDistance",
    "inv_length2",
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
]


def point_segment(p: NDArray, a: NDArray, b: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Closest point on segment ``a -> b`` to ``p``: returns ``(distance, t, closest)``.

    ``t = clip((p - a) . (b - a) / |b - a|^2, 0, 1)`` (:func:`point_segment_xy`); shapes
    broadcast, points ``(..., 2)``.
    """
    p, a, b = (np.asarray(x, dtype=float) for x in (p, a, b))
    ab = b - a
    d, t, _, _ = point_segment_xy(
        p[..., 0], p[..., 1], a[..., 0], a[..., 1], ab[..., 0], ab[..., 1]
    )
    return d, t, a + t[..., None] * ab


def segment_circle_xy(
    ax: NDArray,
    ay: NDArray,
    bx: NDArray,
    by: NDArray,
    cx: NDArray,
    cy: NDArray,
    *,
    witnesses: bool = True,
) -> tuple[NDArray, ...]:
    """Distance from segments to circle centres, component-wise (the kernel of the circle case).

    Segments ``(..., n)`` (one coordinate array each) against centres broadcastable to
    ``(..., n, M)`` once the segments gain a trailing axis (``(M,)`` or ``(..., 1, M)``), giving
    ``(..., n, M)``: ``(d,)``, or with witnesses ``(d, t, px, py, nx, ny)``: by
    :func:`point_segment_xy`, ``t`` the fraction of the segment's point ``p = a + t (b - a)``
    closest to the centre, ``d = |p - c|`` and ``n = (p - c) / d`` (the segment's left normal when
    the centre lies on it). Subtract the radius for the signed distance.
    """
    ax, ay, bx, by = ax[..., None], ay[..., None], bx[..., None], by[..., None]
    abx, aby = bx - ax, by - ay
    d, t, gx, gy = point_segment_xy(cx, cy, ax, ay, abx, aby)
    if not witnesses:
        return (d,)
    px, py = ax + t * abx, ay + t * aby
    on = d < 1e-12
    inv = 1.0 / np.where(on, 1.0, d)
    nx, ny = gx * inv, gy * inv
    if np.any(on):
        ln = np.sqrt(abx * abx + aby * aby)
        ok = ln > 1e-300
        nx = np.where(on, np.where(ok, -aby / np.where(ok, ln, 1.0), 1.0), nx)
        ny = np.where(on, np.where(ok, abx / np.where(ok, ln, 1.0), 0.0), ny)
    return d, t, px, py, nx, ny


def segment_circle(a: NDArray, b: NDArray, center: NDArray, radius: NDArray) -> SegmentDistance:
    """Signed distance ``|p - c| - r`` from segment ``a -> b`` to the circle ``(c, r)``.

    ``p`` is the closest point of the segment to the centre. When the centre lies on the segment
    the normal is taken perpendicular to the segment (either side would do).

    Args:
        a, b: segment end points ``(..., 2)``.
        center: ``(..., 2)``; radius: ``(...)``.
    """
    a, b, c = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (a, b, center)))
    d, t, px, py, nx, ny = (
        x[..., 0]
        for x in segment_circle_xy(
            a[..., 0], a[..., 1], b[..., 0], b[..., 1], c[..., 0, None], c[..., 1, None]
        )
    )
    r = np.asarray(radius, dtype=float)
    p = np.stack((px, py), axis=-1)
    n = np.stack((nx, ny), axis=-1)
    return SegmentDistance(d - r, t, p, c + r[..., None] * n, n)


def polygon_is_convex(vertices: NDArray) -> bool:
    """True when ``vertices (V, 2)`` form a strictly convex polygon (either orientation)."""
    v0 = vertices
    v1 = np.roll(v0, -1, axis=0)
    v2 = np.roll(v0, -2, axis=0)
    e1, e2 = v1 - v0, v2 - v1
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    scale = max(1.0, float(np.max(np.abs(vertices))) ** 2)
    if np.all(cross > 1e-12 * scale) or np.all(cross < -1e-12 * scale):
        # Convex turns everywhere; also require the boundary to wind only once.
        angles = np.arctan2(e1[:, 1], e1[:, 0])
        turn = np.mod(np.diff(np.append(angles, angles[0])) + np.pi, 2 * np.pi) - np.pi
        return bool(abs(abs(turn.sum()) - 2 * np.pi) < 1e-6)
    return False


def polygon_area(vertices: NDArray) -> float:
    """Signed area of ``vertices (V, 2)`` (shoelace formula; positive if CCW)."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
