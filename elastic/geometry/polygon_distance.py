"""The one segment-to-convex-polygon distance (numpy reference), with its witnesses.

A convex polygon is held as its separating-axis data :class:`PolygonAxes` (built once per
polygon by :func:`polygon_axes`). For the segment ``a -> b = a + e``:

- apart, the distance is the least of the end points to the edges and the vertices to the
  segment (the closest pair of two disjoint convex sets involves a vertex of one of them),
  each by :func:`elastic.geometry.segment_point.segment_offset_xy`;
- overlapping, it is minus the penetration depth: the least overlap of the projections on the
  candidate axes, the polygon's outward edge normals ``n_i`` and the segment's normal (when
  ``|e| > 1e-12``). The shapes overlap iff every candidate overlaps (the separating axis
  theorem, Gottschalk, Lin & Manocha 1996), even when no vertex or end point is near the other
  shape (a segment crossing the polygon).

The distance is signed, negative inside; a NaN anywhere gives NaN. The compiled twin, the same
operations in the same order, is :func:`elastic.geometry.distance_kernels.segment_polygon`.
:func:`segment_polygon` adds the witnesses: apart the candidate pair's points
(:func:`polygon_witness_xy`), overlapping the middle of the segment's part inside the polygon
(Cyrus-Beck clipping) pushed out along the least-overlap axis.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.geometry.segment_point import (
    Coordinate,
    SegmentDistance,
    inv_length2,
    segment_offset_xy,
)

SEGMENT_AXIS_INV_LEN2 = 1e24
"""The segment's own normal is a candidate axis when ``1 / l^2`` is below this (``l > 1e-12``)."""


class PolygonAxes(NamedTuple):
    """Separating-axis data of convex counter-clockwise polygons, each field ``(..., V)``.

    Edge ``i`` runs from vertex ``i`` to vertex ``i + 1`` (cyclically); a padding edge (zero
    length, where a polygon repeats a vertex to fill ``V``) has ``inv_elen2 = 0`` and repeats
    axis 0. The field order is the compiled kernels' ``sat`` tuple.
    """

    vx: NDArray
    """vertex x (length units)."""
    vy: NDArray
    """vertex y."""
    ex: NDArray
    """edge vector x, ``v_{i+1} - v_i``."""
    ey: NDArray
    """edge vector y."""
    inv_elen2: NDArray
    """``1 / |e_i|^2`` (0 for a padding edge)."""
    nx: NDArray
    """outward unit normal x of edge i, ``(e_y, -e_x) / |e|``."""
    ny: NDArray
    """outward unit normal y."""
    pmin: NDArray
    """the least projection ``n_i . v_k`` of the vertices on axis i."""
    pmax: NDArray
    """the greatest projection."""

    def translated(self, sx: ArrayLike, sy: ArrayLike) -> PolygonAxes:
        """The polygons moved by ``(sx, sy)`` (broadcastable to the batch shape ``(...)``):
        vertices and projections move, edges and normals do not."""
        sx = np.asarray(sx, dtype=float)[..., None]
        sy = np.asarray(sy, dtype=float)[..., None]
        shift = self.nx * sx + self.ny * sy
        return self._replace(
            vx=self.vx + sx, vy=self.vy + sy, pmin=self.pmin + shift, pmax=self.pmax + shift
        )

    def take(self, index: Any) -> PolygonAxes:
        """The polygons ``index`` (an index into the batch's first axis)."""
        return PolygonAxes(*(field[index] for field in self))


def polygon_axes(vertices: ArrayLike) -> PolygonAxes:
    """:class:`PolygonAxes` of counter-clockwise convex polygons ``vertices (..., V, 2)``, padded
    by repeating a vertex where they have fewer than ``V`` (the compiled twin is
    :func:`elastic.geometry.distance_kernels.prepare_sat`)."""
    v = np.asarray(vertices, dtype=float)
    vx, vy = v[..., 0], v[..., 1]
    ex = np.roll(vx, -1, axis=-1) - vx
    ey = np.roll(vy, -1, axis=-1) - vy
    length = np.hypot(ex, ey)
    real = length > 1e-12
    big = np.maximum(length, 1e-300)
    nx = np.where(real, ey / big, (ey / big)[..., :1])  # outward for CCW vertices
    ny = np.where(real, -ex / big, (-ex / big)[..., :1])
    inv_e = np.where(real, 1.0 / np.maximum(length * length, 1e-300), 0.0)
    proj = nx[..., :, None] * vx[..., None, :] + ny[..., :, None] * vy[..., None, :]  # (.., V, V)
    return PolygonAxes(vx, vy, ex, ey, inv_e, nx, ny, proj.min(axis=-1), proj.max(axis=-1))


