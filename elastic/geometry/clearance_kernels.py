"""Compiled arm-to-obstacle clearance (numba; see :mod:`elastic.jit`): one call per batch.

The arithmetic of :meth:`elastic.geometry.clearance.ClearanceKernel.per_obstacle` operation for
operation, written as loops over configurations, links and obstacles instead of broadcast numpy
expressions: link k from ``a_k`` along ``e_k = l_k (cos theta_k, sin theta_k)``; a disc's
distance ``|c - a - s e| - r`` with ``s = clip(((c - a) . e) / l^2, 0, 1)``; a polygon's by
separating axes (``_polygons``), measured only where its bounding disc is within
``exact_below``. The kernels take finite inputs (the caller routes scenes with a non-finite
value to the numpy reference, whose NaN handling they do not repeat).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def _links(q, lengths, base, ar, ai, er, ei):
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
def _disc(cr, ci, radius, ar, ai, er, ei, inv_len2, radii):
    """``min_k |c - a_k - s e_k| - r - r_k`` (``ClearanceKernel._circles``), ``radii`` the
    links' radii."""
    best = np.inf
    for k in range(ar.shape[0]):
        acr, aci = cr - ar[k], ci - ai[k]
        s = min(max((acr * er[k] + aci * ei[k]) * inv_len2[k], 0.0), 1.0)
        best = min(best, (math.hypot(acr - s * er[k], aci - s * ei[k]) - radius) - radii[k])
    return best


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def polygon_link(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, sat):
    """:func:`polygon_edges` with the polygons' data as one tuple."""
    vxs, vys, exs, eys, inv_e, nxs, nys, pmins, pmaxs = sat
    return polygon_edges(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, vxs, vys, exs, eys,
                         inv_e, nxs, nys, pmins, pmaxs)  # fmt: skip


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def polygon_edges(j, ax, ay, dx, dy, inv_l2, sqrt_inv_l2, sx, sy, vxs, vys, exs, eys, inv_e, nxs,
                  nys, pmins, pmaxs):  # fmt: skip
    """Signed distance from the segment ``a -> a + d`` to polygon ``j`` of ``sat`` moved by
    ``(sx, sy)`` (``ClearanceKernel._polygons`` for one link, link radius not subtracted):
    apart, the least of end points to edges and vertices to the segment; overlapping (the
    projections overlap on every edge normal and on the segment's normal), minus the least
    overlap. Inlined where it is called (its array arguments would cost reference counts)."""
    bx, by = ax + dx, ay + dy
    d2min = np.inf
    over_e = np.inf
    side_max = -np.inf
    side_min = np.inf
    for v in range(vxs.shape[1]):
        vx, vy = vxs[j, v] + sx, vys[j, v] + sy
        ex, ey, ie = exs[j, v], eys[j, v], inv_e[j, v]
        wx, wy = ax - vx, ay - vy  # to_edges(a)
        t = min(max((wx * ex + wy * ey) * ie, 0.0), 1.0)
        gx, gy = wx - t * ex, wy - t * ey
        da = gx * gx + gy * gy
        wx, wy = bx - vx, by - vy  # to_edges(b)
        t = min(max((wx * ex + wy * ey) * ie, 0.0), 1.0)
        gx, gy = wx - t * ex, wy - t * ey
        db = gx * gx + gy * gy
        wx, wy = vx - ax, vy - ay  # the vertex to the segment
        s = min(max((wx * dx + wy * dy) * inv_l2, 0.0), 1.0)
        gx, gy = wx - s * dx, wy - s * dy
        d2min = min(d2min, min(min(da, db), gx * gx + gy * gy))
        nx, ny = nxs[j, v], nys[j, v]
        shift = nx * sx + ny * sy
        pa, pb = nx * ax + ny * ay, nx * bx + ny * by
        lo, hi = min(pa, pb), max(pa, pb)
        over_e = min(over_e, min((pmaxs[j, v] + shift) - lo, hi - (pmins[j, v] + shift)))
        side = (wy * dx - wx * dy) * sqrt_inv_l2
        side_max = max(side_max, side)
        side_min = min(side_min, side)
    over = min(over_e, min(side_max, -side_min))
    return -over if over > 0 else math.sqrt(d2min)


