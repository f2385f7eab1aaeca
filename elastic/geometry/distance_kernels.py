"""The compiled capsule distances (numba, :mod:`elastic.jit`): one point-segment distance, one
segment-polygon distance and its witness, inlined wherever they are called.

These are the numpy reference's formulas (:mod:`elastic.geometry.segment_point`,
:mod:`elastic.geometry.polygon_distance`), the same operations in the same order, on scalars:
for the segment ``a -> a + e`` of length ``l`` and a point ``p``,

    s = clip(((p - a) . e) / l^2, 0, 1),   g = a + s e - p,   d = sqrt(g . g)

(Ericson, *Real-Time Collision Detection*, 2005, sec. 5.1.2); a capsule of radius ``r_k`` is at
``d - r - r_k`` from a disc ``(c, r)``. A polygon is given by its separating-axis data ``sat =
(vx, vy, ex, ey, inv_elen2, nx, ny, pmin, pmax)``, each ``(Mp, V)`` (:func:`prepare_sat`, the
twin of :func:`elastic.geometry.polygon_distance.polygon_axes`), and polygon ``j`` may be
translated by ``(sx, sy)``.

Every helper but :func:`prepare_sat` is ``inline="always"``: numba substitutes its body at each
call site, so a caller's loop compiles as if the arithmetic were written out there (a call that
passes arrays would cost atomic reference-count updates per array, more than the arithmetic of
a short helper). NaN in the segment, the point or the translation gives NaN, never a distance;
the polygon data must be finite (callers check their scenes and route others to the reference).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division

SEGMENT_AXIS_INV_LEN2 = 1e24  # elastic.geometry.polygon_distance.SEGMENT_AXIS_INV_LEN2


@_inline
def inv_length2(ex, ey):
    """``1 / max(ex^2 + ey^2, 1e-300)``: the ``1 / l^2`` the helpers take, finite at ``l = 0``."""
    return 1.0 / max(ex * ex + ey * ey, 1e-300)


@_inline
def segment_offset(px, py, ax, ay, ex, ey, inv_len2):
    """``(s, gx, gy)``: the fraction ``s`` along ``a -> a + e`` of its point nearest to ``p`` and
    the offset ``g = a + s e - p`` (module docstring); ``inv_len2 = 1 / l^2``."""
    wx, wy = px - ax, py - ay
    s = min(max((wx * ex + wy * ey) * inv_len2, 0.0), 1.0)
    return s, s * ex - wx, s * ey - wy


@_inline
def point_segment(px, py, ax, ay, ex, ey, inv_len2):
    """``(d, s, gx, gy)``: the distance ``d = |g|`` from ``p`` to the segment ``a -> a + e``, with
    :func:`segment_offset`'s ``s`` and ``g``."""
    s, gx, gy = segment_offset(px, py, ax, ay, ex, ey, inv_len2)
    return math.sqrt(gx * gx + gy * gy), s, gx, gy


@_inline
def segment_polygon(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, vxs, vys, exs, eys, inv_e,
                    nxs, nys, pmins, pmaxs):  # fmt: skip
    """Signed distance from the segment ``a -> a + d`` to polygon ``j`` moved by ``(sx, sy)``
    (``inv_l2 = 1 / |d|^2``, ``sqrt_inv_l2`` its root; the polygons' arrays those of ``sat``).

    Apart, the least of the end points to the edges and the vertices to the segment; overlapping
    (the projections overlap on every edge normal and, when ``|d| > 1e-12``, on the segment's
    normal), minus the least overlap: :func:`elastic.geometry.polygon_distance.segment_polygon_xy`.
    """
    bx, by = ax + dx, ay + dy
    d2min = np.inf
    over_e = np.inf
    side_max = -np.inf
    side_min = np.inf
    for v in range(vxs.shape[1]):
        vx, vy = vxs[j, v] + sx, vys[j, v] + sy
        ex, ey, ie = exs[j, v], eys[j, v], inv_e[j, v]
        _, gx, gy = segment_offset(ax, ay, vx, vy, ex, ey, ie)  # end point a to edge v
        da = gx * gx + gy * gy
        _, gx, gy = segment_offset(bx, by, vx, vy, ex, ey, ie)  # end point b to edge v
        db = gx * gx + gy * gy
        _, gx, gy = segment_offset(vx, vy, ax, ay, dx, dy, inv_l2)  # vertex v to the segment
        d2min = min(d2min, min(min(da, db), gx * gx + gy * gy))
        nx, ny = nxs[j, v], nys[j, v]
        shift = nx * sx + ny * sy
        pa, pb = nx * ax + ny * ay, nx * bx + ny * by
        lo, hi = min(pa, pb), max(pa, pb)
        over_e = min(over_e, min((pmaxs[j, v] + shift) - lo, hi - (pmins[j, v] + shift)))
        wx, wy = vx - ax, vy - ay
        side = (wy * dx - wx * dy) * sqrt_inv_l2
        side_max = max(side_max, side)
        side_min = min(side_min, side)
    over = over_e
    if inv_l2 < SEGMENT_AXIS_INV_LEN2:
        over = min(over_e, min(side_max, -side_min))
    check = ((ax + ay) + (dx + dy)) + (sx + sy)  # min and max drop a NaN: catch it here
    if not check - check == 0.0:
        return np.nan
    return -over if over > 0 else math.sqrt(d2min)


