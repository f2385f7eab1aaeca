"""Compiled candidate curves of the 2-link Bezier planner (numba; see :mod:`elastic.jit`).

:func:`try_batch` is :meth:`bezier.candidates.PlanContext.try_candidates` for a batch of control
polygons in one call, and :func:`paper_stage` the paper's whole stage of
:meth:`bezier.planner.BezierPlanner.plan_detailed` (end-point checks, frame, obstacle reduction,
the gains) ending in it; the numpy code of :mod:`bezier.candidates`, :mod:`bezier.reduction` and
:mod:`bezier.planner` is the reference, operation for operation: the curve ``P(t) = sum_i C(n, i)
(1 - t)^(n - i) t^i p_i``, the closed-form IK, the unwrapping, the coarse-to-fine dense check,
the ranking by clearance, the sampling at the resolution with bisection, and the certificate of
:mod:`bezier._kernels_certify`. The two agree to rounding (the Bernstein sums are summed in
another order than numpy's matrix product); the tests compare them.

``geo = (l1, l2, base_x, base_y, r_in, r_out, resolution, margin, exact_below, reach_0,
reach_1)``; ``scene`` as in :mod:`bezier._kernels_certify`. Arms without limits or self-collision.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bezier._kernels_certify import (
    BOOLS,
    F1,
    F2,
    F3,
    I1,
    I8,
    SCENE,
    certify,
    clearances,
    inline,
    typed,
    unpack,
)

TWO_PI = 2.0 * math.pi
MAX_BISECT = 40  # rounds of halving over-long row intervals (bezier.candidates._MAX_BISECT)
MAX_REFINE = 8  # rounds of bisecting a rejected segment (bezier.candidates._MAX_REFINE)
MAX_DEPTH = 10  # certify_path's default bisection depth


@inline
def _inside(r2, geo):
    """``r^2`` (from the base) within the reachable annulus, widened by 1e-9 of its radius."""
    r_in, r_out = geo[4], geo[5]
    tol = 1e-9 * r_out
    lo = max(r_in - tol, 0.0)
    return r2 >= lo * lo and r2 <= (r_out + tol) * (r_out + tol)


@inline
def ik(x, y, geo, elbow):
    """``(q1, q2, inside)`` of the end-effector point ``(x, y)`` on ``elbow`` (+1 up, -1 down):
    :meth:`bezier.candidates.PlanContext.ik` for one point."""
    l1, l2 = geo[0], geo[1]
    x = x - geo[2]
    y = y - geo[3]
    r2 = x * x + y * y
    ok = _inside(r2, geo)
    c2 = min(max((r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0), 1.0)
    s2 = math.sqrt(1.0 - c2 * c2)
    if elbow < 0:
        s2 = -s2
    q2 = math.atan2(s2, c2)
    c, d = l1 + l2 * c2, l2 * s2  # arg((x + i y) conj(c + i d))
    q1 = math.atan2(y * c - x * d, x * c + y * d)
    return q1, q2, ok


@inline
def _point(control, coef, t):
    """The curve ``control (P, 2)`` at ``t``: ``sum_i C(n, i) (1 - t)^(n - i) t^i p_i``."""
    deg = control.shape[0] - 1
    x = 0.0
    y = 0.0
    s = 1.0 - t
    for i in range(deg + 1):
        b = coef[i]
        for _ in range(deg - i):  # integer powers by products (pow() is slow)
            b *= s
        for _ in range(i):
            b *= t
        x += b * control[i, 0]
        y += b * control[i, 1]
    return x, y


@inline
def _row(control, coef, t, space, geo, elbow, q_dense, out, r):
    """Row ``r`` of ``out`` at curve parameter ``t``; workspace curves are mapped by IK and put
    on the turn of ``q_dense`` interpolated at ``t``. Returns whether it is reachable."""
    x, y = _point(control, coef, t)
    if space == 0:
        out[r, 0], out[r, 1] = x, y
        return True
    q1, q2, ok = ik(x, y, geo, elbow)
    d = q_dense.shape[0]
    f = t * (d - 1)
    i = min(int(f), d - 2)
    f = f - i
    ref0 = q_dense[i, 0] * (1.0 - f) + q_dense[i + 1, 0] * f
    ref1 = q_dense[i, 1] * (1.0 - f) + q_dense[i + 1, 1] * f
    out[r, 0] = q1 + TWO_PI * np.rint((ref0 - q1) / TWO_PI)
    out[r, 1] = q2 + TWO_PI * np.rint((ref1 - q2) / TWO_PI)
    return ok


@inline
def _points(control, basis, q):
    """``q (D, 2)``: the curve ``control (P, 2)`` at the dense parameters (``basis (D, P)``)."""
    for r in range(basis.shape[0]):
        x = 0.0
        y = 0.0
        for i in range(control.shape[0]):
            x += basis[r, i] * control[i, 0]
            y += basis[r, i] * control[i, 1]
        q[r, 0], q[r, 1] = x, y


@inline
def _reachable(q, geo):
    """Every point of ``q (D, 2)`` inside the reachable annulus (the ``inside`` of :func:`ik`)."""
    for r in range(q.shape[0]):
        x, y = q[r, 0] - geo[2], q[r, 1] - geo[3]
        if not _inside(x * x + y * y, geo):
            return False
    return True


@typed(numba.void(F2, F1, I8, F1))
def _pose(q, geo, elbow, start):
    """The points ``q (D, 2)`` mapped by IK in place and unwrapped onto the start's turn
    (consecutive samples less than pi apart)."""
    d = q.shape[0]
    for r in range(d):
        q[r, 0], q[r, 1], _ = ik(q[r, 0], q[r, 1], geo, elbow)
    for k in range(2):
        acc = 0.0
        first = q[0, k]
        prev = q[0, k]
        for r in range(1, d):
            jump = q[r, k] - prev
            jump -= TWO_PI * np.rint(jump / TWO_PI)
            prev = q[r, k]
            acc += jump
            q[r, k] = first + acc
        turn = TWO_PI * np.rint((start[k] - q[0, k]) / TWO_PI)
        for r in range(d):
            q[r, k] += turn


@inline
def _interp(x, xp, fp):
    """``np.interp(x, xp, fp)`` for a scalar ``x`` and non-decreasing ``xp`` (its formula)."""
    n = xp.shape[0]
    if x < xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    lo, hi = 0, n - 1  # the last j with xp[j] <= x
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if xp[lo] == x:
        return fp[lo]
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    return slope * (x - xp[lo]) + fp[lo]


@typed(numba.types.Tuple((F1, F2))(F2, F1, I8, F1, I8, F2, F1, F1, F1))
def _sample(control, coef, space, geo, elbow, q_dense, t_dense, start, goal):
    """``(t (N,), q (N, 2))`` rows on the curve with every joint step <= resolution
    (:meth:`bezier.candidates.PlanContext.sample`); ``N = 0`` when the curve is refused."""
    res = geo[6]
    d = q_dense.shape[0]
    s = np.empty(d)
    s[0] = 0.0
    for r in range(1, d):
        step = max(abs(q_dense[r, 0] - q_dense[r - 1, 0]), abs(q_dense[r, 1] - q_dense[r - 1, 1]))
        s[r] = s[r - 1] + step
    total = s[d - 1]
    n_seg = max(1, int(np.ceil(total / (0.9 * res))))
    t = np.empty(n_seg + 1)
    step = total / n_seg
    for i in range(n_seg + 1):
        x = i * step if step != 0 else (i / n_seg) * total
        t[i] = _interp(total if i == n_seg else x, s, t_dense)
    t[0], t[n_seg] = 0.0, 1.0
    q = np.empty((n_seg + 1, 2))
    ok = np.empty(n_seg + 1, dtype=np.bool_)
    for i in range(n_seg + 1):
        ok[i] = _row(control, coef, t[i], space, geo, elbow, q_dense, q, i)
    done = False
    for _ in range(MAX_BISECT):
        m = t.shape[0]
        for i in range(m):
            if not ok[i]:
                return np.empty(0), np.empty((0, 2))
        bad = 0
        for i in range(m - 1):
            if max(abs(q[i + 1, 0] - q[i, 0]), abs(q[i + 1, 1] - q[i, 1])) > res:
                bad += 1
        if bad == 0:
            done = True
            break
        t2, q2, ok2 = np.empty(m + bad), np.empty((m + bad, 2)), np.empty(m + bad, np.bool_)
        j = 0
        for i in range(m):
            t2[j], q2[j, 0], q2[j, 1], ok2[j] = t[i], q[i, 0], q[i, 1], ok[i]
            j += 1
            if i < m - 1 and max(abs(q[i + 1, 0] - q[i, 0]), abs(q[i + 1, 1] - q[i, 1])) > res:
                t2[j] = 0.5 * (t[i] + t[i + 1])
                ok2[j] = _row(control, coef, t2[j], space, geo, elbow, q_dense, q2, j)
                j += 1
        t, q, ok = t2, q2, ok2
    if not done:
        return np.empty(0), np.empty((0, 2))
    m = t.shape[0]
    for k in range(2):  # the continuation must end at the goal as given
        if np.rint((q[m - 1, k] - goal[k]) / TWO_PI) != 0:
            return np.empty(0), np.empty((0, 2))
        q[0, k], q[m - 1, k] = start[k], goal[k]
    for i in range(m - 1):
        if max(abs(q[i + 1, 0] - q[i, 0]), abs(q[i + 1, 1] - q[i, 1])) > res:
            return np.empty(0), np.empty((0, 2))
    return t, q


@typed(numba.types.Tuple((F1, F2, I8))(F2, F1, I8, F1, I8, F2, F1, F2, SCENE))
def _certified(control, coef, space, geo, elbow, q_dense, t, q, scene):
    """Rows certified by :func:`bezier._kernels_certify.certify`, bisecting on the curve the
    segments it rejects (:meth:`bezier.candidates.PlanContext.certify`). Returns ``(t, q,
    status)``: status 0 certified, 1 refused, 2 still rejected after the refinements."""
    margin = geo[7]
    reach = geo[9:11]
    m = t.shape[0]
    cap = m + MAX_REFINE + 1
    tt, qq, rho = np.empty(cap), np.empty((cap, 2)), np.empty(cap)
    tt[:m] = t
    qq[:m] = q
    known = 0
    for _ in range(MAX_REFINE + 1):
        j = certify(qq, m, rho, reach, margin, scene, MAX_DEPTH, -1, known)
        known = m
        if j < 0:
            return tt[:m].copy(), qq[:m].copy(), 0
        if not min(rho[j] + margin, rho[j + 1] + margin) > margin:  # NaN counts as collision
            return t, q, 1
        tm = 0.5 * (tt[j] + tt[j + 1])
        for i in range(m, j + 1, -1):  # make room at j + 1
            tt[i] = tt[i - 1]
            qq[i, 0], qq[i, 1] = qq[i - 1, 0], qq[i - 1, 1]
            rho[i] = rho[i - 1]
        tt[j + 1] = tm
        if not _row(control, coef, tm, space, geo, elbow, q_dense, qq, j + 1):
            return t, q, 1
        arm, circ, cidx, poly, pidx, sat = scene
        clearances(qq, j + 1, j + 2, 1, rho, arm, circ, cidx, poly, pidx, sat, np.inf, -1, 0)
        rho[j + 1] -= margin
        m += 1
    return t, q, 2


@typed(numba.void(I8, I8, F1, I8, SCENE, F3, F2, BOOLS, F1))
def _coarse(c, space, geo, elbow, scene, q_dense, clear, fine, score):
    """Candidate ``c``'s clearance at every 4th sample (``q_dense[c]``: end-effector points of a
    workspace curve, posed by :func:`bezier._kernels_certify.clearances` without trigonometry;
    configurations of a joint curve), ``fine`` when all exceed the margin, and ``score``
    ``round(min, 9)``: an upper bound of the curve's score until :func:`_measure`."""
    arm, circ, cidx, poly, pidx, sat = scene
    q, cc = q_dense[c], clear[c]
    cc[:] = np.inf
    pose = elbow if space == 1 else 0
    clearances(q, 0, q.shape[0], 4, cc, arm, circ, cidx, poly, pidx, sat, geo[8], -1, pose)
    low = cc.min()
    fine[c] = low > geo[7]
    score[c] = np.rint(low * 1e9) / 1e9  # np.round(low, 9)


