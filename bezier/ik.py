"""Differential inverse kinematics for redundant planar arms: damped least squares, null space.

The task is the end effector's position ``x(q)`` (``(2,)``, length units) with Jacobian ``J(q)``
(``(2, n)``, :meth:`elastic.geometry.arm.PlanarArm.jacobian`). One iteration toward a target ``x*``
(Wampler, "Manipulator inverse kinematic solutions based on vector formulations and damped
least-squares methods", IEEE SMC 1986; the secondary task by gradient projection, Liegeois 1977,
as the posture and collision-avoidance tasks of mink and pyroki are weighted below the frame
task):

    dq = J^T (J J^T + lambda^2 I)^{-1} e  +  N z,        e = x* - x(q),   N = I - J^+ J,
    z  = k_o sum_p J_p^T (d0 - d_p)^+ n_p  +  k_p (q_ref - q)  +  k_l (clip(q, lo + m, hi - m) - q)

with ``J^+ = J^T (J J^T)^{-1}`` (the exact pseudo-inverse, so ``J N = 0``: the secondary terms do
not move the end effector to first order). The obstacle term is minus the gradient of the
potential ``U = 1/2 sum_p max(d0 - d_p, 0)^2`` over the (link, obstacle) witness pairs ``p``
within the influence distance ``d0`` (``grad_q d_p = J_p^T n_p``, :mod:`elastic.strip.forces`): it
pushes the links away from the obstacles. The posture term pulls toward a reference
configuration, the limit term away from the joint limits (``m`` =
:data:`~bezier.ik_types.LIMIT_BAND` of each range), and the iterate is clipped to the limits. The
step is clamped to ``max_step`` rad (max-norm). Everything is batched over leading dimensions:
``K`` curves tracked at once. The tunables, limits and result types are in :mod:`bezier.ik_types`.

Near a singularity (``det(J J^T)`` below 1e-10 times its scale) the projector
(:func:`elastic.strip.task_consistent.project_null`, shared with the strip's task-consistent
option) uses
``(J J^T + lambda^2 I)^{-1}``: the secondary terms then move the end effector a little, which the
next iterations' task term corrects.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bezier import ik_compiled
from bezier.ik_types import (
    COLLIDED,
    HOMED,
    LIMIT_BAND,
    TRACKED,
    UNHOMED,
    UNREACHED,
    IKParams,
    Limits,
    Tracked,
    limits_of,
)
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.strip.task_consistent import project_null, solve2


def task_step(jac: NDArray, e: NDArray, damping: float) -> NDArray:
    """``(..., n)``: the damped least-squares step ``J^T (J J^T + lambda^2 I)^{-1} e``."""
    jjt = jac @ np.swapaxes(jac, -1, -2)
    jjt[..., 0, 0] += damping * damping
    jjt[..., 1, 1] += damping * damping
    return np.einsum("...xk,...x->...k", jac, solve2(jjt, e))


def obstacle_push(kernel: ClearanceKernel | None, q: NDArray, d0: float) -> NDArray:
    """``(..., n)``: ``sum_p J_p^T (d0 - d_p)^+ n_p``, minus the gradient of the potential.

    Zeros without obstacles or with none within ``d0``
    (:meth:`~elastic.geometry.clearance.ClearanceKernel.repulsion` with unit gain).
    """
    if kernel is None or kernel.m == 0:
        return np.zeros_like(q)
    flat = q.reshape(-1, q.shape[-1])
    _, ext = kernel.repulsion(flat, None, d0, 1.0)
    return np.zeros_like(q) if ext is None else ext.reshape(q.shape)


def iterate(
    arm: PlanarArm,
    kernel: ClearanceKernel | None,
    q: NDArray,
    target: NDArray,
    q_ref: NDArray,
    params: IKParams,
    limits: Limits,
    *,
    obstacle_gain: float | None = None,
    posture_gain: float | None = None,
    null: bool = True,
    push: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """One iteration from ``q (..., n)`` toward ``target (..., 2)``: ``(q_new, |e| before)``.

    ``q_ref (..., n)`` is the posture reference; the gains default to ``params``'. With
    ``null=False`` only the task step is taken (a correction: the null-space step's second-order
    motion of the end effector is removed by the next task step). ``push`` is
    :func:`obstacle_push` when the caller has it (measured here otherwise).
    """
    k_o = params.obstacle_gain if obstacle_gain is None else obstacle_gain
    k_p = params.posture_gain if posture_gain is None else posture_gain
    jac = arm.jacobian(q)
    e = target - arm.end_effector(q)
    if not null:
        dq = task_step(jac, e, params.damping)
        big = np.max(np.abs(dq), axis=-1, keepdims=True)
        q_new = q + dq * np.minimum(1.0, params.max_step / np.maximum(big, 1e-300))
        if limits.limited.any():
            q_new = np.clip(q_new, limits.lower, limits.upper)
        return q_new, np.hypot(e[..., 0], e[..., 1])
    z = k_p * (q_ref - q)
    if k_o:
        if push is None:
            push = obstacle_push(kernel, q, params.influence_distance)
        z = z + k_o * push
    if limits.limited.any():
        band = LIMIT_BAND * np.where(limits.limited, limits.upper - limits.lower, 0.0)
        lo, hi = limits.lower + band, limits.upper - band
        z = z + params.limit_gain * (np.clip(q, lo, hi) - q)
    dq = task_step(jac, e, params.damping)
    big = np.max(np.abs(dq), axis=-1, keepdims=True)
    dq *= np.minimum(1.0, params.max_step / np.maximum(big, 1e-300))
    nz = project_null(jac, z, params.damping)
    room = params.max_step - np.max(np.abs(dq), axis=-1, keepdims=True)
    big = np.max(np.abs(nz), axis=-1, keepdims=True)
    q_new = q + dq + nz * np.clip(room / np.maximum(big, 1e-300), 0.0, 1.0)
    if limits.limited.any():
        q_new = np.clip(q_new, limits.lower, limits.upper)
    return q_new, np.hypot(e[..., 0], e[..., 1])


def track(
    arm: PlanarArm,
    kernel: ClearanceKernel | None,
    points: NDArray,
    start: NDArray,
    goal: NDArray,
    params: IKParams,
    limits: Limits,
    margin: float = 0.0,
    home_gap_max: float = np.inf,
    first: int = 0,
    res: float = np.inf,
) -> Tracked:
    """Follow ``points (K, D, 2)`` from ``start (n,)`` (whose end effector is ``points[:, 0]``).

    Every point is reached by ``params.iterations`` iterations warm-started at the previous
    point's configuration (the last a task-only correction; the obstacle push measured once, at
    that configuration), the posture reference moving on the
    straight joint line ``start + s (goal - start)``, ``s = d / (D - 1)``. At the last point
    homing pulls the posture onto ``goal`` inside the self-motion manifold: up to
    ``params.home_iterations`` iterations with posture gain ``home_gain`` and no obstacle term,
    each followed by a correction, stopping once within 1e-9 rad of the goal. A curve stops at
    its first row with error above ``params.tolerance`` or clearance at most ``margin`` (exact
    below ``influence_distance``; ``margin`` should be below it), or fails homing when it ends
    more than ``home_gap_max`` rad from the goal. The winner is the first curve from index
    ``first`` on that is tracked with no joint step above ``res``. The compiled kernel
    (:mod:`bezier._kernels_ik`) follows the curves one by one from ``first``, each to its
    failure, and stops after the winner (the others: status -1); this numpy reference follows all
    together and masks what follows a failure: the same answer for the curves both tried.
    """
    from elastic import jit

    if jit.compiled() and (kernel is None or kernel._finite):
        return ik_compiled.track(arm, kernel, points, start, goal, params, limits, margin,
                                 home_gap_max, first, res)  # fmt: skip
    k, d = points.shape[:2]
    n = arm.n
    h_max = params.home_iterations
    q = np.broadcast_to(start, (k, n)).astype(float)
    out = np.full((k, d + h_max, n), np.nan)
    out[:, 0] = q
    for j in range(1, d):
        ref = start + (j / (d - 1)) * (goal - start)
        push = obstacle_push(kernel, q, params.influence_distance)  # once per point
        for i in range(params.iterations):  # the last one a task-only correction
            last_one = i == params.iterations - 1 and params.iterations > 1
            q, _e = iterate(
                arm, kernel, q, points[:, j], ref, params, limits, null=not last_one, push=push
            )
        out[:, j] = q
    last = points[:, -1]
    homing = np.ones(k, bool)
    rows = np.full(k, d)
    for h in range(h_max):
        homing &= ~(np.max(np.abs(q - goal), axis=-1) <= HOMED)
        if not homing.any():
            break
        q, _e = iterate(
            arm, kernel, q, last, goal, params, limits,
            obstacle_gain=0.0, posture_gain=params.home_gain,
        )  # fmt: skip
        q, _e = iterate(arm, kernel, q, last, goal, params, limits, null=False)
        out[homing, d + h] = q[homing]
        rows[homing] = d + h + 1
    target = np.concatenate((points, np.repeat(last[:, None], h_max, axis=1)), axis=1)
    error = np.hypot(*np.moveaxis(target - arm.end_effector(out), -1, 0))
    tr = _stop_at_failure(kernel, out, error, rows, goal, params, margin, home_gap_max)
    won = np.flatnonzero((tr.status == TRACKED) & (tr.steps <= res) & (np.arange(k) >= first))
    return tr._replace(winner=int(won[0]) if won.size else k)


def _stop_at_failure(
    kernel: ClearanceKernel | None,
    q: NDArray,
    error: NDArray,
    rows: NDArray,
    goal: NDArray,
    params: IKParams,
    margin: float,
    home_gap_max: float,
) -> Tracked:
    """Each curve cut after its first failing row (the reference's copy of the kernel's stop)."""
    k, total = error.shape
    valid = np.arange(total) < rows[:, None]
    clear = np.full((k, total), np.inf)
    if kernel is not None and kernel.m:
        clear[valid] = kernel.clearance(q[valid])
    unreached = valid & ~(error <= params.tolerance)
    collided = valid & ~(clear > margin)
    fail = unreached | collided
    status = np.full(k, TRACKED)
    for c in np.flatnonzero(fail.any(axis=1)):
        r = int(np.argmax(fail[c]))
        status[c] = UNREACHED if unreached[c, r] else COLLIDED
        rows[c] = r + 1
    ok = status == TRACKED
    end = q[np.arange(k), rows - 1]
    status[ok & ~(np.max(np.abs(end - goal), axis=-1) <= home_gap_max)] = UNHOMED
    valid = np.arange(total) < rows[:, None]
    q[~valid] = np.nan
    error[~valid] = np.nan
    steps = np.nanmax(np.abs(np.diff(q, axis=1)), axis=(-2, -1), initial=0.0)
    return Tracked(q, error, rows, status, steps, k)


def solve(
    arm: PlanarArm,
    target: NDArray,
    q0: NDArray,
    params: IKParams | None = None,
    kernel: ClearanceKernel | None = None,
    max_iterations: int = 200,
) -> tuple[NDArray, float]:
    """``(q, |e|)``: iterate from ``q0 (n,)`` toward ``target (2,)`` until ``|e| <= tolerance``.

    The posture reference is ``q0``; obstacles push when ``kernel`` is given. Returns the last
    iterate and its task error (the caller decides whether it is reached).
    """
    p = IKParams() if params is None else params
    lim = limits_of(arm)
    q = np.asarray(q0, dtype=float)
    for _ in range(max_iterations):
        e = float(np.hypot(*(target - arm.end_effector(q))))
        if e <= p.tolerance:
            return q, e
        q, _e = iterate(arm, kernel, q, target, np.asarray(q0, float), p, lim)
    return q, float(np.hypot(*(target - arm.end_effector(q))))
