"""Vectorised distances between line segments (link centrelines) and circles or convex polygons.

All functions broadcast over leading dimensions. Distances are signed: positive is the gap between
the shapes, negative the penetration depth (for polygons the minimum translation distance from the
separating axis theorem). Each result carries the witness points and the unit normal pointing from
the obstacle toward the segment: the direction in which pushing the segment increases the distance,
i.e. the gradient of the distance with respect to the segment's witness point.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

_EPS = 1e-12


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


def point_segment(p: NDArray, a: NDArray, b: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Closest point on segment ``a -> b`` to ``p``: returns ``(distance, t, closest)``.

    ``t = clip((p - a) . (b - a) / |b - a|^2, 0, 1)``; shapes broadcast, points ``(..., 2)``.
    """
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    t = np.sum((p - a) * ab, axis=-1) / np.maximum(denom, _EPS)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1), t, closest


def _perp(v: NDArray) -> NDArray:
    """``v`` rotated by +90 degrees."""
    return np.stack((-v[..., 1], v[..., 0]), axis=-1)


def _unit(v: NDArray) -> tuple[NDArray, NDArray]:
    """``(v / |v|, |v|)``, with zero vectors left as zero."""
    norm = np.linalg.norm(v, axis=-1)
    return v / np.maximum(norm, _EPS)[..., None], norm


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
    ``(..., n, M)``: ``(d,)``, or with witnesses ``(d, t, px, py, nx, ny)``, where
    ``t = clip((c - a).(b - a) / |b - a|^2, 0, 1)``, ``p = a + t (b - a)`` is the segment's point
    closest to the centre, ``d = |p - c|`` and ``n = (p - c) / d`` (perpendicular to the segment
    when the centre lies on it). Subtract the radius for the signed distance.
    """
    ax, ay, bx, by = ax[..., None], ay[..., None], bx[..., None], by[..., None]
    abx, aby = bx - ax, by - ay
    t = ((cx - ax) * abx + (cy - ay) * aby) / np.maximum(abx * abx + aby * aby, 1e-300)
    np.maximum(t, 0.0, out=t)
    np.minimum(t, 1.0, out=t)
    px, py = ax + t * abx, ay + t * aby
    dx, dy = px - cx, py - cy
    d = np.sqrt(dx * dx + dy * dy)
    if not witnesses:
        return (d,)
    on = d < 1e-12
    inv = 1.0 / np.where(on, 1.0, d)
    nx, ny = dx * inv, dy * inv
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


def segment_polygon(a: NDArray, b: NDArray, vertices: NDArray) -> SegmentDistance:
    """Signed distance from segment ``a -> b`` to the convex polygon ``vertices`` (CCW).

    Apart: the minimum over segment end points against polygon edges and polygon vertices against
    the segment (the closest pair of two disjoint convex sets involves a vertex of one of them).
    Overlapping: minus the penetration depth, the smallest overlap of the projections on the
    separating-axis candidates (the polygon's edge normals and the segment's normal).

    Args:
        a, b: ``(..., 2)``.
        vertices: ``(..., V, 2)``; polygons padded by repeating a vertex are allowed (zero-length
            edges are ignored).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    v0 = np.asarray(vertices, dtype=float)
    v1 = np.roll(v0, -1, axis=-2)
    apart = _segment_polygon_apart(a, b, v0, v1)
    return _segment_polygon_overlap(a, b, v0, v1, apart)


def _segment_polygon_apart(a: NDArray, b: NDArray, v0: NDArray, v1: NDArray) -> SegmentDistance:
    """The closest pair when apart: end points against edges ``v0 -> v1``, vertices against the
    segment, 3V candidates each ``(..., V)``, the least taken."""
    a_, b_ = a[..., None, :], b[..., None, :]
    da, _, ca = point_segment(a_, v0, v1)
    db, _, cb = point_segment(b_, v0, v1)
    dv, tv, cv = point_segment(v0, a_, b_)
    d_all = np.concatenate(np.broadcast_arrays(da, db, dv), axis=-1)  # (..., 3V)
    k = np.argmin(d_all, axis=-1)
    nv = v0.shape[-2]
    kind, idx = k // nv, k % nv
    dist = np.take_along_axis(d_all, k[..., None], axis=-1)[..., 0]

    shape = dist.shape
    a_b, b_b = np.broadcast_to(a, (*shape, 2)), np.broadcast_to(b, (*shape, 2))

    def pick(arr: NDArray) -> NDArray:
        arr = np.broadcast_to(arr, (*shape, nv, 2))
        return np.take_along_axis(arr, idx[..., None, None], axis=-2)[..., 0, :]

    tv_b = np.take_along_axis(np.broadcast_to(tv, (*shape, nv)), idx[..., None], axis=-1)[..., 0]
    s = np.where(kind == 0, 0.0, np.where(kind == 1, 1.0, tv_b))
    p_seg = np.where((kind == 0)[..., None], a_b, np.where((kind == 1)[..., None], b_b, pick(cv)))
    p_obs = np.where(
        (kind == 0)[..., None], pick(ca), np.where((kind == 1)[..., None], pick(cb), pick(v0))
    )
    normal, _ = _unit(p_seg - p_obs)
    return SegmentDistance(dist, s, p_seg, p_obs, normal)


