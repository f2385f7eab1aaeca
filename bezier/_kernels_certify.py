"""Compiled clearance and path certificate of a 2-link arm in a static scene (numba).

:func:`clearances` is ``ClearanceKernel.clearance`` of configurations at the snapshot (``dt =
0``): the minimum of the per-obstacle distances of
:func:`elastic.geometry.clearance_kernels.per_obstacle`, computed by the same inlined helpers, so
the two agree bit for bit. :func:`certify` is :func:`elastic.planners.certify.certify_path` with
``times=None``: the bubble test (Quinlan & Khatib 1993)

    D = sum_k R_k |q_b,k - q_a,k|  <  rho(q_a) + rho(q_b),       rho = clearance - margin,

with failing pieces bisected up to ``max_depth`` levels, and the same verdict: the first failing
row, else the lowest segment with a colliding midpoint at the shallowest level where any midpoint
collides, else the lowest segment left unresolved. It bisects segment by segment (certify_path
bisects level by level over all segments; the verdict rule above is what that order returns). To
stay conservative against the reference's rounding of ``D`` (a dot product, possibly fused) the
test here is ``D (1 + 1e-12) < rho_a + rho_b``: every piece the reference bisects is bisected
here, so a path certified here is certified by certify_path.

The scene is the snapshot packed by :func:`bezier.plan_compiled.static_scene`. Finite scenes
and configurations only, arms without joint limits or self-collision (the caller routes the
others to the reference). See :mod:`elastic.jit` for the compiled kernels' conventions.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from elastic.geometry.clearance_kernels import capsules_disc, capsules_polygon, link_vectors

# The kernels' argument types: every kernel of the Bezier planner is compiled for exactly one
# signature (typed), so a call with a literal integer converts to it instead of compiling a
# specialisation per constant (which multiplied the cold compile time).
F8, I8, B1 = numba.float64, numba.int64, numba.boolean
F1, F2, F3 = numba.float64[::1], numba.float64[:, ::1], numba.float64[:, :, ::1]
I1, BOOLS = numba.int64[::1], numba.boolean[::1]
SCENE = numba.types.Tuple((F2, F2, I1, F2, I1, numba.types.UniTuple(F2, 9)))
"""The packed scene's type inside the kernels: ``(arm, circ, cidx, poly, pidx, sat)``."""


_njit_any = numba.njit(cache=True, nogil=True, error_model="numpy")  # for a helper of 2 shapes


def typed(sig: Any) -> Any:
    """The kernels' ``numba.njit`` for exactly ``sig`` (cached, IEEE division)."""
    return numba.njit(sig, cache=True, nogil=True, error_model="numpy")


inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
"""For the small helpers: inlined into their callers when compiled (no library of their own to
compile and optimise; the types are the caller's)."""


SLACK = 1e-12
"""Relative slack on the bubble bound (see the module docstring)."""


@typed(SCENE(F2, F2, I1, F2, I1, F3))
def unpack(arm, circ, cidx, poly, pidx, sat):
    """The scene tuple from the six arrays :func:`bezier.plan_compiled.static_scene` passes
    (``sat (9, Mp, V)`` the separating-axis arrays stacked): arrays cross into a kernel far
    faster than a nested tuple."""
    axes = (sat[0], sat[1], sat[2], sat[3], sat[4], sat[5], sat[6], sat[7], sat[8])
    return arm, circ, cidx, poly, pidx, axes


