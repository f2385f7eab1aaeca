"""The paper's workspace curves for arms of any number of links: tracked by redundancy-resolving IK.

For an arm with n != 2 links there is no closed-form IK; the end-effector curve (the control
polygons of :mod:`bezier.planner`, the same candidate families) is followed by the damped
least-squares IK of :mod:`bezier.ik`, whose null-space term pushes the links away from the
obstacles and pulls the posture toward the straight joint line from start to goal. At the curve's
end the posture is pulled onto the goal inside the self-motion manifold (homing), so the path ends
at the goal as given.

A candidate is kept when every tracked point is reached (task error below the IK's tolerance),
every configuration is within the joint limits and clear of the obstacles by more than
``margin``, homing ends within the resolution of the goal, and no joint moves more than the
resolution between consecutive tracked configurations (else the curve is tracked again with twice
the points, up to :data:`_MAX_DOUBLINGS` times). The rows are tracked configurations chosen
greedily, each the farthest one within the resolution (max-norm) of the previous row, then the
goal exactly; the path through them must pass :func:`elastic.certify.certify_path` (so it is
collision-free between rows too), a failing segment getting the tracked configuration halfway
between its rows, until it passes or the segment joins neighbouring tracked configurations.

Unlike the 2-link planner, which ranks a whole batch by its least clearance, candidates are taken
in their order (the chord first, then the families' least deformation first) and the first that
certifies wins: tracking is the expensive part, and the compiled kernel stops a curve at its first
failure, so most candidates cost a fraction of a curve.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bezier.candidates import BezierPlan, PlanContext
from bezier.curve import bernstein
from bezier.ik import COLLIDED, STATUSES, TRACKED, IKParams, Tracked, track
from elastic import _jit
from elastic.certify import certify_path
from elastic.scene import Scene
from elastic.trajectory import Trajectory

_MAX_DOUBLINGS = 2
_MIN_POINTS = 16
_MAX_POINTS = 512


def chord_hits(scene: Scene, chord: NDArray, clearance: float) -> set[int]:
    """Obstacles whose bounding disc the end-effector points ``chord (D, 2)`` pass within
    ``clearance`` of (length units)."""
    hit = set()
    for i, o in enumerate(scene.obstacles):
        d = np.hypot(*(chord - np.asarray(o.center, dtype=float)).T) - float(o.radius)
        if np.min(d) <= clearance:
            hit.add(i)
    return hit


def chord_reachable(ctx: PlanContext, chord: NDArray) -> bool:
    """Every point of ``chord (D, 2)`` inside the reachable annulus about the base."""
    r = np.hypot(*(chord - ctx.base).T)
    return bool(np.all((r >= ctx.r_in) & (r <= ctx.r_out)))


def _points_for(ctx: PlanContext, control: NDArray) -> int:
    """How many points to track: the longest curve over ``res * l_last / 2`` per point."""
    pts = ctx.dense(control)  # (K, DENSE, 2)
    length = float(np.max(np.sum(np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0)), axis=-1)))
    step = 0.5 * ctx.res * float(ctx.arm.lengths[-1])
    return int(np.clip(np.ceil(length / step), _MIN_POINTS, _MAX_POINTS)) + 1


def _track(ctx: PlanContext, control: NDArray, count: int, ik: IKParams) -> Tracked:
    """The curves ``control (K, m+2, 2)`` tracked at ``count`` evenly spaced parameters."""
    t = np.linspace(0.0, 1.0, count)
    points = bernstein(control.shape[-2] - 1, t) @ control  # (K, count, 2)
    return track(ctx.arm, ctx.obs, points, ctx.start, ctx.goal, ik, ctx.limits, ctx.margin, ctx.res)


def _rows(ctx: PlanContext, q: NDArray) -> NDArray:
    """Indices into the tracked configurations ``q (D, n)``: greedy, each within the resolution."""
    idx = [0]
    i = 0
    last = len(q) - 1
    while i < last:
        gap = np.max(np.abs(q[i + 1 :] - q[i]), axis=-1)
        ok = np.flatnonzero(gap > ctx.res)
        j = i + 1 + (int(ok[0]) - 1 if ok.size else len(gap) - 1)
        j = max(j, i + 1)
        idx.append(j)
        i = j
    return np.array(idx)


def _certified(ctx: PlanContext, q_track: NDArray) -> tuple[NDArray, NDArray] | None:
    """``(indices, rows)`` of a certified path through the tracked configurations, the goal last."""
    dense = np.vstack((q_track, ctx.goal[None]))
    idx = _rows(ctx, dense)
    for _ in range(4 * len(dense)):
        rows = dense[idx]
        rows[0] = ctx.start
        cert = certify_path(ctx.arm, ctx.scene, rows, margin=ctx.margin)
        if cert.ok:
            return idx, rows
        j = cert.bad_segment
        a, b = int(idx[j]), int(idx[min(j + 1, len(idx) - 1)])
        if b - a < 2:
            return None
        idx = np.insert(idx, j + 1, (a + b) // 2)
    return None


def try_tracked(
    ctx: PlanContext,
    ik: IKParams,
    control: NDArray,
    meta: Sequence[tuple[tuple[int, ...], NDArray]],
    stage: str,
) -> BezierPlan | None:
    """Track a batch of control polygons ``(K, m+2, 2)``; the first certified one wins.

    Candidates are taken in order (least deformation first): one at a time with the compiled
    kernel, which stops each curve at its failure, all together on the numpy path (the same
    winner).
    """
    count = _points_for(ctx, control)
    chunk = 1 if _jit.compiled() else len(control)
    tally = np.zeros(len(STATUSES), int)
    for lo in range(0, len(control), chunk):
        idx = np.arange(lo, min(lo + chunk, len(control)))
        plan = _first_certified(ctx, ik, control, meta, idx, count, stage, tally)
        if plan is not None:
            return plan
    told = ", ".join(f"{c} {s}" for s, c in zip(STATUSES, tally, strict=True) if c)
    ctx.reasons.append(f"{stage}: no tracked curve was certified ({told})")
    return None


def _first_certified(
    ctx: PlanContext,
    ik: IKParams,
    control: NDArray,
    meta: Sequence[tuple[tuple[int, ...], NDArray]],
    idx: NDArray,
    count: int,
    stage: str,
    tally: NDArray,
) -> BezierPlan | None:
    """The first of the candidates ``idx`` that tracks smoothly and certifies, else None."""
    for doubling in range(_MAX_DOUBLINGS + 1):
        tr = _track(ctx, control[idx], count, ik)
        ok = tr.status == TRACKED
        steps = np.nanmax(np.abs(np.diff(tr.q, axis=1)), axis=(-2, -1), initial=0.0)
        smooth = ok & (steps <= ctx.res)
        if doubling == 0:
            np.add.at(tally, tr.status, 1)
            _note_hits(ctx, tr)
        for c in np.flatnonzero(smooth):
            done = _certified(ctx, tr.q[c, : tr.rows[c]])
            if done is not None:
                rows_idx, rows = done
                t = np.minimum(rows_idx / (count - 1), 1.0)
                objs, kk = meta[int(idx[c])]
                plan = BezierPlan(
                    Trajectory(rows), "workspace", control[idx[c]], t, objs, kk, stage
                )
                return plan
        rough = ok & ~smooth
        if not rough.any():
            return None
        idx, count = idx[rough], 2 * count - 1
    return None


def _note_hits(ctx: PlanContext, tr: Tracked) -> None:
    """Remember the obstacles the collided curves hit (for the planner's added-obstacles stage)."""
    hit = np.flatnonzero(tr.status == COLLIDED)
    if hit.size == 0 or ctx.obs.m == 0:
        return
    q = tr.q[hit, tr.rows[hit] - 1]  # each curve's failing row
    per = ctx.obs.per_obstacle(q, exact_below=ctx.exact_below)
    ctx.hits |= {int(i) for i in np.flatnonzero(np.any(per <= ctx.margin, axis=0))}
