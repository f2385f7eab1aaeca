"""Certifying that a piecewise-linear joint-space path is collision-free between its rows.

The bound (Quinlan & Khatib 1993, the "bubble"; ELASTIC_STRIPS.md): along the straight joint-space
segment from q_a to q_b no point of the arm moves more than ``D = sum_k R_k |q_b,k - q_a,k|``, with
R_k the reach beyond joint k. Obstacles moving at most ``v_max`` travel at most
``v_max |t_b - t_a|`` in the segment's time. With rho the signed clearance, the segment is free when

    D + v_max |t_b - t_a| < rho(q_a, t_a) + rho(q_b, t_b).

Segments that fail the test are bisected (the midpoint's clearance is computed) until every piece
passes, a sampled configuration touches an obstacle, or the depth limit is reached.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic._validate import as_float_array, positive
from elastic.arm import PlanarArm
from elastic.errors import InputError
from elastic.scene import Scene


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
    """``(...)``: ``sum_k R_k |dq_k|``, the most any arm point moves along the segment ``dq``."""
    return np.abs(dq) @ arm.reach


def certify_path(
    arm: PlanarArm,
    scene: Scene,
    configs: ArrayLike,
    times: ArrayLike | None = None,
    *,
    margin: float = 0.0,
    max_depth: int = 10,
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
    """
    q = as_float_array(configs, "configs", (None, arm.n))
    if len(q) == 0:
        raise InputError("configs must hold at least one configuration")
    t = None if times is None else as_float_array(times, "times", (len(q),))
    positive(margin, "margin", allow_zero=True)
    if int(max_depth) != max_depth or max_depth < 0:
        raise InputError(f"max_depth must be a non-negative integer, got {max_depth!r}")
    vmax = scene.max_speed if t is not None else 0.0
    rho = scene.clearance(arm, q, t) - margin
    min_c = float(np.min(rho)) + margin if rho.size else np.inf
    bad_rows = np.flatnonzero(rho <= 0)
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
        need = bubble_bound(arm, qb - qa) + vmax * np.abs(tb - ta) >= ra + rb
        if not np.any(need):
            return Certificate(True, -1, min_c, rho + margin)
        seg, qa, qb, ta, tb, ra, rb = (x[need] for x in (seg, qa, qb, ta, tb, ra, rb))
        qm, tm = 0.5 * (qa + qb), 0.5 * (ta + tb)
        rm = scene.clearance(arm, qm, tm if t is not None else None) - margin
        min_c = min(min_c, float(rm.min()) + margin)
        if np.any(rm <= 0):
            return Certificate(False, int(seg[rm <= 0].min()), min_c, rho + margin)
        seg = np.concatenate((seg, seg))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ta, tb = np.concatenate((ta, tm)), np.concatenate((tm, tb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return Certificate(False, int(seg.min()), min_c, rho + margin)