def _segment_polygon_overlap(
    a: NDArray, b: NDArray, v0: NDArray, v1: NDArray, apart: SegmentDistance
) -> SegmentDistance:
    """``apart`` where the shapes are apart; where they overlap on every separating-axis candidate,
    minus the least overlap, its axis, and witnesses at the middle of the inside part."""
    a_, b_ = a[..., None, :], b[..., None, :]
    edge_n, edge_len = _unit(-_perp(v1 - v0))  # outward normals for CCW polygons, (..., V, 2)
    seg_n, seg_len = _unit(_perp(b - a))
    axes = np.concatenate(np.broadcast_arrays(edge_n, seg_n[..., None, :]), axis=-2)  # (..., V+1)
    valid = np.concatenate(
        np.broadcast_arrays(edge_len > 1e-12, seg_len[..., None] > 1e-12), axis=-1
    )
    proj_poly = np.einsum("...vk,...ak->...av", v0, axes)  # (..., V+1, V)
    pmin, pmax = proj_poly.min(axis=-1), proj_poly.max(axis=-1)
    pa = np.sum(a_ * axes, axis=-1)
    pb = np.sum(b_ * axes, axis=-1)
    smin, smax = np.minimum(pa, pb), np.maximum(pa, pb)
    push_pos = pmax - smin  # move the segment along +axis by this to separate
    push_neg = smax - pmin  # ... or along -axis by this
    overlap = np.where(valid, np.minimum(push_pos, push_neg), np.inf)
    # Overlap on every candidate axis means the shapes intersect, even when no vertex or end
    # point is near the other shape (a segment crossing the polygon with both ends outside).
    inside = np.all(overlap > 0, axis=-1)
    if not np.any(inside):
        return apart
    j = np.argmin(overlap, axis=-1)
    depth = np.take_along_axis(overlap, j[..., None], axis=-1)[..., 0]
    axis = np.take_along_axis(axes, j[..., None, None], axis=-2)[..., 0, :]
    sign = np.where(
        np.take_along_axis(push_pos, j[..., None], axis=-1)[..., 0]
        <= np.take_along_axis(push_neg, j[..., None], axis=-1)[..., 0],
        1.0,
        -1.0,
    )
    n_in = axis * sign[..., None]
    # Witness on the segment: the middle of its part inside the polygon (Cyrus-Beck clipping
    # against the edges' half-planes n_e . (p - v_e) <= 0), where repulsion should act.
    shape = apart.distance.shape
    a_b, b_b = np.broadcast_to(a, (*shape, 2)), np.broadcast_to(b, (*shape, 2))
    ab = (b_b - a_b)[..., None, :]
    num = np.sum(edge_n * (a_b[..., None, :] - v0), axis=-1)  # (..., V)
    den = np.sum(edge_n * ab, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cross = -num / den
    usable = edge_len > 1e-12
    t_enter = np.max(np.where(usable & (den < 0), t_cross, 0.0), axis=-1, initial=0.0)
    t_leave = np.min(np.where(usable & (den > 0), t_cross, 1.0), axis=-1, initial=1.0)
    s_in = np.clip(0.5 * (t_enter + t_leave), 0.0, 1.0)
    p_in = a_b + s_in[..., None] * (b_b - a_b)
    inside_v = inside[..., None]
    return SegmentDistance(
        np.where(inside, -depth, apart.distance),
        np.where(inside, s_in, apart.s),
        np.where(inside_v, p_in, apart.point_segment),
        np.where(inside_v, p_in + depth[..., None] * n_in, apart.point_obstacle),
        np.where(inside_v, n_in, apart.normal),
    )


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
