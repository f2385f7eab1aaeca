"""Compiled arm-to-obstacle clearance (numba; see :mod:`elastic.jit`): one call per batch.

The arithmetic of :meth:`elastic.geometry.clearance.ClearanceKernel.per_obstacle` (its numpy
reference :mod:`elastic.geometry.clearance_reference`) operation for operation, written as loops
over configurations, links and obstacles instead of broadcast numpy expressions: link k from
``a_k`` along ``e_k = l_k (cos theta_k, sin theta_k)``; a disc's distance ``|c - a - s e| - r -
r_k`` with ``s = clip(((c - a) . e) / l^2, 0, 1)``, a polygon's by separating axes, both by the
inlined helpers of :mod:`elastic.geometry.distance_kernels`; a polygon is measured only where its
bounding disc is within ``exact_below``. The witnesses and the strip's repulsion are
:mod:`elastic.geometry.clearance_witness_kernels`. The kernels take finite inputs (the caller
routes scenes with a non-finite value to the numpy reference, whose NaN handling they do not
repeat).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon_sat

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def link_vectors(q, lengths, base, ar, ai, er, ei):
    """Fill ``a_k`` and ``e_k`` (real and imaginary parts) of configuration ``q (n,)``; ``a_0``
    is ``base (2,)``."""
    theta = 0.0
    sr = 0.0
    si = 0.0
    for k in range(q.shape[0]):
        theta = q[k] if k == 0 else theta + q[k]
        er[k] = math.cos(theta) * lengths[k]
        ei[k] = math.sin(theta) * lengths[k]
        sr = er[k] if k == 0 else sr + er[k]
        si = ei[k] if k == 0 else si + ei[k]
        ar[k] = sr - er[k]
        ai[k] = si - ei[k]
        if base[0] != 0.0 or base[1] != 0.0:
            ar[k] += base[0]
            ai[k] += base[1]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def path_shift(times, offsets, rates, j, t):
    """Obstacle ``j``'s displacement ``t`` s after the snapshot, ``d_k + w_k (t - t_k)`` of its
    path table (:func:`elastic.geometry.paths.displacement`; ``t v`` for a one-knot table)."""
    if times.shape[1] == 1:
        return t * rates[j, 0, 0], t * rates[j, 0, 1]
    k = 0
    for i in range(1, times.shape[1]):
        if times[j, i] <= t:
            k = i
    h = t - times[j, k]
    return offsets[j, k, 0] + rates[j, k, 0] * h, offsets[j, k, 1] + rates[j, k, 1] * h


@_njit
def inverse_lengths(lengths):
    """``(1 / l_k^2, 1 / l_k)`` each ``(n,)``: what the distance helpers take per link."""
    inv_len2 = np.empty(lengths.shape[0])
    sqrt_inv = np.empty(lengths.shape[0])
    for k in range(lengths.shape[0]):
        inv_len2[k] = 1.0 / (lengths[k] * lengths[k])
        sqrt_inv[k] = math.sqrt(inv_len2[k])
    return inv_len2, sqrt_inv


@_njit
def capsules_disc(cr, ci, radius, ar, ai, er, ei, inv_len2, radii):
    """``min_k |c - a_k - s e_k| - r - r_k`` (``radii`` the links' radii)."""
    best = np.inf
    for k in range(ar.shape[0]):
        d = point_segment(cr, ci, ar[k], ai[k], er[k], ei[k], inv_len2[k])[0]
        best = min(best, (d - radius) - radii[k])
    return best


@_njit
def capsules_polygon(j, sx, sy, ar, ai, er, ei, inv_len2, sqrt_inv, sat, radii):
    """Least signed distance from the link capsules (radii ``radii``) to polygon ``j`` moved
    by ``(sx, sy)``."""
    best = np.inf
    for k in range(ar.shape[0]):
        d = segment_polygon_sat(j, ar[k], ai[k], er[k], ei[k], inv_len2[k], sqrt_inv[k], sx, sy,
                                sat)  # fmt: skip
        best = min(best, d - radii[k])
    return best


@_njit
def per_obstacle(q, dt, lengths, base, radii, exact_below, circles, polygons, sat, out):
    """``out (K, M)``: the signed clearance of each configuration ``q (K, n)`` at time offset
    ``dt (K,)`` (s) to each obstacle, as ``ClearanceKernel.per_obstacle``.

    ``circles = (index, centre, velocity, radius, path times, path offsets, path rates)``,
    ``polygons = (index, bound centre, velocity, bound radius, path tables)`` (``(M_f,)``,
    ``(M_f, 2)``, ``(M_f, 2)``, ``(M_f,)``, ``(M_f, K)``, ``(M_f, K, 2)``, ``(M_f, K, 2)``:
    :class:`elastic.geometry.packed.PackedScene`; prediction by :func:`path_shift`), ``sat`` the
    polygons' separating-axis data ``(vx, vy, ex, ey, inv_elen2, nx, ny, pmin, pmax)`` each
    ``(Mp, V)``; ``base (2,)`` joint 0's position, ``radii (n,)`` the links' radii.
    """
    n = q.shape[1]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    inv_len2, sqrt_inv = inverse_lengths(lengths)
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    c_r = circles[3]
    for row in range(q.shape[0]):
        link_vectors(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            out[row, c_idx[j]] = capsules_disc(cr, ci, c_r[j], ar, ai, er, ei, inv_len2, radii)
        if p_idx.shape[0] == 0:
            continue
        near = False
        for j in range(p_idx.shape[0]):
            sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
            cr, ci = p_xy[j, 0] + sx, p_xy[j, 1] + sy
            d = capsules_disc(cr, ci, p_r[j], ar, ai, er, ei, inv_len2, radii)
            out[row, p_idx[j]] = d
            near = near or d <= exact_below
        if near:
            for j in range(p_idx.shape[0]):
                sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
                d = capsules_polygon(j, sx, sy, ar, ai, er, ei, inv_len2, sqrt_inv, sat, radii)
                out[row, p_idx[j]] = d
