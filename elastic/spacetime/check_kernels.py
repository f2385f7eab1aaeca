"""Compiled continuation check (numba; see :mod:`elastic.jit`): one call per motion.

The arithmetic of :func:`elastic.spacetime.check.check_reference` as loops: the rows' margins
(:func:`elastic.spacetime.margin.column_margins`: the compiled per-obstacle clearance of
:mod:`elastic.geometry.clearance_kernels` and self-distance of
:mod:`elastic.geometry.self_collision_kernels`, minus
:func:`delta`), then every segment before the first bad row bisected depth first until each
piece passes the bound ``D + v_j Δt + δ_j(t_b) - δ_j(t_a) < m_j(a) + m_j(b)`` in every column j.
A segment's verdict does not depend on the order its pieces are visited in, so this and the
reference's breadth-first bisection find the same first uncertified segment. The kernels take
finite scenes (the caller routes others to the reference).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.clearance_kernels import per_obstacle
from elastic.geometry.self_collision_kernels import self_clearance

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def delta(eps, fv, ha, t):
    """``eps + min(fv t, ha t²)`` for ``t > 0``, else ``eps`` (NaN propagates), as
    :func:`elastic.spacetime.margin.delta_of`."""
    if not t > 0:
        return eps + 0.0
    g = fv * t
    a = ha * t * t
    if a != a or a < g:
        g = a
    return eps + g


@_njit
def margins(q, t, geo, eps, fv, ha, lower, upper, out):
    """``out (K, M + 1)``: the column margins of ``q (K, n)`` at times ``t (K,)`` (the
    obstacles' ``d_j - δ_j(t)``, then the self-distance, ``-inf`` outside the limits)."""
    lengths, base, radii, circles, polygons, sat, pairs = geo
    rows, n = q.shape
    m = out.shape[1] - 1
    dist = np.empty((rows, m))
    per_obstacle(q, t, lengths, base, radii, np.inf, circles, polygons, sat, dist)
    own = np.full(rows, np.inf)
    if pairs.shape[0]:
        self_clearance(q, base, lengths, radii, pairs, own)
    for r in range(rows):
        for j in range(m):
            out[r, j] = dist[r, j] - delta(eps[j], fv[j], ha[j], t[r])
        inside = True
        for i in range(n):
            inside = inside and lower[i] <= q[r, i] <= upper[i]
        value = own[r] if inside else -np.inf
        out[r, m] = value - delta(eps[m], fv[m], ha[m], t[r])


@_njit
def _passes(ta, tb, qa, qb, ma, mb, reach, speed, eps, fv, ha):
    """The piece ``(ta, qa) -> (tb, qb)`` passes the bound in every column (NaN fails)."""
    d = 0.0
    for i in range(qa.shape[0]):
        d += reach[i] * abs(qb[i] - qa[i])
    for j in range(ma.shape[0]):
        grow = delta(eps[j], fv[j], ha[j], tb) - delta(eps[j], fv[j], ha[j], ta)
        need = d + speed[j] * (tb - ta) + grow
        if not need < ma[j] + mb[j]:
            return False
    return True


@_njit
def _segment(ta, tb, qa, qb, ma, mb, geo, reach, speed, eps, fv, ha, lower, upper, max_depth,
             work):  # fmt: skip
    """Segment ``a -> b`` certified by depth-first bisection (up to ``max_depth`` levels);
    ``work = (stack (max_depth + 2, 3 + 2 n + 2 C), qm (1, n), tm (1,), mm (1, C))``."""
    n, c = qa.shape[0], ma.shape[0]
    stack, qm, tm, mm = work
    row = stack[0]
    row[0], row[1], row[2] = ta, tb, 0.0
    row[3 : 3 + n], row[3 + n : 3 + 2 * n] = qa, qb
    row[3 + 2 * n : 3 + 2 * n + c], row[3 + 2 * n + c :] = ma, mb
    top = 1
    while top:
        top -= 1
        row = stack[top]
        p_qa, p_qb = row[3 : 3 + n], row[3 + n : 3 + 2 * n]
        p_ma, p_mb = row[3 + 2 * n : 3 + 2 * n + c], row[3 + 2 * n + c :]
        if _passes(row[0], row[1], p_qa, p_qb, p_ma, p_mb, reach, speed, eps, fv, ha):
            continue
        depth = row[2]
        if depth >= max_depth:
            return False
        for i in range(n):
            qm[0, i] = 0.5 * (p_qa[i] + p_qb[i])
        tm[0] = 0.5 * (row[0] + row[1])
        margins(qm, tm, geo, eps, fv, ha, lower, upper, mm)
        for j in range(c):
            if not mm[0, j] > 0.0:
                return False
        hi = stack[top + 1]
        hi[:] = row
        hi[0], hi[2] = tm[0], depth + 1.0  # (tm, tb): qa and ma replaced by the midpoint's
        hi[3 : 3 + n] = qm[0]
        hi[3 + 2 * n : 3 + 2 * n + c] = mm[0]
        row[1], row[2] = tm[0], depth + 1.0  # (ta, tm): qb and mb replaced
        row[3 + n : 3 + 2 * n] = qm[0]
        row[3 + 2 * n + c :] = mm[0]
        top += 2
    return True


@_njit
def check(times, q, geo, reach, speed, eps, fv, ha, lower, upper, max_depth):
    """``(ok, first_bad_time, min_margin)`` of the motion ``times (K,)``, ``q (K, n)``
    (:func:`elastic.spacetime.check.certify_continuation`); ``geo`` the arm's and scene's
    arrays, ``speed, eps, fv, ha (M + 1,)`` the columns' speed bounds and margin terms."""
    rows = q.shape[0]
    c = eps.shape[0]
    cols = np.empty((rows, c))
    margins(q, times, geo, eps, fv, ha, lower, upper, cols)
    low = np.inf
    nan = False
    first_row = rows
    for r in range(rows):
        good = True
        for j in range(c):
            v = cols[r, j]
            if v != v:
                nan = True
            elif v < low:
                low = v
            good = good and v > 0.0
        if not good and first_row == rows:
            first_row = r
    if nan:
        low = math.nan
    count = rows - 1 if first_row == rows else max(first_row - 1, 0)
    n = q.shape[1]
    work = (np.empty((max_depth + 2, 3 + 2 * n + 2 * c)), np.empty((1, n)), np.empty(1),
            np.empty((1, c)))  # fmt: skip
    for s in range(count):
        if _passes(times[s], times[s + 1], q[s], q[s + 1], cols[s], cols[s + 1], reach, speed,
                   eps, fv, ha):  # fmt: skip
            continue
        if not _segment(times[s], times[s + 1], q[s], q[s + 1], cols[s], cols[s + 1], geo,
                        reach, speed, eps, fv, ha, lower, upper, max_depth, work):  # fmt: skip
            return False, times[s], low
    if first_row < rows:
        return False, times[max(first_row - 1, 0)], low
    return True, np.inf, low


_FIRST_ROWS = 4  # verdict measures these rows first, then all the others at once


@_njit
def _measure(q, times, a, b, geo, eps, fv, ha, lower, upper, cols):
    """``cols[a:b]``: the column margins of rows ``a .. b - 1`` (copied into contiguous
    buffers: :func:`margins` at its one specialisation)."""
    n, c = q.shape[1], cols.shape[1]
    qb, tb, mb = np.empty((b - a, n)), np.empty(b - a), np.empty((b - a, c))
    for r in range(a, b):
        qb[r - a] = q[r]
        tb[r - a] = times[r]
    margins(qb, tb, geo, eps, fv, ha, lower, upper, mb)
    for r in range(a, b):
        cols[r] = mb[r - a]


@_njit
def verdict(times, q, geo, reach, speed, eps, fv, ha, lower, upper, max_depth):
    """:func:`check`'s ``ok`` and ``first_bad_time``, stopping at the first bad row or segment
    (a continuation that fails mostly fails within its first rows): the first
    ``_FIRST_ROWS`` rows are measured, then the others at once if they pass; ``min_margin`` the
    least over the rows reached (all of them when ok)."""
    rows, n = q.shape
    c = eps.shape[0]
    cols = np.empty((rows, c))
    work = (np.empty((max_depth + 2, 3 + 2 * n + 2 * c)), np.empty((1, n)), np.empty(1),
            np.empty((1, c)))  # fmt: skip
    measured = min(rows, _FIRST_ROWS)
    _measure(q, times, 0, measured, geo, eps, fv, ha, lower, upper, cols)
    low = np.inf
    nan = False
    for r in range(rows):
        if r == measured:
            _measure(q, times, measured, rows, geo, eps, fv, ha, lower, upper, cols)
            for k in range(measured, rows):  # the least over every row, as check
                for j in range(c):
                    v = cols[k, j]
                    if v != v:
                        nan = True
                    elif v < low:
                        low = v
            measured = rows
        good = True
        for j in range(c):
            v = cols[r, j]
            if r < _FIRST_ROWS:
                if v != v:
                    nan = True
                elif v < low:
                    low = v
            good = good and v > 0.0
        least = math.nan if nan else low
        if not good:  # as check: the segments before row r - 1 passed, the one into r is bad
            return False, times[max(r - 1, 0)], least
        s = r - 1
        if s >= 0 and not _passes(times[s], times[s + 1], q[s], q[s + 1], cols[s], cols[s + 1],
                                  reach, speed, eps, fv, ha):  # fmt: skip
            if not _segment(times[s], times[s + 1], q[s], q[s + 1], cols[s], cols[s + 1], geo,
                            reach, speed, eps, fv, ha, lower, upper, max_depth, work):  # fmt: skip
                return False, times[s], least
    return True, np.inf, math.nan if nan else low
