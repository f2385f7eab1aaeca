"""Certifying that joint-space motions are collision-free between their rows: paths, single motions.

The bound (Quinlan & Khatib, "Elastic Bands", ICRA 1993, the "bubble"): along the straight
joint-space segment from q_a to q_b no point of the arm moves more than
``D = sum_k R_k |q_b,k - q_a,k|`` (:func:`bubble_bound`), with R_k the reach beyond joint k.
Obstacles moving at most ``v_max`` travel at most ``v_max |t_b - t_a|`` in the segment's time.
With rho the signed clearance, the segment is free when

    D + v_max |t_b - t_a| < rho(q_a, t_a) + rho(q_b, t_b).

Segments that fail the test are bisected (the midpoint's clearance is computed) until every piece
passes, a sampled configuration touches an obstacle, or the depth limit is reached.

:func:`certify_path` certifies a path against the constant-velocity prediction of the obstacles;
:func:`certify_motion` certifies one motion against *any* obstacle motion below the scene's fastest
speed. A nan clearance counts as collision in both (every test is written ``not rho > bound``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.validate import as_float_array, positive


class Certificate(NamedTuple):
    """The verdict on a path.

    Attributes:
        ok: every segment is certified collision-free.
        bad_segment: index j of the first segment ``q_j -> q_{j+1}`` not certified (-1 when ok,
            or the row index when a single-row path is in collision).
        min_clearance: smallest clearance seen at the rows and bisection points (length units).
        clearance: ``(N,)`` clearance at each row.
    """

    ok: bool
    bad_segment: int
    min_clearance: float
    clearance: NDArray


def bubble_bound(arm: PlanarArm, dq: NDArray) -> NDArray:
    """``(...)``: ``D = sum_k R_k |dq_k|``, the most any arm point moves along the segment ``dq``.

    ``dq`` is ``(..., n)``; ``R_k = arm.reach[k]`` the reach beyond joint k (Quinlan & Khatib
    1993). The one copy of the bound: the path and motion certificates and the strip's bubbles
    use it.
    """
    return np.abs(dq) @ arm.reach


def certify_path(
    arm: PlanarArm,
    scene: Scene,
    configs: ArrayLike,
    times: ArrayLike | None = None,
    *,
    margin: float = 0.0,
    max_depth: int = 10,
    clearance: NDArray | None = None,
) -> Certificate:
    """Check that the arm never touches an obstacle along ``configs (N, n)``.

    Args:
        arm, scene: the robot and the obstacles.
        configs: ``(N, n)`` rows of a piecewise-linear joint-space path.
        times: optional ``(N,)`` time offsets (s) from the scene's snapshot: each configuration is
            checked against the obstacles predicted at its time, and the bound grows by the
            obstacles' travel. ``None`` treats the scene as static.
        margin: required clearance (length units, >= 0) everywhere along the path.
        max_depth: bisection depth per segment (2^depth pieces at most).
        clearance: ``(N,)`` the rows' clearance at their times if known (trusted, not
            re-measured: ``scene.clearance(arm, configs, times)``, e.g. from one batched call).
    """
    q = as_float_array(configs, "configs", (None, arm.n))
    if len(q) == 0:
        raise InputError("configs must hold at least one configuration")
    t = None if times is None else as_float_array(times, "times", (len(q),))
    positive(margin, "margin", allow_zero=True)
    if int(max_depth) != max_depth or max_depth < 0:
        raise InputError(f"max_depth must be a non-negative integer, got {max_depth!r}")
    vmax = scene.max_speed if t is not None else 0.0
    rho = (scene.clearance(arm, q, t) if clearance is None else clearance) - margin
    min_c = float(np.min(rho)) + margin if rho.size else np.inf
    bad_rows = np.flatnonzero(~(rho > 0))  # nan counts as collision
    if len(q) == 1 or bad_rows.size:
        if bad_rows.size:
            j = int(bad_rows[0])
            return Certificate(False, max(j - 1, 0) if len(q) > 1 else j, min_c, rho + margin)
        return Certificate(True, -1, min_c, rho + margin)

    # Work list of pieces: (segment index, q_a, q_b, t_a, t_b, rho_a, rho_b).
    seg: NDArray = np.arange(len(q) - 1)
    qa: NDArray = q[:-1]
    qb: NDArray = q[1:]
    ta: NDArray = np.zeros(len(seg)) if t is None else t[:-1]
    tb: NDArray = np.zeros(len(seg)) if t is None else t[1:]
    ra: NDArray = rho[:-1]
    rb: NDArray = rho[1:]
    for _ in range(max_depth + 1):
        need = ~(bubble_bound(arm, qb - qa) + vmax * np.abs(tb - ta) < ra + rb)
        if not np.any(need):
            return Certificate(True, -1, min_c, rho + margin)
        seg, qa, qb, ta, tb, ra, rb = (x[need] for x in (seg, qa, qb, ta, tb, ra, rb))
        qm, tm = 0.5 * (qa + qb), 0.5 * (ta + tb)
        rm = scene.clearance(arm, qm, tm if t is not None else None) - margin
        min_c = min(min_c, float(rm.min()) + margin)
        hit = ~(rm > 0)
        if np.any(hit):
            return Certificate(False, int(seg[hit].min()), min_c, rho + margin)
        seg = np.concatenate((seg, seg))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ta, tb = np.concatenate((ta, tm)), np.concatenate((tm, tb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return Certificate(False, int(seg.min()), min_c, rho + margin)


def certify_motion(
    arm: PlanarArm,
    scene: Scene,
    q_a: NDArray,
    q_b: NDArray,
    duration: float,
    *,
    margin: float = 0.0,
    rho_a: float | None = None,
    max_depth: int = 8,
    rho_b: float | None = None,
) -> bool:
    """True when the straight motion ``q_a -> q_b`` over ``duration`` seconds is collision-free.

    The arm moves linearly in time, ``q(tau) = q_a + (tau / duration)(q_b - q_a)``. Obstacles may
    move in any way at speed at most ``v_max = scene.max_speed``, so at time tau each is within
    ``v_max tau`` of where the snapshot shows it. For a piece ``[f_a, f_b]`` of the motion (times
    ``t_a <= t_b``) with static clearances ``rho_a, rho_b`` at its ends and bubble bound
    ``D = sum_k R_k |dq_k|`` (:func:`bubble_bound`), every configuration on it has static
    clearance at least ``(rho_a + rho_b - D) / 2``, hence the piece is free with ``margin`` when

        D + 2 v_max t_b + 2 margin < rho_a + rho_b.

    Failing pieces are bisected up to ``max_depth`` times. ``rho_a`` is the static clearance at
    ``q_a`` when the caller knows it; with it, a motion with ``D + v_max duration + margin < rho_a``
    is certified without any geometry call (``rho_b >= rho_a - D``). A nan clearance (given or
    measured) fails the motion.

    Args:
        arm, scene: the robot and the obstacles (snapshot and speed bound).
        q_a, q_b: ``(n,)`` start and end configurations (rad).
        duration: s (>= 0), the motion's time.
        margin: length units (>= 0), clearance the motion must keep.
        rho_a: the static clearance at ``q_a`` if known (trusted, not re-measured).
        rho_b: the static clearance at ``q_b`` if known (trusted; used only with ``rho_a``).
        max_depth: bisection levels (at most ``2^max_depth`` pieces).
    """
    v_max = scene.max_speed
    dq = q_b - q_a
    d_full = float(bubble_bound(arm, dq))
    if rho_a is not None and d_full + v_max * duration + margin < rho_a:
        return True
    if rho_a is None:
        rho = scene.clearance(arm, np.stack((q_a, q_b)))
        ra0, rb0 = float(rho[0]), float(rho[1])
    else:
        ra0 = rho_a
        rb0 = float(scene.clearance(arm, q_b)) if rho_b is None else rho_b
    if not (ra0 > margin and rb0 > margin + v_max * duration):  # nan fails
        return False
    fa, fb = np.zeros(1), np.ones(1)
    ra, rb = np.array([ra0]), np.array([rb0])
    for _ in range(max_depth + 1):
        need = ~(d_full * (fb - fa) + 2 * v_max * duration * fb + 2 * margin < ra + rb)
        if not np.any(need):
            return True
        fa, fb, ra, rb = fa[need], fb[need], ra[need], rb[need]
        fm = 0.5 * (fa + fb)
        rm = scene.clearance(arm, q_a + fm[:, None] * dq)
        if not np.all(rm > margin + v_max * duration * fm):  # nan fails
            return False
        fa, fb = np.concatenate((fa, fm)), np.concatenate((fm, fb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return False
