"""Compiled segment certificates for any arm (numba; see :mod:`elastic.jit`): the clearance of a
configuration, the bisection of :func:`elastic.planners.segments.segments_free` and the greedy
shortcut of :func:`elastic.planners.segments.shortcut_reference`.

A configuration's clearance is :meth:`elastic.geometry.clearance.ClearanceKernel.clearance`'s
arithmetic operation for operation (so the verdicts are the reference's): link k runs from
``a_k = (e_0 + ... + e_k) - e_k + base`` along ``e_k = l_k (cos theta_k, sin theta_k)``,
``theta_k = q_0 + ... + q_k``; a disc's distance is ``|c - a - s e| - r``, ``s = clip((c - a) . e
/ l^2, 0, 1)``, a polygon's the separating-axis distance
(:func:`elastic.geometry.distance_kernels.segment_polygon_sat`); each link's radius is subtracted. A
segment is certified by the bubble bound ``sum_k R_k |dq_k| < rho_a + rho_b`` (Quinlan & Khatib
1993) and depth-first bisection (the reference's verdict, which does not depend on the order).

``geo`` is :func:`elastic.planners.segments.kernel_geometry`'s tuple: ``(lengths (n,), link radii
(n,), base (2,), disc centres (Mc, 2), disc radii (Mc,), sat)``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon_sat

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division
_inline = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")

STACK = 64
"""Bisection pieces pending at once (``max_depth + 1`` suffice, depth first)."""


def clearance(q, lengths, radii, base, centers, cradii, sat):
    """Clearance (length units) of configuration ``q (n,)`` to the discs and the polygons of
    ``sat``: ``ClearanceKernel.clearance`` (module docstring)."""
    theta, sr, si = 0.0, 0.0, 0.0
    shifted = base[0] != 0.0 or base[1] != 0.0
    best = np.inf
    for k in range(q.shape[0]):
        theta = q[k] if k == 0 else theta + q[k]
        length = lengths[k]
        ex, ey = math.cos(theta) * length, math.sin(theta) * length
        sr = ex if k == 0 else sr + ex
        si = ey if k == 0 else si + ey
        ax, ay = sr - ex, si - ey
        if shifted:
            ax, ay = ax + base[0], ay + base[1]
        inv = 1.0 / (length * length)
        link = np.inf
        for j in range(cradii.shape[0]):
            d = point_segment(centers[j, 0], centers[j, 1], ax, ay, ex, ey, inv)[0]
            link = min(link, d - cradii[j])
        root = math.sqrt(inv)
        for j in range(sat[0].shape[0]):
            link = min(link, segment_polygon_sat(j, ax, ay, ex, ey, inv, root, 0.0, 0.0, sat))
        best = min(best, link - radii[k])
    return best


clearance_inline = _inline(clearance)  # for the bisection inlined into the grid search
clearance = _njit(clearance)


def segment_free(qa, qb, ra, rb, reach, geo, margin, max_depth, stack, qm):
    """The verdict of ``segments_free`` on one segment ``qa -> qb`` (``(n,)``, rad) with the
    ends' clearance less the margin ``ra``, ``rb``; scratch ``stack (STACK, 2 n + 3)`` (rows:
    piece start, end, its ends' rho, its depth) and ``qm (n,)``."""
    lengths, radii, base, centers, cradii, sat = geo
    n = qa.shape[0]
    if not (ra > 0.0 and rb > 0.0):
        return False
    for k in range(n):
        stack[0, k], stack[0, n + k] = qa[k], qb[k]
    stack[0, 2 * n], stack[0, 2 * n + 1], stack[0, 2 * n + 2] = ra, rb, 0.0
    top = 1
    while top:  # stack[j] = (piece start (n,), end (n,), their rho, depth); no row views
        top -= 1
        bound = 0.0
        for k in range(n):
            bound += abs(stack[top, n + k] - stack[top, k]) * reach[k]
        r_a, r_b, depth = stack[top, 2 * n], stack[top, 2 * n + 1], stack[top, 2 * n + 2]
        if bound < r_a + r_b:
            continue
        if depth >= max_depth:
            return False
        for k in range(n):
            qm[k] = 0.5 * (stack[top, k] + stack[top, n + k])
        rm = clearance_inline(qm, lengths, radii, base, centers, cradii, sat) - margin
        if not rm > 0.0:
            return False
        for k in range(n):  # the piece's second half above its first
            stack[top + 1, k], stack[top + 1, n + k] = qm[k], stack[top, n + k]
            stack[top, n + k] = qm[k]
        stack[top + 1, 2 * n], stack[top + 1, 2 * n + 1] = rm, r_b
        stack[top + 1, 2 * n + 2] = depth + 1.0
        stack[top, 2 * n + 1], stack[top, 2 * n + 2] = rm, depth + 1.0
        top += 2
    return True


# Twice: a plain kernel, and inlined into the grid search (a call passing arrays costs atomic
# reference-count updates per array, more than the arithmetic of a cached edge verdict).
segment_free_inline = _inline(segment_free)
segment_free = _njit(segment_free)


@_njit
def segments_free(qa, qb, ra, rb, reach, geo, margin, max_depth):
    """``(K,)`` bool: :func:`segment_free` of each segment ``qa[j] -> qb[j]`` (``(K, n)``)."""
    out = np.empty(qa.shape[0], dtype=np.bool_)
    stack = np.empty((STACK, 2 * qa.shape[1] + 3))
    qm = np.empty(qa.shape[1])
    for j in range(qa.shape[0]):
        out[j] = segment_free(qa[j], qb[j], ra[j], rb[j], reach, geo, margin, max_depth, stack, qm)
    return out


@_njit
def configs_rho(q, geo, margin):
    """``(K,)`` clearance minus ``margin`` of configurations ``q (K, n)``."""
    lengths, radii, base, centers, cradii, sat = geo
    out = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        out[j] = clearance(q[j], lengths, radii, base, centers, cradii, sat) - margin
    return out


@_njit
def shortcut(rows, rho, reach, geo, margin, n_cand, max_depth):
    """Row indices ``(M,)`` kept by :func:`elastic.planners.segments.shortcut_reference` on
    ``rows (K, n)`` with clearances less the margin ``rho (K,)``: from row i, the candidates
    ``rint(linspace(i + 1, K - 1, n_cand))`` above ``i + 1`` (numpy's linspace arithmetic: ``k
    * step + start``, the last exactly ``K - 1``), the farthest certified one wins (tried from
    the farthest down), else ``i + 1``."""
    last = rows.shape[0] - 1
    out = np.empty(rows.shape[0], dtype=np.int64)
    out[0] = 0
    m, i = 1, 0
    stack = np.empty((STACK, 2 * rows.shape[1] + 3))
    qm = np.empty(rows.shape[1])
    div = n_cand - 1
    while i < last:
        start, stop = float(i + 1), float(last)
        delta = stop - start
        step = delta / div
        nxt, prev = i + 1, -1
        for k in range(n_cand - 1, -1, -1):
            if k == div:
                y = stop
            elif step == 0.0:
                y = k / div * delta + start
            else:
                y = k * step + start
            c = int(np.rint(y))
            if c <= i + 1:
                break  # the values fall with k
            if c == prev:
                continue
            prev = c
            if segment_free(rows[i], rows[c], rho[i], rho[c], reach, geo, margin, max_depth,
                            stack, qm):  # fmt: skip
                nxt = c
                break
        out[m] = nxt
        m += 1
        i = nxt
    return out[:m]
