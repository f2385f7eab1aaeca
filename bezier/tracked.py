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
goal exactly; the path through them must pass :func:`elastic.planners.certify.certify_path` (so it
is
collision-free between rows too), a failing segment getting the tracked configuration halfway
between its rows, until it passes or the segment joins neighbouring tracked configurations.

The families run in the order chord, paper, the joint-space curves of the improved variant
(cheap: no tracking), then the improved workspace families. Unlike the 2-link planner, which ranks
a whole batch by its least clearance, candidates are taken
in their order (the chord first, then the families' least deformation first) and the first that
certifies wins: tracking is the expensive part, and the compiled kernel stops a curve at its first
failure, so most candidates cost a fraction of a curve.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bezier.candidates import BezierPlan, PlanContext
from bezier.curve import bernstein
from bezier.ik import track
from bezier.ik_types import COLLIDED, STATUSES, TRACKED, IKParams, Tracked
from elastic import jit
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory

_MAX_DOUBLINGS = 2
_MIN_POINTS = 16
_MAX_POINTS = 512
_STEP_FRACTION = 0.5  # of res * sigma per point; 0.8 lost 2 of 10 benchmark queries (3-link)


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
    """How many points to track: the longest curve over ``res sigma / 2`` per point, ``sigma``
    the smaller least singular value of the end effector's Jacobian at start and goal (at
    least the last link's length): a joint step of about half the resolution per point."""
    pts = ctx.dense(control)  # (K, DENSE, 2)
    length = float(np.max(np.sum(np.hypot(*np.moveaxis(np.diff(pts, axis=1), -1, 0)), axis=-1)))
    step = _STEP_FRACTION * ctx.res * _sigma(ctx)
    return int(np.clip(np.ceil(length / step), _MIN_POINTS, _MAX_POINTS)) + 1


def _sigma(ctx: PlanContext) -> float:
    """``max(l_last, min(sigma_min(J(start)), sigma_min(J(goal))))``, once per plan."""
    cached = getattr(ctx, "_sigma", None)
    if cached is None:
        jac = ctx.arm.jacobian(np.stack((ctx.start, ctx.goal)))
        sigma = np.linalg.svd(jac, compute_uv=False)[:, -1].min()
        cached = max(float(ctx.arm.lengths[-1]), float(sigma))
        ctx._sigma = cached  # type: ignore[attr-defined]
    return cached


def _track(ctx: PlanContext, control: NDArray, count: int, ik: IKParams, first: int) -> Tracked:
    """The curves ``control (K, m+2, 2)`` tracked at ``count`` evenly spaced parameters, from
    candidate ``first`` on, up to the first smooth one (:func:`bezier.ik.track`)."""
    points = _basis(control.shape[-2] - 1, count) @ control  # (K, count, 2)
    return track(
        ctx.arm, ctx.obs, points, ctx.start, ctx.goal, ik, ctx.limits, ctx.margin, ctx.res,
        first, ctx.res,
    )  # fmt: skip


@functools.lru_cache(maxsize=64)
def _basis(degree: int, count: int) -> NDArray:
    """The Bernstein matrix ``(count, degree + 1)`` at ``count`` evenly spaced parameters."""
    out = bernstein(degree, np.linspace(0.0, 1.0, count))
    out.setflags(write=False)
    return out


def _rows(ctx: PlanContext, q: NDArray) -> NDArray:
    """Indices into the tracked configurations ``q (D, n)``: greedy on the cumulative max-norm
    travel ``s``, each row the last within ``res`` of travel of the previous one (so within
    ``res`` of it in every joint)."""
    steps = np.max(np.abs(np.diff(q, axis=0)), axis=-1)
    travel = np.concatenate(([0.0], np.cumsum(steps)))
    idx = [0]
    i, last = 0, len(q) - 1
    while i < last:
        j = int(np.searchsorted(travel, travel[i] + ctx.res, side="right")) - 1
        i = max(min(j, last), i + 1)
        idx.append(i)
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

    Candidates are taken in order (least deformation first), the curves whose end effector
    leaves the reachable annulus or enters an obstacle skipped untracked. The compiled kernel
    tracks them one by one up to the first smooth one; the numpy path tracks them all at once
    (the same winner). Curves tracked but with a joint step above the resolution are tracked
    again with twice the points, up to :data:`_MAX_DOUBLINGS` times.
    """
    tally = np.zeros(len(STATUSES), int)
    idx = np.flatnonzero(_plausible(ctx, control))
    tally[STATUSES.index("unreached")] += len(control) - idx.size
    count = _points_for(ctx, control)
    for _ in range(_MAX_DOUBLINGS + 1):
        if idx.size == 0:
            break
        plan, rough = _first_certified(ctx, ik, control, meta, idx, count, stage, tally)
        if plan is not None:
            return plan
        idx, count = rough, 2 * count - 1
    told = ", ".join(f"{c} {s}" for s, c in zip(STATUSES, tally, strict=True) if c)
    ctx.reasons.append(f"{stage}: no tracked curve was certified ({told})")
    return None


def _plausible(ctx: PlanContext, control: NDArray) -> NDArray:
    """``(K,)``: the curve's end effector stays in the reachable annulus and out of the circles
    inflated by the margin, at the dense parameters: necessary for a curve to be tracked."""
    pts = ctx.dense(control)  # (K, DENSE, 2)
    r = np.hypot(*np.moveaxis(pts - ctx.base, -1, 0))
    ok = np.all((r <= ctx.r_out * (1 + 1e-9)) & (r >= ctx.r_in * (1 - 1e-9)), axis=-1)
    circles = [o for o in ctx.scene.obstacles if isinstance(o, Circle)]
    if circles:
        c = np.array([o.center for o in circles])
        rad = np.array([o.radius for o in circles]) + ctx.margin
        d = np.hypot(*np.moveaxis(pts[:, :, None] - c, -1, 0)) - rad  # (K, DENSE, M)
        ok &= np.all(d > 0, axis=(-2, -1))
    return ok


def _first_certified(
    ctx: PlanContext,
    ik: IKParams,
    control: NDArray,
    meta: Sequence[tuple[tuple[int, ...], NDArray]],
    idx: NDArray,
    count: int,
    stage: str,
    tally: NDArray,
) -> tuple[BezierPlan | None, NDArray]:
    """The first of the candidates ``idx`` that tracks smoothly and certifies (else None), and
    the candidates tracked with too large a step."""
    first, tr = 0, None
    rough = np.zeros(idx.size, bool)
    while first < idx.size:
        if tr is None or jit.compiled():  # the numpy path has tracked them all already
            tr = _track(ctx, control[idx], count, ik, first)
        won = np.flatnonzero(
            (tr.status == TRACKED) & (tr.steps <= ctx.res) & (np.arange(idx.size) >= first)
        )
        c = int(won[0]) if won.size else idx.size
        tried = slice(first, c + 1)
        np.add.at(tally, tr.status[tried][tr.status[tried] >= 0], 1)
        rough[tried] = (tr.status[tried] == TRACKED) & ~(tr.steps[tried] <= ctx.res)
        _note_hits(ctx, tr, tried)
        if c == idx.size:
            break
        done = _certified(ctx, tr.q[c, : tr.rows[c]])
        if done is not None:
            rows_idx, rows = done
            t = np.minimum(rows_idx / (count - 1), 1.0)
            objs, kk = meta[int(idx[c])]
            plan = BezierPlan(Trajectory(rows), "workspace", control[idx[c]], t, objs, kk, stage)
            return plan, idx[:0]
        first = c + 1
    return None, idx[rough]


def _note_hits(ctx: PlanContext, tr: Tracked, tried: slice) -> None:
    """Remember the obstacles the collided curves hit (for the planner's added-obstacles stage)."""
    hit = np.arange(len(tr.status))[tried][tr.status[tried] == COLLIDED]
    if hit.size == 0 or ctx.obs.m == 0:
        return
    q = tr.q[hit, tr.rows[hit] - 1]  # each curve's failing row
    per = ctx.obs.per_obstacle(q, exact_below=ctx.exact_below)
    ctx.hits |= {int(i) for i in np.flatnonzero(np.any(per <= ctx.margin, axis=0))}