def _trailing(*arrays: ArrayLike) -> list[NDArray]:
    """Each array with a trailing axis for the vertices."""
    return [np.asarray(a, dtype=float)[..., None] for a in arrays]


def _edge_pushes(
    ax: NDArray, ay: NDArray, bx: NDArray, by: NDArray, axes: PolygonAxes
) -> tuple[NDArray, NDArray]:
    """``(..., V)`` each: how far the segment must move along ``+n_i`` (``pmax - lo``) or
    ``-n_i`` (``hi - pmin``) to clear the polygon's projection on edge normal i."""
    pa = axes.nx * ax + axes.ny * ay
    pb = axes.nx * bx + axes.ny * by
    return axes.pmax - np.minimum(pa, pb), np.maximum(pa, pb) - axes.pmin


def _sides(
    ax: NDArray, ay: NDArray, ex: NDArray, ey: NDArray, axes: PolygonAxes, inv: NDArray
) -> NDArray:
    """``(..., V)``: the vertices' signed distances ``(e x (v - a)) / l`` from the segment's line
    (their projections on its left normal, relative to the segment's)."""
    wx, wy = axes.vx - ax, axes.vy - ay
    return (wy * ex - wx * ey) * np.sqrt(inv)


def segment_polygon_xy(
    ax: Coordinate,
    ay: Coordinate,
    ex: Coordinate,
    ey: Coordinate,
    axes: PolygonAxes,
    inv_len2: Coordinate | None = None,
) -> NDArray:
    """``(...)``: the signed distance from the segments ``a -> a + e`` to the polygons ``axes``
    (module docstring), the segment arrays broadcast against the polygons' batch shape.

    ``inv_len2`` is ``1 / l^2`` (:func:`elastic.geometry.segment_point.inv_length2` when None).
    """
    if inv_len2 is None:
        inv_len2 = inv_length2(ex, ey)
    ax, ay, ex, ey, inv = _trailing(ax, ay, ex, ey, inv_len2)
    bx, by = ax + ex, ay + ey
    vx, vy = axes.vx, axes.vy
    _, gx, gy = segment_offset_xy(ax, ay, vx, vy, axes.ex, axes.ey, axes.inv_elen2)
    d2 = gx * gx + gy * gy  # end point a to edge i
    _, gx, gy = segment_offset_xy(bx, by, vx, vy, axes.ex, axes.ey, axes.inv_elen2)
    np.minimum(d2, gx * gx + gy * gy, out=d2)
    _, gx, gy = segment_offset_xy(vx, vy, ax, ay, ex, ey, inv)  # vertex i to the segment
    np.minimum(d2, gx * gx + gy * gy, out=d2)
    apart = np.sqrt(d2.min(axis=-1))
    push_pos, push_neg = _edge_pushes(ax, ay, bx, by, axes)
    over = np.minimum(push_pos, push_neg).min(axis=-1)
    side = _sides(ax, ay, ex, ey, axes, inv)
    over_s = np.minimum(side.max(axis=-1), -side.min(axis=-1))
    over = np.minimum(over, np.where(inv[..., 0] < SEGMENT_AXIS_INV_LEN2, over_s, np.inf))
    return np.where(over > 0, -over, apart)


