"""Compiled self-distance and self-repulsion (numba; see :mod:`elastic.jit`).

The arithmetic of :func:`elastic.geometry.self_collision.pair_distances` and
:func:`elastic.geometry.self_collision.self_repulsion` (the numpy reference, which the tests
compare them with) as loops over configurations and link pairs, each end point to the other
segment by the one point-segment distance
(:func:`elastic.geometry.distance_kernels.point_segment`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import inv_length2, point_segment

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def _joints(q, base, lengths, ox, oy):
    """Fill the joint positions ``o_0 .. o_n`` of configuration ``q (n,)``."""
    theta = 0.0
    ox[0], oy[0] = base[0], base[1]
    for k in range(q.shape[0]):
        theta += q[k]
        ox[k + 1] = ox[k] + lengths[k] * math.cos(theta)
        oy[k + 1] = oy[k] + lengths[k] * math.sin(theta)


@_njit
def _pair(ox, oy, i, j):
    """``(centreline distance, px, py, qx, qy)`` of links i and j: p on link j, q on link i;
    0 and q = p when the centrelines cross."""
    aix, aiy, dix, diy = ox[i], oy[i], ox[i + 1] - ox[i], oy[i + 1] - oy[i]
    ajx, ajy, djx, djy = ox[j], oy[j], ox[j + 1] - ox[j], oy[j + 1] - oy[j]
    best, px, py, qx, qy = np.inf, 0.0, 0.0, 0.0, 0.0
    inv_i, inv_j = inv_length2(dix, diy), inv_length2(djx, djy)
    for end in range(2):
        ex, ey = ajx + end * djx, ajy + end * djy
        d, s, _, _ = point_segment(ex, ey, aix, aiy, dix, diy, inv_i)
        if d < best:
            best, px, py, qx, qy = d, ex, ey, aix + s * dix, aiy + s * diy
    for end in range(2):
        ex, ey = aix + end * dix, aiy + end * diy
        d, s, _, _ = point_segment(ex, ey, ajx, ajy, djx, djy, inv_j)
        if d < best:
            best, px, py, qx, qy = d, ajx + s * djx, ajy + s * djy, ex, ey
    c1 = djx * (aiy - ajy) - djy * (aix - ajx)
    c2 = djx * (aiy + diy - ajy) - djy * (aix + dix - ajx)
    c3 = dix * (ajy - aiy) - diy * (ajx - aix)
    c4 = dix * (ajy + djy - aiy) - diy * (ajx + djx - aix)
    if c1 * c2 < 0 and c3 * c4 < 0:
        best, qx, qy = 0.0, px, py
    return best, px, py, qx, qy


@_njit
def self_clearance(q, base, lengths, radii, pairs, out):
    """``out (K,)``: the least surface distance over ``pairs (P, 2)`` of each ``q (K, n)``."""
    n = q.shape[1]
    ox, oy = np.empty(n + 1), np.empty(n + 1)
    for row in range(q.shape[0]):
        _joints(q[row], base, lengths, ox, oy)
        best = np.inf
        for p in range(pairs.shape[0]):
            i, j = pairs[p, 0], pairs[p, 1]
            d = _pair(ox, oy, i, j)[0]
            best = min(best, d - radii[i] - radii[j])
        out[row] = best


@_njit
def self_repulsion(q, base, lengths, radii, pairs, d0, k_r, clear, ext):
    """``clear (K,)`` as :func:`self_clearance`; adds to ``ext (K, n)`` the torques
    ``(p - o_k) x F`` on joints ``i < k <= j`` of every pair within ``d0``,
    ``F = k_r (d0 - s) (p - p') / |p - p'|``. Returns whether some pair is within ``d0``."""
    n = q.shape[1]
    ox, oy = np.empty(n + 1), np.empty(n + 1)
    close = False
    for row in range(q.shape[0]):
        _joints(q[row], base, lengths, ox, oy)
        best = np.inf
        for p in range(pairs.shape[0]):
            i, j = pairs[p, 0], pairs[p, 1]
            d, px, py, qx, qy = _pair(ox, oy, i, j)
            s = d - radii[i] - radii[j]
            best = min(best, s)
            if not s < d0:
                continue
            close = True
            gx, gy = px - qx, py - qy
            norm = math.hypot(gx, gy)
            if not norm > 0:
                continue
            mag = k_r * (d0 - s) / norm
            fx, fy = mag * gx, mag * gy
            for k in range(i + 1, j + 1):
                ext[row, k] += (px - ox[k]) * fy - (py - oy[k]) * fx
        clear[row] = best
    return close