@_njit
def _polygon(j, sx, sy, ar, ai, er, ei, inv_len2, sqrt_inv, sat, radii):
    """Least signed distance from the link capsules (radii ``radii``) to polygon ``j`` moved
    by ``(sx, sy)`` (``ClearanceKernel._polygons``)."""
    best = np.inf
    for k in range(ar.shape[0]):
        d = polygon_link(j, ar[k], ai[k], er[k], ei[k], inv_len2[k], sqrt_inv[k], sx, sy, sat)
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
    inv_len2 = np.empty(n)
    sqrt_inv = np.empty(n)
    for k in range(n):
        inv_len2[k] = 1.0 / (lengths[k] * lengths[k])
        sqrt_inv[k] = math.sqrt(inv_len2[k])
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    c_r = circles[3]
    for row in range(q.shape[0]):
        _links(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            out[row, c_idx[j]] = _disc(cr, ci, c_r[j], ar, ai, er, ei, inv_len2, radii)
        if p_idx.shape[0] == 0:
            continue
        near = False
        for j in range(p_idx.shape[0]):
            sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
            cr, ci = p_xy[j, 0] + sx, p_xy[j, 1] + sy
            d = _disc(cr, ci, p_r[j], ar, ai, er, ei, inv_len2, radii)
            out[row, p_idx[j]] = d
            near = near or d <= exact_below
        if near:
            for j in range(p_idx.shape[0]):
                sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
                d = _polygon(j, sx, sy, ar, ai, er, ei, inv_len2, sqrt_inv, sat, radii)
                out[row, p_idx[j]] = d


@_njit
def _polygon_witness(j, sx, sy, ar, ai, er, ei, sat):
    """Witness on link ``a -> a + e`` and unit normal from polygon ``j`` moved by ``(sx, sy)``
    (``ClearanceKernel._polygon_witnesses``: end points to edges, vertices to the segment, the
    first least of the 3V candidates); ``(px, py, nx, ny)``."""
    vxs, vys, exs, eys, inv_e = sat[0], sat[1], sat[2], sat[3], sat[4]
    nv = vxs.shape[1]
    ee = er * er + ei * ei
    best = np.inf
    plx = ply = pox = poy = 0.0
    for which in range(3):
        for v in range(nv):
            vx, vy = vxs[j, v] + sx, vys[j, v] + sy
            if which < 2:  # an end point to edge v
                px, py = (ar, ai) if which == 0 else (ar + er, ai + ei)
                ex, ey = exs[j, v], eys[j, v]
                t = min(max(((px - vx) * ex + (py - vy) * ey) * inv_e[j, v], 0.0), 1.0)
                ox, oy = vx + t * ex, vy + t * ey
            else:  # vertex v to the segment
                s = min(max(((vx - ar) * er + (vy - ai) * ei) / ee, 0.0), 1.0)
                px, py = ar + s * er, ai + s * ei
                ox, oy = vx, vy
            gx, gy = px - ox, py - oy
            d2 = gx * gx + gy * gy
            if d2 < best:
                best, plx, ply, pox, poy = d2, px, py, ox, oy
    gx, gy = plx - pox, ply - poy
    d = math.hypot(gx, gy)
    if not d > 0:
        d = 1.0
    return plx, ply, gx / d, gy / d


@_njit
def witnesses(q, dt, lengths, base, radii, within, circles, polygons, sat, rr, out):
    """Distances and witnesses of every link of ``q (K, n)`` to every obstacle at ``dt (K,)``,
    as ``ClearanceKernel.witnesses``: ``out = (distance, px, py, nx, ny)`` each ``(K, n, M)``
    as ``out = (distance, point, normal, origin, inside)``: ``(K, n, M)`` float, complex,
    complex, ``(K, n)`` complex, and ``inside (K, n, Mp)`` marking the polygon pairs whose
    centreline touches the polygon (their witnesses are left to the caller).

    ``rr (n, Mc)`` is the circles' radii plus each link's radius; the other arguments as
    :func:`per_obstacle`. Returns whether some circle centre lies on a centreline (the caller
    then redoes the circles' normals as the reference does).
    """
    dist, point, normal, origin, inside = out
    n = q.shape[1]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    inv_len2 = np.empty(n)
    sqrt_inv = np.empty(n)
    for k in range(n):
        inv_len2[k] = 1.0 / (lengths[k] * lengths[k])
        sqrt_inv[k] = math.sqrt(inv_len2[k])
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    on_line = False
    for row in range(q.shape[0]):
        _links(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        for k in range(n):
            origin[row, k] = complex(ar[k], ai[k])
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            col = c_idx[j]
            for k in range(n):
                acr, aci = cr - ar[k], ci - ai[k]
                s = min(max((acr * er[k] + aci * ei[k]) * inv_len2[k], 0.0), 1.0)
                gx, gy = s * er[k] - acr, s * ei[k] - aci
                d = math.hypot(gx, gy)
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
                d = _disc(cr, ci, p_r[j], ar[k : k + 1], ai[k : k + 1], er[k : k + 1],
                          ei[k : k + 1], inv_len2[k : k + 1], radii[k : k + 1])  # fmt: skip
                dist[row, k, col] = d
                near = near or d < within
        for j in range(p_idx.shape[0]):
            col = p_idx[j]
            sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
            for k in range(n):
                cap = dist[row, k, col]  # the capsule's distance (its bounding disc's if far)
                if near:
                    cap = _polygon(j, sx, sy, ar[k : k + 1], ai[k : k + 1], er[k : k + 1],
                                   ei[k : k + 1], inv_len2[k : k + 1], sqrt_inv[k : k + 1],
                                   sat, radii[k : k + 1])  # fmt: skip
                dist[row, k, col] = cap
                point[row, k, col] = normal[row, k, col] = 0.0
                inside[row, k, j] = False
                if cap < within:
                    if cap + radii[k] <= 1e-12:
                        inside[row, k, j] = True
                    else:
                        px, py, nx, ny = _polygon_witness(j, sx, sy, ar[k], ai[k], er[k], ei[k],
                                                          sat)  # fmt: skip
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
    n = q.shape[1]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    inv_len2 = np.empty(n)
    sqrt_inv = np.empty(n)
    tq = np.empty(n)
    fr = np.empty(n)
    fi = np.empty(n)
    for k in range(n):
        inv_len2[k] = 1.0 / (lengths[k] * lengths[k])
        sqrt_inv[k] = math.sqrt(inv_len2[k])
    c_idx, c_xy, c_pt, c_po, c_pw = circles[0], circles[1], circles[4], circles[5], circles[6]
    p_idx, p_xy, p_r = polygons[0], polygons[1], polygons[3]
    p_pt, p_po, p_pw = polygons[4], polygons[5], polygons[6]
    mp = p_idx.shape[0]
    bound = np.empty((n, mp))
    close = False
    for row in range(q.shape[0]):
        _links(q[row], lengths, base, ar, ai, er, ei)
        t = dt[row]
        best = np.inf
        rare[row] = False
        for k in range(n):
            tq[k] = fr[k] = fi[k] = 0.0
        for j in range(c_idx.shape[0]):
            sx, sy = path_shift(c_pt, c_po, c_pw, j, t)
            cr, ci = c_xy[j, 0] + sx, c_xy[j, 1] + sy
            for k in range(n):
                acr, aci = cr - ar[k], ci - ai[k]
                s = min(max((acr * er[k] + aci * ei[k]) * inv_len2[k], 0.0), 1.0)
                gx, gy = s * er[k] - acr, s * ei[k] - aci
                d = math.hypot(gx, gy)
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
                    d = _disc(cr, ci, p_r[j], ar[k : k + 1], ai[k : k + 1], er[k : k + 1],
                              ei[k : k + 1], inv_len2[k : k + 1], radii[k : k + 1])  # fmt: skip
                    bound[k, j] = d
                    near = near or d < d0
            for j in range(mp):
                sx, sy = path_shift(p_pt, p_po, p_pw, j, t)
                for k in range(n):
                    dist = bound[k, j]
                    if near:
                        dist = _polygon(j, sx, sy, ar[k : k + 1], ai[k : k + 1], er[k : k + 1],
                                        ei[k : k + 1], inv_len2[k : k + 1], sqrt_inv[k : k + 1],
                                        sat, radii[k : k + 1])  # fmt: skip
                    best = min(best, dist)
                    if dist < d0:
                        if dist + radii[k] <= 1e-12:
                            rare[row] = True
                            continue
                        px, py, nx, ny = _polygon_witness(j, sx, sy, ar[k], ai[k], er[k], ei[k],
                                                          sat)  # fmt: skip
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


@_njit
def _add(k, px, py, fx, fy, tq, fr, fi):
    """Add the force ``(fx, fy)`` at ``(px, py)`` on link k: its moment ``p x F`` and itself."""
    tq[k] += px * fy - py * fx
    fr[k] += fx
    fi[k] += fy


@_njit
def prepare_sat(verts):
    """The polygons' separating-axis data of ``ClearanceKernel._prepare_polygons`` from their
    padded counter-clockwise vertices ``(Mp, V, 2)``: ``(vx, vy, ex, ey, inv_elen2, nx, ny,
    pmin, pmax)`` each ``(Mp, V)``; a zero-length (padding) edge repeats axis 0."""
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
            if length > 1e-12:
                big = max(length, 1e-300)
                nx[j, v], ny[j, v] = ey[j, v] / big, -ex[j, v] / big  # outward (CCW)
                inv_e[j, v] = 1.0 / max(length * length, 1e-300)
            else:
                nx[j, v], ny[j, v] = nx[j, 0], ny[j, 0]
                inv_e[j, v] = 0.0
        for a in range(nv):
            lo, hi = np.inf, -np.inf
            for v in range(nv):
                p = nx[j, a] * vx[j, v] + ny[j, a] * vy[j, v]
                lo, hi = min(lo, p), max(hi, p)
            pmin[j, a], pmax[j, a] = lo, hi
    return vx, vy, ex, ey, inv_e, nx, ny, pmin, pmax