@_inline
def segment_polygon_sat(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, sat):
    """:func:`segment_polygon` with the polygons' data as the one tuple ``sat``."""
    vxs, vys, exs, eys, inv_e, nxs, nys, pmins, pmaxs = sat
    return segment_polygon(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, vxs, vys, exs, eys,
                           inv_e, nxs, nys, pmins, pmaxs)  # fmt: skip


@_inline
def polygon_witness(j, ax, ay, dx, dy, inv_l2, sx, sy, sat):
    """``(px, py, nx, ny)``: the witness on the segment ``a -> a + d`` and the unit normal from
    polygon ``j`` moved by ``(sx, sy)`` when they are apart: the first least of the 3V candidates
    of :func:`segment_polygon` (end point a to each edge, end point b to each edge, each vertex to
    the segment), :func:`elastic.geometry.polygon_distance.polygon_witness_xy`; the normal is
    ``(p - o) / |p - o|`` (zero when they touch)."""
    vxs, vys, exs, eys, inv_e = sat[0], sat[1], sat[2], sat[3], sat[4]
    bx, by = ax + dx, ay + dy
    best = np.inf
    plx = ply = pox = poy = 0.0
    for which in range(3):
        for v in range(vxs.shape[1]):
            vx, vy = vxs[j, v] + sx, vys[j, v] + sy
            if which < 2:  # an end point to edge v
                px, py = (ax, ay) if which == 0 else (bx, by)
                ex, ey = exs[j, v], eys[j, v]
                t, gx, gy = segment_offset(px, py, vx, vy, ex, ey, inv_e[j, v])
                ox, oy = vx + t * ex, vy + t * ey
            else:  # vertex v to the segment
                s, gx, gy = segment_offset(vx, vy, ax, ay, dx, dy, inv_l2)
                px, py = ax + s * dx, ay + s * dy
                ox, oy = vx, vy
            d2 = gx * gx + gy * gy
            if d2 < best:
                best, plx, ply, pox, poy = d2, px, py, ox, oy
    gx, gy = plx - pox, ply - poy
    d = math.sqrt(gx * gx + gy * gy)
    if not d > 0:
        d = 1.0
    return plx, ply, gx / d, gy / d


@_njit
def prepare_sat(verts):
    """The polygons' separating-axis data ``sat`` from their padded counter-clockwise vertices
    ``(Mp, V, 2)``: :func:`elastic.geometry.polygon_distance.polygon_axes` (a zero-length,
    padding, edge has ``inv_elen2 = 0`` and repeats axis 0)."""
    mp, nv = verts.shape[0], verts.shape[1]
    vx, vy = np.empty((mp, nv)), np.empty((mp, nv))
    ex, ey, inv_e = np.empty((mp, nv)), np.empty((mp, nv)), np.empty((mp, nv))
    nx, ny = np.empty((mp, nv)), np.empty((mp, nv))
    pmin, pmax = np.empty((mp, nv)), np.empty((mp, nv))
    for j in range(mp):
        for v in range(nv):
            w = (v + 1) % nv
            vx[j, v], vy[j, v] = verts[j, v, 0], verts[j, v, 1]
            ex[j, v], ey[j, v] = verts[j, w, 0] - verts[j, v, 0], verts[j, w, 1] - verts[j, v, 1]
            length = math.hypot(ex[j, v], ey[j, v])
            big = max(length, 1e-300)
            nx[j, v], ny[j, v] = ey[j, v] / big, -ex[j, v] / big  # outward (CCW)
            inv_e[j, v] = 0.0
            if length > 1e-12:
                inv_e[j, v] = 1.0 / max(length * length, 1e-300)
            elif v > 0:
                nx[j, v], ny[j, v] = nx[j, 0], ny[j, 0]
        for a in range(nv):
            lo, hi = np.inf, -np.inf
            for v in range(nv):
                p = nx[j, a] * vx[j, v] + ny[j, a] * vy[j, v]
                lo, hi = min(lo, p), max(hi, p)
            pmin[j, a], pmax[j, a] = lo, hi
    return vx, vy, ex, ey, inv_e, nx, ny, pmin, pmax
