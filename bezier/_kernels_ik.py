"""Compiled tracking of one end-effector curve (numba; see :mod:`elastic.jit`).

:func:`track` is :func:`bezier.ik.track` for one curve, the iterations of
:func:`bezier.ik.iterate` in loops: the same operations, and the obstacle term and clearance
from the strip's compiled repulsion
(:func:`elastic.geometry.clearance_witness_kernels.repulsion_into`, unit gain, one configuration
per call, its work arrays made once per :func:`track`). Unlike the numpy reference it stops at
the curve's first failure.

One difference: a (link, obstacle) pair whose centreline touches the obstacle (a polygon
overlapping the link, a disc's centre on it) exerts no push here (the compiled repulsion leaves
such pairs to the reference, which this kernel cannot call). Such an iterate is in collision; the
curve stops at the row it leads to, which may differ from the reference's.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bezier.ik_types import COLLIDED, HOMED, TRACKED, UNHOMED, UNREACHED
from elastic.geometry.clearance_witness_kernels import repulsion_into, repulsion_scratch

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division
# The per-row helpers are inlined: a call's reference counting of its array arguments (the scene
# alone has some thirty) cost several times their arithmetic (5link: 5.9 -> 1.5 us per row).
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


@_inline
def _ee_jac(q, lengths, base, jac, ox, oy):
    """End effector ``(x, y)`` of ``q (n,)``; fills ``jac (2, n)`` (``ox, oy (n,)`` scratch)."""
    n = q.shape[0]
    theta = 0.0
    x, y = base[0], base[1]
    for k in range(n):
        ox[k], oy[k] = x, y
        theta += q[k]
        x += lengths[k] * math.cos(theta)
        y += lengths[k] * math.sin(theta)
    for k in range(n):
        jac[0, k] = -(y - oy[k])
        jac[1, k] = x - ox[k]
    return x, y


@_inline
def _solve2(p, r, s, bx, by):
    det = p * s - r * r
    return (s * bx - r * by) / det, (p * by - r * bx) / det


@_inline
def _iterate(q, tx, ty, ref, z_obs, k_o, k_p, null, lengths, base, lim, gains, w):
    """One :func:`bezier.ik.iterate` in place on ``q (n,)``; returns ``|e|`` before it.

    ``z_obs (n,)`` is the obstacle push at ``q`` (used when ``k_o``); ``lim (4, n)`` the rows
    lower, upper, lower band, upper band; ``w`` the scratch ``(jac, dq, z, ox, oy)``.
    """
    damping, max_step, k_l, limited = gains[0], gains[1], gains[5], gains[6]
    jac, dq, z, ox, oy = w
    n = q.shape[0]
    x, y = _ee_jac(q, lengths, base, jac, ox, oy)
    ex, ey = tx - x, ty - y
    a = b = c = 0.0
    for k in range(n):
        a += jac[0, k] * jac[0, k]
        b += jac[0, k] * jac[1, k]
        c += jac[1, k] * jac[1, k]
    lam2 = damping * damping
    sx, sy = _solve2(a + lam2, b, c + lam2, ex, ey)
    big = 0.0
    for k in range(n):
        dq[k] = jac[0, k] * sx + jac[1, k] * sy
        big = max(big, abs(dq[k]))
    scale = min(1.0, max_step / max(big, 1e-300))
    big = 0.0
    for k in range(n):
        dq[k] = dq[k] * scale
        big = max(big, abs(dq[k]))
    f = 0.0
    if null:
        for k in range(n):
            zk = k_p * (ref[k] - q[k])
            if k_o:
                zk = zk + k_o * z_obs[k]
            if limited:
                zk = zk + k_l * (min(max(q[k], lim[2, k]), lim[3, k]) - q[k])
            z[k] = zk
        det = a * c - b * b
        scale2 = (a + c) * (a + c)
        pa, pc = a, c
        if not det > 1e-10 * scale2:
            pa, pc = a + lam2, c + lam2
        jzx = jzy = 0.0
        for k in range(n):
            jzx += jac[0, k] * z[k]
            jzy += jac[1, k] * z[k]
        ux, uy = _solve2(pa, b, pc, jzx, jzy)
        nbig = 0.0
        for k in range(n):
            z[k] = z[k] - (jac[0, k] * ux + jac[1, k] * uy)
            nbig = max(nbig, abs(z[k]))
        room = max_step - big
        f = min(max(room / max(nbig, 1e-300), 0.0), 1.0)
    for k in range(n):
        v = q[k] + dq[k]
        if null:
            v = v + z[k] * f
        if limited:
            v = min(max(v, lim[0, k]), lim[1, k])
        q[k] = v
    return math.hypot(ex, ey)


@_njit
def _buffers(scene, n):
    """:func:`_push`'s work arrays, made once per :func:`track` call."""
    scratch = repulsion_scratch(scene[0], scene[4][0].shape[0])
    return (np.empty((1, n)), np.zeros(1), np.empty(1), np.empty((1, n)),
            np.empty(1, dtype=np.bool_), scratch)  # fmt: skip