@typed(numba.void(F2, I8, I8, I8, F1, F2, F2, I1, F2, I1, SCENE.types[5], F8, I8, I8))
def clearances(qs, first, stop, step, out, arm, circ, cidx, poly, pidx, sat, exact_below, only,
               elbow):  # fmt: skip
    """``out[r]`` for ``r`` in ``range(first, stop, step)``: the minimum signed clearance of the
    arm at ``qs[r] (2,)`` to the obstacles (to obstacle ``only`` alone when ``only >= 0``; +inf
    without any), as ``ClearanceKernel.clearance`` at the snapshot. Polygons are measured exactly
    only where some polygon's bounding disc is within ``exact_below`` (as ``per_obstacle``).

    With ``elbow`` 0 the rows are configurations; with +1 (up) or -1 (down) they are
    end-effector points of a 2-link arm, posed without trigonometry: with ``(x, y)`` the point
    from the base, ``r^2 = x^2 + y^2``,
    ``cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2)`` (clipped), ``s = elbow sqrt(1 - cos^2 q2)`` and
    ``w = l1 + l2 cos q2 + i l2 s`` (``|w|^2 = r^2``), link 1 is ``l1 (x + i y) conj(w) / r^2``
    and link 2 the rest of the way to the point. This equals the pose of
    :func:`bezier._kernels_plan.ik` to rounding (about 1e-15); the planner ranks with it and
    decides with the exact pose. A point at the base gets +inf.

    The scene as :func:`static_scene` packs it: ``arm (5, n)`` rows lengths, link radii,
    ``1 / l^2``, ``1 / l``, base (in its first two entries); ``circ (Mc, 3)`` centre and radius,
    ``cidx (Mc,)`` obstacle indices; ``poly (Mp, 5)`` bounding-disc centre and radius and the
    translation, ``pidx (Mp,)``; ``sat`` the polygons' separating-axis data.
    """
    n = arm.shape[1]
    lengths, radii, inv_len2, sqrt_inv, base = arm[0], arm[1], arm[2], arm[3], arm[4]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for r in range(first, stop, step):
        if elbow == 0:
            link_vectors(qs[r], lengths, base, ar, ai, er, ei)
        else:
            l1, l2 = lengths[0], lengths[1]
            x, y = qs[r, 0] - base[0], qs[r, 1] - base[1]
            r2 = x * x + y * y
            if not r2 > 0:
                out[r] = np.inf
                continue
            c2 = min(max((r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0), 1.0)
            c, d = l1 + l2 * c2, elbow * l2 * math.sqrt(1.0 - c2 * c2)
            er[0], ei[0] = l1 * (x * c + y * d) / r2, l1 * (y * c - x * d) / r2
            ar[0], ai[0] = base[0], base[1]
            ar[1], ai[1] = base[0] + er[0], base[1] + ei[0]
            er[1], ei[1] = x - er[0], y - ei[0]
        best = np.inf
        for j in range(circ.shape[0]):
            if only >= 0 and cidx[j] != only:
                continue
            d = capsules_disc(circ[j, 0], circ[j, 1], circ[j, 2], ar, ai, er, ei, inv_len2, radii)
            best = min(best, d)
        if poly.shape[0]:
            near = False
            bound = np.inf
            for j in range(poly.shape[0]):
                if only >= 0 and pidx[j] != only:
                    continue
                d = capsules_disc(poly[j, 0], poly[j, 1], poly[j, 2], ar, ai, er, ei, inv_len2,
                                  radii)  # fmt: skip
                bound = min(bound, d)
                near = near or d <= exact_below
            if not near:
                best = min(best, bound)
            else:
                for j in range(poly.shape[0]):
                    if only >= 0 and pidx[j] != only:
                        continue
                    d = capsules_polygon(j, poly[j, 3], poly[j, 4], ar, ai, er, ei, inv_len2,
                                         sqrt_inv, sat, radii)  # fmt: skip
                    best = min(best, d)
        out[r] = best


@typed(numba.void(F2, I8, F1, F2, F2, I1, F2, I1, SCENE.types[5]))
def per_obstacle_min(qs, rows, out, arm, circ, cidx, poly, pidx, sat):
    """``out (M,)``: each obstacle's least signed clearance over the configurations
    ``qs[:rows]`` (``per_obstacle(qs).min(axis=0)``, polygons measured exactly)."""
    n = arm.shape[1]
    lengths, radii, inv_len2, sqrt_inv, base = arm[0], arm[1], arm[2], arm[3], arm[4]
    ar, ai, er, ei = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    out[:] = np.inf
    for r in range(rows):
        link_vectors(qs[r], lengths, base, ar, ai, er, ei)
        for j in range(circ.shape[0]):
            d = capsules_disc(circ[j, 0], circ[j, 1], circ[j, 2], ar, ai, er, ei, inv_len2, radii)
            out[cidx[j]] = min(out[cidx[j]], d)
        for j in range(poly.shape[0]):
            d = capsules_polygon(j, poly[j, 3], poly[j, 4], ar, ai, er, ei, inv_len2, sqrt_inv,
                                 sat, radii)  # fmt: skip
            out[pidx[j]] = min(out[pidx[j]], d)


@_njit_any
def _grown(a, cap):
    """``a (2, old, ...)`` copied into a new ``(2, cap, ...)`` array (``cap >= old``)."""
    out = np.empty((2, cap) + a.shape[2:])  # noqa: RUF005 (numba has no starred tuples)
    out[:, : a.shape[1]] = a
    return out


@inline
def _bound(qa0, qa1, qb0, qb1, reach):
    return (abs(qb0 - qa0) * reach[0] + abs(qb1 - qa1) * reach[1]) * (1.0 + SLACK)


@typed(I8(F2, I8, F1, F1, F8, SCENE, I8, I8, I8))
def certify(q, rows, rho, reach, margin, scene, max_depth, only, known):
    """The certificate of the path ``q[:rows] (rows, 2)``: -1 when certified, else the index of
    the segment certify_path reports as ``bad_segment`` (the module docstring).

    ``rho (>= rows,)`` receives ``clearance - margin`` at each row; its first ``known`` entries
    are trusted as already measured. ``only`` restricts the scene to one obstacle (-1: all);
    ``scene = (arm, circ, cidx, poly, pidx, sat)`` as :func:`clearances` takes it.
    """
    arm, circ, cidx, poly, pidx, sat = scene
    if known < rows:
        clearances(q, known, rows, 1, rho, arm, circ, cidx, poly, pidx, sat, np.inf, only, 0)
        for r in range(known, rows):
            rho[r] -= margin
    for r in range(rows):
        if not rho[r] > 0:  # NaN counts as collision
            return max(r - 1, 0)
    if rows == 1:
        return -1
    cap = 16  # pieces per level; doubled when a level needs more (at most 2^(max_depth + 1))
    qa = np.empty((2, cap, 2))
    qb = np.empty((2, cap, 2))
    ra = np.empty((2, cap))
    rb = np.empty((2, cap))
    qm = np.empty((cap, 2))
    rm = np.empty(cap)
    which = np.empty(cap, dtype=np.int64)
    best_level = max_depth + 1
    best_seg = -1
    unresolved = -1
    for s in range(rows - 1):
        cur = 0
        count = 1
        for k in range(2):
            qa[0, 0, k] = q[s, k]
            qb[0, 0, k] = q[s + 1, k]
        ra[0, 0], rb[0, 0] = rho[s], rho[s + 1]
        resolved = False
        for level in range(max_depth + 1):
            if level >= best_level:
                resolved = True  # a shallower (or as shallow, lower) hit decides already
                break
            m = 0
            for p in range(count):
                if _bound(qa[cur, p, 0], qa[cur, p, 1], qb[cur, p, 0], qb[cur, p, 1], reach) < (
                    ra[cur, p] + rb[cur, p]
                ):
                    continue
                qm[m, 0] = 0.5 * (qa[cur, p, 0] + qb[cur, p, 0])
                qm[m, 1] = 0.5 * (qa[cur, p, 1] + qb[cur, p, 1])
                which[m] = p
                m += 1
            if m == 0:
                resolved = True
                break
            clearances(qm, 0, m, 1, rm, arm, circ, cidx, poly, pidx, sat, np.inf, only, 0)
            hit = False
            for i in range(m):
                rm[i] -= margin
                hit = hit or not rm[i] > 0
            if hit:
                best_level = level
                best_seg = s
                resolved = True
                break
            nxt = 1 - cur
            if 2 * m > cap:
                cap = 2 * cap if 2 * cap >= 2 * m else 2 * m
                qa, qb = _grown(qa, cap), _grown(qb, cap)
                ra, rb = _grown(ra, cap), _grown(rb, cap)
                qm2, rm2, which2 = np.empty((cap, 2)), np.empty(cap), np.empty(cap, np.int64)
                qm2[:m], rm2[:m], which2[:m] = qm[:m], rm[:m], which[:m]
                qm, rm, which = qm2, rm2, which2
            for i in range(m):
                p = which[i]
                o = 2 * i
                qa[nxt, o, 0], qa[nxt, o, 1] = qa[cur, p, 0], qa[cur, p, 1]
                qb[nxt, o, 0], qb[nxt, o, 1] = qm[i, 0], qm[i, 1]
                ra[nxt, o], rb[nxt, o] = ra[cur, p], rm[i]
                qa[nxt, o + 1, 0], qa[nxt, o + 1, 1] = qm[i, 0], qm[i, 1]
                qb[nxt, o + 1, 0], qb[nxt, o + 1, 1] = qb[cur, p, 0], qb[cur, p, 1]
                ra[nxt, o + 1], rb[nxt, o + 1] = rm[i], rb[cur, p]
            cur = nxt
            count = 2 * m
        if not resolved and unresolved < 0:
            unresolved = s
    if best_seg >= 0:
        return best_seg
    return unresolved