def polygon_witness_xy(
    ax: Coordinate,
    ay: Coordinate,
    ex: Coordinate,
    ey: Coordinate,
    axes: PolygonAxes,
    inv_len2: Coordinate | None = None,
) -> tuple[NDArray, ...]:
    """``(s, px, py, ox, oy)`` each ``(...)``: the closest pair of the segments ``a -> a + e``
    and the polygons ``axes`` when apart, ``p = a + s e`` on the segment, ``o`` on the polygon.

    The candidates of :func:`segment_polygon_xy`: end point a to each edge, end point b to each
    edge, each vertex to the segment (3V, the first least taken). Meaningless where they overlap.
    """
    if inv_len2 is None:
        inv_len2 = inv_length2(ex, ey)
    ax, ay, ex, ey, inv = _trailing(ax, ay, ex, ey, inv_len2)
    bx, by = ax + ex, ay + ey
    vx, vy, edx, edy = axes.vx, axes.vy, axes.ex, axes.ey
    ta, gax, gay = segment_offset_xy(ax, ay, vx, vy, edx, edy, axes.inv_elen2)
    tb, gbx, gby = segment_offset_xy(bx, by, vx, vy, edx, edy, axes.inv_elen2)
    sv, gvx, gvy = segment_offset_xy(vx, vy, ax, ay, ex, ey, inv)
    d2 = (gax * gax + gay * gay, gbx * gbx + gby * gby, gvx * gvx + gvy * gvy)
    shape = np.broadcast_shapes(*(x.shape for x in d2))
    nv = shape[-1]
    k = np.argmin(np.concatenate([_full(x, shape) for x in d2], axis=-1), axis=-1)
    kind, idx = k // nv, (k % nv).ravel()  # which candidate, which vertex
    rows = np.arange(idx.size)

    def at(x: NDArray) -> NDArray:
        return _full(x, shape).reshape(-1, nv)[rows, idx].reshape(kind.shape)

    end_a, vertex = kind == 0, kind == 2
    vx0, vy0, ex0, ey0, s0 = at(vx), at(vy), at(edx), at(edy), at(sv)
    t = np.where(end_a, at(ta), at(tb))  # along the chosen edge
    a_x, a_y, e_x, e_y = (np.broadcast_to(x[..., 0], kind.shape) for x in (ax, ay, ex, ey))
    s = np.where(vertex, s0, np.where(end_a, 0.0, 1.0))
    px = np.where(vertex, a_x + s0 * e_x, np.where(end_a, a_x, bx[..., 0]))
    py = np.where(vertex, a_y + s0 * e_y, np.where(end_a, a_y, by[..., 0]))
    ox = np.where(vertex, vx0, vx0 + t * ex0)
    oy = np.where(vertex, vy0, vy0 + t * ey0)
    return s, px, py, ox, oy


def _full(x: NDArray, shape: tuple[int, ...]) -> NDArray:
    """``x`` broadcast to ``shape`` (itself when it has that shape)."""
    return x if x.shape == shape else np.broadcast_to(x, shape)


def unit_xy(gx: NDArray, gy: NDArray) -> tuple[NDArray, NDArray]:
    """``g / |g|`` by components, zero where ``g`` is zero (the witnesses' normal)."""
    d = np.sqrt(gx * gx + gy * gy)
    d = np.where(d > 0, d, 1.0)
    return gx / d, gy / d