@_inline
def _push(q, d0, scene, buf, z_obs):
    """The clearance at ``q (n,)``; ``z_obs`` gets the unit-gain repulsion there (``buf``: the
    one-row arrays and the repulsion's scratch, :func:`_buffers`)."""
    kl, kbase, radii, circles, polygons, sat, rr = scene
    q1, t1, c1, e1, r1, scratch = buf
    n = q.shape[0]
    if circles[0].shape[0] + polygons[0].shape[0] == 0:
        for k in range(n):
            z_obs[k] = 0.0
        return np.inf
    for k in range(n):
        q1[0, k] = q[k]
    repulsion_into(q1, t1, kl, kbase, radii, d0, 1.0, circles, polygons, sat, rr, c1, e1, r1,
                   scratch)  # fmt: skip
    for k in range(n):
        z_obs[k] = e1[0, k]
    return c1[0]


@_njit
def track(points, start, goal, lengths, base, lim, gains, iterations, home_iterations, scene,
          first, res, out, err, rows, status, steps):  # fmt: skip
    """Follow the curves ``points (K, D, 2)`` from ``start (n,)``, candidates ``first..K-1`` in
    order, stopping after the first that tracks with no joint step above ``res`` (rad).

    Fills ``out (K, D + H, n)``, ``err (K, D + H)``, ``rows (K,)``, ``status (K,)`` (-1 for
    curves not tried) and ``steps (K,)`` (the largest joint step). ``gains = (damping,
    max_step, k_o, d0, k_p, k_l, limited, home_gain, tolerance, margin, home_gap_max)``,
    ``scene`` the compiled repulsion's scene arguments ``(lengths, base, radii, circles,
    polygons, sat, rr)``. Returns the index of that curve, or K.
    """
    k_count = points.shape[0]
    n = start.shape[0]
    w = (np.empty((2, n)), np.empty(n), np.empty(n), np.empty(n), np.empty(n))
    buf = _buffers(scene, n)
    ref = np.empty(n)
    z_obs = np.zeros(n)
    q = np.empty(n)
    for c in range(k_count):
        status[c] = -1
        rows[c] = 0
        steps[c] = np.nan
    for c in range(first, k_count):
        rows[c], status[c] = _track_one(points[c], start, goal, lengths, base, lim, gains,
                                        iterations, home_iterations, scene, out[c], err[c], w,
                                        buf, ref, z_obs, q)  # fmt: skip
        big = 0.0
        for r in range(1, rows[c]):
            for k in range(n):
                big = max(big, abs(out[c, r, k] - out[c, r - 1, k]))
        steps[c] = big
        if status[c] == TRACKED and big <= res:
            return c
    return k_count


@_njit
def _track_one(points, start, goal, lengths, base, lim, gains, iterations, home_iterations,
               scene, out, err, w, buf, ref, z_obs, q):  # fmt: skip
    """One curve (see :func:`track`); returns ``(rows, status)``."""
    k_o, d0, k_p, home_gain = gains[2], gains[3], gains[4], gains[7]
    tol, margin, gap_max = gains[8], gains[9], gains[10]
    d, n = points.shape[0], start.shape[0]
    jac, ox, oy = w[0], w[3], w[4]
    for k in range(n):
        q[k] = start[k]
    total = out.shape[0]
    for r in range(total):
        for k in range(n):
            out[r, k] = np.nan
        err[r] = np.nan
    rows = 0
    last_x, last_y = points[d - 1, 0], points[d - 1, 1]
    for r in range(total):
        if r == 0:
            for k in range(n):
                out[0, k] = q[k]
            x, y = _ee_jac(q, lengths, base, jac, ox, oy)
            err[0] = math.hypot(points[0, 0] - x, points[0, 1] - y)
            rows = 1
            continue
        # Row r - 1 was written: check it (its clearance comes with the push at it).
        clear = _push(q, d0, scene, buf, z_obs)
        if not err[r - 1] <= tol:
            return r, UNREACHED
        if not clear > margin:
            return r, COLLIDED
        if r < d:
            s = r / (d - 1)
            for k in range(n):
                ref[k] = start[k] + s * (goal[k] - start[k])
            for i in range(iterations):  # the push measured once per point, at row r - 1
                last_one = i == iterations - 1 and iterations > 1
                _iterate(q, points[r, 0], points[r, 1], ref, z_obs, k_o, k_p, not last_one,
                         lengths, base, lim, gains, w)  # fmt: skip
            tx, ty = points[r, 0], points[r, 1]
        else:
            gap = 0.0
            for k in range(n):
                gap = max(gap, abs(q[k] - goal[k]))
            if gap <= HOMED:
                break
            _iterate(q, last_x, last_y, goal, z_obs, 0.0, home_gain, True,
                     lengths, base, lim, gains, w)  # fmt: skip
            _iterate(q, last_x, last_y, goal, z_obs, 0.0, 0.0, False,
                     lengths, base, lim, gains, w)  # fmt: skip
            tx, ty = last_x, last_y
        for k in range(n):
            out[r, k] = q[k]
        x, y = _ee_jac(q, lengths, base, jac, ox, oy)
        err[r] = math.hypot(tx - x, ty - y)
        rows = r + 1
    clear = _push(q, d0, scene, buf, z_obs)  # the last row
    if not err[rows - 1] <= tol:
        return rows, UNREACHED
    if not clear > margin:
        return rows, COLLIDED
    gap = 0.0
    for k in range(n):
        gap = max(gap, abs(q[k] - goal[k]))
    if not gap <= gap_max:
        return rows, UNHOMED
    return rows, TRACKED
