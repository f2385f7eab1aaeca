"""Compiled witnesses and repulsion of the arm's links (numba; see :mod:`elastic.jit`).

:func:`witnesses` is :meth:`elastic.geometry.clearance.ClearanceKernel.witnesses` and
:func:`repulsion` the strip's repulsion of :meth:`~elastic.geometry.clearance.ClearanceKernel.\
repulsion` (Brock & Khatib 2002, eq. 2, with Khatib's 1986 linear law ``F = k_r (d0 - d) n``
at each pair's witness point, summed into joint torques ``Gamma_k = sum_{i >= k} (p - o_k) x
F``) as loops over configurations, links and obstacles, the distances of
:mod:`elastic.geometry.clearance_kernels` and the witnesses of
:mod:`elastic.geometry.distance_kernels`: a disc's ``p = a + s e`` and ``n = (p - c) / |p -
c|``, a polygon's first least candidate pair when apart
(:func:`~elastic.geometry.distance_kernels.polygon_witness`). The pairs a centreline touches (a
disc centre on it, a polygon overlapping it) are left to the numpy reference. Finite inputs only,
as there.
"""

from __future__ import annotations

import numba
import numpy as np

from elastic.geometry.clearance_kernels import inverse_lengths, link_vectors, path_shift
from elastic.geometry.distance_kernels import point_segment, polygon_witness, segment_polygon_sat

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@_njit
def witnesses(q, dt, lengths, base, radii, within, circles, polygons, sat, rr, out):
    """Distances and witnesses of every link of ``q (K, n)`` to every obstacle at ``dt (K,)``,
    as ``ClearanceKernel.witnesses``: ``out = (distance, point, normal, origin, inside)``,
    ``(K, n, M)`` float, complex, complex, ``(K, n)`` complex, and ``inside (K, n, Mp)``
    marking the polygon pairs whose centreline touches the polygon (their witnesses are left to
    the caller).

    ``rr (n, Mc)`` is the circles' radii plus each link's radius; the other arguments as
    :func:`elastic.geometry.clearance_kernels.per_obstacle`. Returns whether some circle centre
    lies on a centreline (the caller then redoes the circles' normals as the reference does).
    """
    dist, point, normal, origin, inside = out
    n = q.shape[1]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    inv_len2, sqrt_inv = inverse_lengths(lengths)
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    on_line = False
    for row in range(q.shape[0]):
        link_vectors(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        for k in range(n):
            origin[row, k] = complex(ar[k], ai[k])
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            col = c_idx[j]
            for k in range(n):
                d, _, gx, gy = point_segment(cr, ci, ar[k], ai[k], er[k], ei[k], inv_len2[k])
                on_line = on_line or d < 1e-12
                dist[row, k, col] = d - rr[k, j]
                point[row, k, col] = complex(cr + gx, ci + gy)
                normal[row, k, col] = complex(gx / d, gy / d)
        if p_idx.shape[0] == 0:
            continue
        near = False
        for j in range(p_idx.shape[0]):
            sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
            cr, ci = p_xy[j, 0] + sx, p_xy[j, 1] + sy
            col = p_idx[j]
            for k in range(n):
                d = point_segment(cr, ci, ar[k], ai[k], er[k], ei[k], inv_len2[k])[0]
                d = (d - p_r[j]) - radii[k]  # the bounding disc's
                dist[row, k, col] = d
                near = near or d < within
        for j in range(p_idx.shape[0]):
            col = p_idx[j]
            sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
            for k in range(n):
                cap = dist[row, k, col]  # the capsule's distance (its bounding disc's if far)
                if near:
                    cap = segment_polygon_sat(j, ar[k], ai[k], er[k], ei[k], inv_len2[k],
                                              sqrt_inv[k], sx, sy, sat) - radii[k]  # fmt: skip
                dist[row, k, col] = cap
                point[row, k, col] = normal[row, k, col] = 0.0
                inside[row, k, j] = False
                if cap < within:
                    if cap + radii[k] <= 1e-12:
                        inside[row, k, j] = True
                    else:
                        px, py, nx, ny = polygon_witness(j, ar[k], ai[k], er[k], ei[k],
                                                         inv_len2[k], sx, sy, sat)  # fmt: skip
                        point[row, k, col] = complex(px, py)
                        normal[row, k, col] = complex(nx, ny)
    return on_line


@_njit
def repulsion(q, dt, lengths, base, radii, d0, k_r, circles, polygons, sat, rr, clear, ext, rare):
    """Each configuration's clearance and the strip's repulsion, witnesses not kept.

    For ``q (K, n)`` at ``dt (K,)``: ``clear (K,)`` the least distance of
    ``ClearanceKernel.witnesses(q, dt, within=d0)`` and ``ext (K, n)`` what
    ``elastic.strip.forces.external_torques_witnesses`` makes of them, ``Gamma_k = T_k - o_k x P_k``
    with ``F = k_r max(d0 - d, 0) n`` summed over the pairs of links ``i >= k``. ``rare (K,)``
    marks the configurations with a pair the reference must do (a disc centre or a polygon on a
    centreline within ``d0``); their ``ext`` is not filled. Returns whether some distance is
    below ``d0`` (else the reference's torques are None).
    """
    scratch = repulsion_scratch(lengths, polygons[0].shape[0])
    return repulsion_into(q, dt, lengths, base, radii, d0, k_r, circles, polygons, sat, rr, clear,
                          ext, rare, scratch)  # fmt: skip


@_njit
def repulsion_scratch(lengths, mp):
    """The work arrays of :func:`repulsion_into` for ``n`` links and ``mp`` polygons: the link
    vectors, ``(1 / l_k^2, 1 / l_k)``, the torque and force sums ``(n,)`` and ``bound (n, mp)``."""
    n = lengths.shape[0]
    inv_len2, sqrt_inv = inverse_lengths(lengths)
    return (np.empty(n), np.empty(n), np.empty(n), np.empty(n), inv_len2, sqrt_inv, np.empty(n),
            np.empty(n), np.empty(n), np.empty((n, mp)))  # fmt: skip


@_inline  # a call passing its thirty-odd arrays costs more in reference counts than one row
def repulsion_into(q, dt, lengths, base, radii, d0, k_r, circles, polygons, sat, rr, clear, ext,
                   rare, scratch):  # fmt: skip
    """:func:`repulsion` with its work arrays ``scratch`` (:func:`repulsion_scratch` of the same
    ``lengths`` and polygon count) given: for a caller that repeats it many times."""
    n = q.shape[1]
    ar, ai, er, ei, inv_len2, sqrt_inv, tq, fr, fi, bound = scratch
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    mp = p_idx.shape[0]
    close = False
    for row in range(q.shape[0]):
        link_vectors(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        best = np.inf
        rare[row] = False
        for k in range(n):
            tq[k] = fr[k] = fi[k] = 0.0
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            for k in range(n):
                d, _, gx, gy = point_segment(cr, ci, ar[k], ai[k], er[k], ei[k], inv_len2[k])
                dist = d - rr[k, j]
                best = min(best, dist)
                if dist < d0:
                    if d < 1e-12:
                        rare[row] = True
                        continue
                    mag = k_r * (d0 - dist)
                    _add(k, cr + gx, ci + gy, mag * (gx / d), mag * (gy / d), tq, fr, fi)
        if mp:
            near = False
            for j in range(mp):
                sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
                cr, ci = p_xy[j, 0] + sx, p_xy[j, 1] + sy
                for k in range(n):
                    d = point_segment(cr, ci, ar[k], ai[k], er[k], ei[k], inv_len2[k])[0]
                    d = (d - p_r[j]) - radii[k]  # the bounding disc's
                    bound[k, j] = d
                    near = near or d < d0
            for j in range(mp):
                sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
                for k in range(n):
                    dist = bound[k, j]
                    if near:
                        dist = segment_polygon_sat(j, ar[k], ai[k], er[k], ei[k], inv_len2[k],
                                                   sqrt_inv[k], sx, sy, sat) - radii[k]  # fmt: skip
                    best = min(best, dist)
                    if dist < d0:
                        if dist + radii[k] <= 1e-12:
                            rare[row] = True
                            continue
                        px, py, nx, ny = polygon_witness(j, ar[k], ai[k], er[k], ei[k],
                                                         inv_len2[k], sx, sy, sat)  # fmt: skip
                        mag = k_r * (d0 - dist)
                        _add(k, px, py, mag * nx, mag * ny, tq, fr, fi)
        clear[row] = best
        close = close or best < d0
        t_sum = p_r_sum = p_i_sum = 0.0
        for k in range(n - 1, -1, -1):  # suffix sums over links i >= k
            t_sum += tq[k]
            p_r_sum += fr[k]
            p_i_sum += fi[k]
            ext[row, k] = t_sum - (ar[k] * p_i_sum - ai[k] * p_r_sum)
    return close


@_inline  # called per (link, obstacle) pair: a call would cost more than its body
def _add(k, px, py, fx, fy, tq, fr, fi):
    """Add the force ``(fx, fy)`` at ``(px, py)`` on link k: its moment ``p x F`` and itself."""
    tq[k] += px * fy - py * fx
    fr[k] += fx
    fi[k] += fy