def _overlap_witnesses(
    ax: NDArray, ay: NDArray, ex: NDArray, ey: NDArray, axes: PolygonAxes
) -> tuple[NDArray, ...]:
    """``(s, px, py, nx, ny)`` each ``(K,)`` of overlapping pairs: the middle ``p`` of the
    segment's part inside the polygon (Cyrus-Beck clipping against the edges' half-planes
    ``n_i . (p - v_i) <= 0``) and the least-overlap axis ``n``, signed toward the shallower
    side."""
    ax, ay, ex, ey, inv = _trailing(ax, ay, ex, ey, inv_length2(ex, ey))
    push_pos, push_neg = _edge_pushes(ax, ay, ax + ex, ay + ey, axes)
    side = _sides(ax, ay, ex, ey, axes, inv)
    pos = np.concatenate(np.broadcast_arrays(push_pos, side.max(axis=-1, keepdims=True)), -1)
    neg = np.concatenate(np.broadcast_arrays(push_neg, -side.min(axis=-1, keepdims=True)), -1)
    over = np.minimum(pos, neg)
    over[..., -1] = np.where(inv[..., 0] < SEGMENT_AXIS_INV_LEN2, over[..., -1], np.inf)
    j = np.argmin(over, axis=-1)[..., None]
    root = np.sqrt(inv)
    nx = np.concatenate(np.broadcast_arrays(axes.nx, -ey * root), -1)  # the left normal last
    ny = np.concatenate(np.broadcast_arrays(axes.ny, ex * root), -1)
    sign = np.where(np.take_along_axis(pos, j, -1) <= np.take_along_axis(neg, j, -1), 1.0, -1.0)
    num = axes.nx * (ax - axes.vx) + axes.ny * (ay - axes.vy)  # (..., V)
    den = axes.nx * ex + axes.ny * ey
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cross = -num / den
    usable = axes.inv_elen2 > 0
    t_enter = np.max(np.where(usable & (den < 0), t_cross, 0.0), axis=-1, initial=0.0)
    t_leave = np.min(np.where(usable & (den > 0), t_cross, 1.0), axis=-1, initial=1.0)
    s_in = np.clip(0.5 * (t_enter + t_leave), 0.0, 1.0)
    px, py = ax[..., 0] + s_in * ex[..., 0], ay[..., 0] + s_in * ey[..., 0]
    n_x = (np.take_along_axis(nx, j, -1) * sign)[..., 0]
    n_y = (np.take_along_axis(ny, j, -1) * sign)[..., 0]
    return s_in, px, py, n_x, n_y


def segment_polygon_witness_xy(
    ax: Coordinate,
    ay: Coordinate,
    ex: Coordinate,
    ey: Coordinate,
    axes: PolygonAxes,
    distance: NDArray,
) -> tuple[NDArray, ...]:
    """``(s, px, py, ox, oy, nx, ny)`` each ``(...)``: the witnesses of the segments ``a -> a +
    e`` and the polygons ``axes`` at their signed ``distance`` (:func:`segment_polygon_xy`).

    Apart (``distance >= 0``): the closest pair (:func:`polygon_witness_xy`), ``n = (p - o) /
    |p - o|``. Overlapping: ``p`` the middle of the segment's part inside the polygon, ``n`` the
    least-overlap axis toward the shallower side, ``o = p + depth n`` (module docstring).
    """
    shape = np.shape(distance)
    ax, ay, ex, ey = (np.broadcast_to(np.asarray(x, dtype=float), shape) for x in (ax, ay, ex, ey))
    axes = PolygonAxes(*(np.broadcast_to(f, (*shape, f.shape[-1])) for f in axes))
    inside = distance < 0
    out = tuple(np.empty(shape) for _ in range(7))
    parts = ((~inside, False), (inside, True))
    for mask, overlap in parts:
        if not np.any(mask):
            continue
        seg = (ax[mask], ay[mask], ex[mask], ey[mask], axes.take(mask))
        if overlap:
            s, px, py, nx, ny = _overlap_witnesses(*seg)
            depth = -distance[mask]
            ox, oy = px + depth * nx, py + depth * ny
        else:
            s, px, py, ox, oy = polygon_witness_xy(*seg)
            nx, ny = unit_xy(px - ox, py - oy)
        for dst, src in zip(out, (s, px, py, ox, oy, nx, ny), strict=True):
            dst[mask] = src
    return out


def segment_polygon(a: ArrayLike, b: ArrayLike, vertices: ArrayLike) -> SegmentDistance:
    """Signed distance from segment ``a -> b`` to the convex polygon ``vertices`` (CCW), with
    witnesses (module docstring).

    Args:
        a, b: ``(..., 2)``.
        vertices: ``(..., V, 2)``; polygons padded by repeating a vertex are allowed (zero-length
            edges are ignored).
    """
    a_arr, b_arr = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axes = polygon_axes(vertices)
    e = b_arr - a_arr
    ax, ay, ex, ey = a_arr[..., 0], a_arr[..., 1], e[..., 0], e[..., 1]
    dist = segment_polygon_xy(ax, ay, ex, ey, axes)
    s, px, py, ox, oy, nx, ny = segment_polygon_witness_xy(ax, ay, ex, ey, axes, dist)
    stack = np.stack
    return SegmentDistance(dist, s, stack((px, py), -1), stack((ox, oy), -1), stack((nx, ny), -1))
