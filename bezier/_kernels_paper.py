"""The paper's stage of the 2-link Bezier planner in one compiled call (numba; :mod:`elastic.jit`).

:func:`paper_stage` is what :meth:`bezier.planner.BezierPlanner.plan_detailed` does up to and
including the paper's batch of candidates, operation for operation (the numpy reference:
:mod:`bezier.planner`, :mod:`bezier.reduction`): the end points' clearance, the elbow branch,
the frame ``u, v`` (:func:`bezier.reduction.frame`), the straight joint path's clearance to each
obstacle with the borderline ones certified against that obstacle alone
(:func:`bezier.reduction.straight_depth`), the four deepest kept and ordered along u, and the
control polygons ``A, c_i + g s (u + v), B`` for every gain g, checked by
:func:`bezier._kernels_plan.try_batch`. Whatever the paper's stage does not settle (an end point
in collision, start = goal, another elbow branch, A = B, no certified curve) it leaves to the
reference (status 1), which then reports or goes on exactly as before.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bezier._kernels_certify import (
    F1,
    F2,
    F3,
    F8,
    I1,
    I8,
    SCENE,
    certify,
    clearances,
    inline,
    per_obstacle_min,
    typed,
    unpack,
)
from bezier._kernels_plan import MAX_DEPTH, TWO_PI, ik, try_batch

MAX_PAPER = 4  # bezier.reduction.MAX_PAPER_OBSTACLES
REDUCE_STEP = 0.25  # bezier.reduction._REDUCE_STEP


@inline
def _mod(a, b):
    """``np.mod(a, b)`` for ``b > 0`` (its fmod-based rule)."""
    m = np.fmod(a, b)
    if m != 0.0:
        if m < 0.0:
            m += b
    else:
        m = 0.0
    return m


@inline
def _end_effector(q, geo):
    """``PlanarArm.end_effector`` of ``q (2,)``: the cumulative link vectors plus the base."""
    t0 = q[0]
    t1 = q[0] + q[1]
    x = geo[0] * math.cos(t0) + geo[1] * math.cos(t1)
    y = geo[0] * math.sin(t0) + geo[1] * math.sin(t1)
    if geo[2] != 0.0 or geo[3] != 0.0:
        x += geo[2]
        y += geo[3]
    return x, y


@typed(F1(F1, F1, F1, SCENE, I8))
def _depth(q0, q1, geo, scene, m):
    """``(M,)`` :func:`bezier.reduction.straight_depth`."""
    arm, circ, cidx, poly, pidx, sat = scene
    margin = geo[7]
    reach = geo[9:11]
    d = abs(q1[0] - q0[0]) * reach[0] + abs(q1[1] - q0[1]) * reach[1]
    count = int(min(max(np.ceil(d / REDUCE_STEP), 1.0), 2000.0)) + 1
    path = np.empty((count, 2))
    step = 1.0 / (count - 1)
    for i in range(count):
        f = 1.0 if i == count - 1 else i * step
        path[i, 0] = q0[0] + f * (q1[0] - q0[0])
        path[i, 1] = q0[1] + f * (q1[1] - q0[1])
    depth = np.empty(m)
    per_obstacle_min(path, count, depth, arm, circ, cidx, poly, pidx, sat)
    rho = np.empty(count)
    for i in range(m):
        if depth[i] > margin and depth[i] <= margin + REDUCE_STEP / 2:
            if certify(path, count, rho, reach, margin, scene, MAX_DEPTH, i, 0) >= 0:
                depth[i] = margin
    return depth


@inline
def _kept(depth, anchors, u, margin):
    """The obstacles the straight path hits, the four deepest, ordered along ``u``
    (:func:`bezier.reduction.reduce_by_depth`; both sorts stable)."""
    hit = np.flatnonzero(depth <= margin)
    if hit.shape[0] > MAX_PAPER:
        hit = hit[np.argsort(depth[hit], kind="mergesort")[:MAX_PAPER]]
    proj = np.empty(hit.shape[0])
    for j in range(hit.shape[0]):
        proj[j] = anchors[hit[j], 0] * u[0] + anchors[hit[j], 1] * u[1]
    return hit[np.argsort(proj, kind="mergesort")]


@typed(
    numba.types.Tuple((I8, I8, F1, F2, I1, F8, F2))(
        F1, F1, F2, F1, F8, F1, F1, F3, F2, F2, I1, F2, I1, F3
    )
)
def paper_stage(q0, q1, anchors, gains, lr, geo, t_dense, bases, arm, circ, cidx, poly, pidx,
                sat3):  # fmt: skip
    """``(status, gain index, t, q, kept, k, control)``: status 0 with the paper's certified
    curve (the winning gain's index into ``gains``, its rows ``t (N,)``, ``q (N, 2)``, the
    obstacles ``kept`` control points were placed for, their shared ``k`` and the control
    polygon ``(m + 2, 2)``), or status 1 (see the module docstring). ``bases (5, D, 6)`` holds
    the Bernstein matrices of degrees 1 to 5 at ``t_dense (D,)`` (``bezier.curve.bernstein``,
    zero-padded)."""
    margin, exact = geo[7], geo[8]
    scene = unpack(arm, circ, cidx, poly, pidx, sat3)  # the six arrays of static_scene
    sat = scene[5]
    none = (1, -1, np.empty(0), np.empty((0, 2)), np.empty(0, np.int64), 0.0, np.empty((0, 2)))
    ends = np.empty((2, 2))
    ends[0], ends[1] = q0, q1
    c = np.empty(2)
    clearances(ends, 0, 2, 1, c, arm, circ, cidx, poly, pidx, sat, exact, -1, 0)
    if not (c[0] > margin and c[1] > margin) or (q0[0] == q1[0] and q0[1] == q1[1]):
        return none
    ax, ay = _end_effector(q0, geo)
    bx, by = _end_effector(q1, geo)
    elbow = 1 if _mod(q1[1], TWO_PI) <= math.pi else -1
    qa0, qa1, _ = ik(ax, ay, geo, elbow)
    for k in range(2):
        gap = (qa0 if k == 0 else qa1) - q0[k]
        if abs(math.pi - _mod(math.pi - gap, TWO_PI)) > 1e-6:
            return none  # the start is not on the goal's branch
    pax, pay = ax - geo[2], ay - geo[3]
    dx, dy = (bx - geo[2]) - pax, (by - geo[3]) - pay
    norm = math.hypot(dx, dy)
    if norm < 1e-12 * max(1.0, max(abs(pax), abs(pay))):
        return none
    u = np.array([dx / norm, dy / norm])
    v = np.array([-u[1], u[0]])
    if v[0] * pax + v[1] * pay > 1e-12 * max(1.0, math.hypot(pax, pay)):
        v = -v
    m_all = anchors.shape[0]
    kept = np.empty(0, np.int64)
    if m_all:
        kept = _kept(_depth(q0, q1, geo, scene, m_all), anchors, u, margin)
    m = kept.shape[0]
    scale = 0.0
    for j in range(m):
        scale = max(scale, anchors[kept[j], 2])
    scale += lr
    g_count = gains.shape[0] if m else 1
    control = np.empty((g_count, m + 2, 2))
    for g in range(g_count):
        k = gains[g] * scale if m else 0.0
        control[g, 0, 0], control[g, 0, 1] = ax, ay
        for j in range(m):
            control[g, j + 1, 0] = anchors[kept[j], 0] + k * (u[0] + v[0])
            control[g, j + 1, 1] = anchors[kept[j], 1] + k * (u[1] + v[1])
        control[g, m + 1, 0], control[g, m + 1, 1] = bx, by
    deg = m + 1
    coef = np.empty(deg + 1)
    coef[0] = 1.0
    for i in range(1, deg + 1):
        coef[i] = coef[i - 1] * (deg - i + 1) / i  # C(n, i), exact for these degrees
    d = t_dense.shape[0]
    basis = np.ascontiguousarray(bases[deg - 1, :, : deg + 1])
    q_dense = np.empty((g_count, d, 2))
    reach = np.empty(g_count, dtype=np.bool_)
    clear = np.empty((g_count, d))
    win, t, q, _, _ = try_batch(control, coef, basis, t_dense, 1, geo, elbow, q0, q1, arm, circ,
                                cidx, poly, pidx, sat3, q_dense, reach, clear)  # fmt: skip
    if win < 0:
        return none
    k = gains[win] * scale if m else 0.0
    return 0, win, t, q, kept, k, control[win].copy()