@typed(numba.void(I8, I8, F1, I8, F1, F1, SCENE, F3, F2, BOOLS, BOOLS, BOOLS, F1))
def _measure(c, space, geo, elbow, start, goal, scene, q_dense, clear, at_goal, fine, free,
             score):  # fmt: skip
    """Candidate ``c`` measured as try_candidates does after the coarse pass: the clearance at
    all samples when those were clear, ``free``, the exact ``score``, then (workspace) the
    points posed by IK and unwrapped, and whether the curve's end is the goal's turn."""
    arm, circ, cidx, poly, pidx, sat = scene
    q, cc = q_dense[c], clear[c]
    d = q.shape[0]
    pose = elbow if space == 1 else 0
    if fine[c]:
        for f in range(1, 4):
            clearances(q, f, d, 4, cc, arm, circ, cidx, poly, pidx, sat, geo[8], -1, pose)
    low = cc.min()
    free[c] = fine[c] and low > geo[7]
    score[c] = np.rint(low * 1e9) / 1e9
    if space == 1:
        _pose(q, geo, elbow, start)
    good = True
    for k in range(2):
        if np.rint((q[d - 1, k] - goal[k]) / TWO_PI) != 0:
            good = False
    at_goal[c] = good


@typed(
    numba.types.Tuple((I8, F1, F2, I8, I8))(
        F3, F1, F2, F1, I8, F1, I8, F1, F1, F2, F2, I1, F2, I1, F3, F3, BOOLS, F2
    )
)
def try_batch(control, coef, basis, t_dense, space, geo, elbow, start, goal, arm, circ, cidx,
              poly, pidx, sat, q_dense, reach, clear):  # fmt: skip
    """The first certified curve of the batch ``control (K, P, 2)``, the most clearance first.

    The order is try_candidates' (by ``round(min clearance, 9)``, ties by index), found lazily:
    every reachable curve gets its coarse pass (:func:`_coarse`), and is measured
    (:func:`_measure`) only when its coarse bound could put it first. A workspace curve's dense
    clearance is that of the trigonometry-free pose (equal to the IK's to about 1e-15): it only
    ranks and pre-filters, the certificate measures the rows exactly. Fills ``q_dense (K, D,
    2)``, ``reach (K,)`` and ``clear (K, D)``; when no curve wins, as try_candidates leaves
    ``ctx.last`` (every curve measured), which only a failed batch reads. Returns ``(winner, t,
    q, why, refused)``: the index (-1 for none) and its rows; ``why`` 0, or 1 / 2 / 3 when no
    curve is reachable / reachable and ending at the goal / reachable and free (the reasons of
    try_candidates); ``refused`` how many free curves failed certification after the
    refinements.
    """
    scene = unpack(arm, circ, cidx, poly, pidx, sat)  # the six arrays of static_scene
    k_count = control.shape[0]
    state = np.zeros(k_count, dtype=np.int64)  # 0 coarse, 1 measured, 2 tried
    fine = np.zeros(k_count, dtype=np.bool_)
    free = np.zeros(k_count, dtype=np.bool_)
    at_goal = np.zeros(k_count, dtype=np.bool_)
    score = np.full(k_count, np.inf)
    for c in range(k_count):
        _points(control[c], basis, q_dense[c])
        reach[c] = True if space == 0 else _reachable(q_dense[c], geo)
        clear[c] = np.inf
        if reach[c]:
            _coarse(c, space, geo, elbow, scene, q_dense, clear, fine, score)
    refused = 0
    while True:
        best = -1
        for c in range(k_count):
            if reach[c] and (
                (state[c] == 0 and fine[c]) or (state[c] == 1 and free[c] and at_goal[c])
            ):
                if best < 0 or score[c] > score[best]:
                    best = c
        if best < 0:
            break
        c = best
        if state[c] == 0:
            _measure(c, space, geo, elbow, start, goal, scene, q_dense, clear, at_goal, fine,
                     free, score)  # fmt: skip
            state[c] = 1
            continue
        state[c] = 2
        t, q = _sample(control[c], coef, space, geo, elbow, q_dense[c], t_dense, start, goal)
        if t.shape[0] == 0:
            continue
        t, q, status = _certified(control[c], coef, space, geo, elbow, q_dense[c], t, q, scene)
        if status == 0:
            return c, t, q, 0, refused
        refused += status == 2
    any_reach = any_goal = any_free = False
    for c in range(k_count):  # no winner: every curve measured, as the reference leaves them
        if state[c] == 0:
            if reach[c]:
                _measure(c, space, geo, elbow, start, goal, scene, q_dense, clear, at_goal, fine,
                         free, score)  # fmt: skip
            elif space == 1:
                _pose(q_dense[c], geo, elbow, start)
        if not reach[c]:
            continue
        any_reach = True
        any_goal = any_goal or at_goal[c]
        any_free = any_free or free[c]
    why = 1 if not any_reach else (2 if not any_goal else (0 if any_free else 3))
    return -1, np.empty(0), np.empty((0, 2)), why, refused
