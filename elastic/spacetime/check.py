"""Certifying a continuation: a timed motion clear of the inflated prediction, densely in time.

The motion (:class:`~elastic.spacetime.timed.TimedMotion`) is checked against the obstacles as
predicted (:meth:`elastic.Scene.predict`), each with the margin δ_j(τ) of
:mod:`elastic.spacetime.margin`, through the per-obstacle margins ``m_j(q, t) = d_j(q, t) -
δ_j(t)`` and the arm's own column (self-distance, joint limits). Every row must have every
``m_j > 0``; between rows the bubble bound certifies (Quinlan & Khatib, "Elastic Bands", ICRA
1993, as :func:`elastic.certify_path`, here per obstacle and with the margin's growth): on the
piece ``(t_a, q_a) -> (t_b, q_b)`` no arm point moves more than ``D = sum_k R_k |q_b,k - q_a,k|``
(:attr:`elastic.PlanarArm.reach`) and obstacle j's predicted position no more than
``v_j (t_b - t_a)`` (``v_j`` its speed bound, :attr:`elastic.Scene.speeds`), while δ_j, which
never decreases, stays below ``δ_j(t_b)``; so every configuration of the piece is clear when

    D + v_j (t_b - t_a) + δ_j(t_b) - δ_j(t_a) < m_j(a) + m_j(b)   for every column j

(the self column with ``v = δ = 0``: the self-distance obeys the same ``D``). A piece that fails
is bisected (its midpoint in q and t measured) up to ``max_depth`` levels. A NaN anywhere fails
(every test is written ``bound < value``). A motion between two rows inside the joint limits stays
inside them (the limits' box is convex), so the limits are checked at the rows.

The numpy reference (:func:`check_reference`) and the compiled kernel
(:mod:`elastic.spacetime.check_kernels`) give the same verdicts (``tests/test_spacetime_check``).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.errors import InputError
from elastic.geometry import clearance_compiled
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.scene import Scene
from elastic.spacetime.margin import Margin, column_margins, column_params, delta_of
from elastic.spacetime.timed import TimedMotion


class ContinuationCheck(NamedTuple):
    """The verdict on a continuation.

    Attributes:
        ok: every row and every segment is certified clear of the inflated prediction.
        first_bad_time: s, the start of the first segment not certified (``+inf`` when ok): the
            motion is certified on ``[0, first_bad_time]`` (a row in collision fails the
            segments on both sides of it; row 0 in collision gives 0 and nothing certified).
        min_margin: length units, the least margin ``min_j m_j`` at the rows (NaN when one is
            NaN, -inf for a row outside the joint limits).
    """

    ok: bool
    first_bad_time: float
    min_margin: float


_writable = jit.kernel_array


def compiled_geometry(arm: PlanarArm, scene: Scene) -> tuple | None:
    """The compiled kernels' arm and scene arguments ``(lengths, base, radii, circles, polygons,
    sat, pairs)``, or None when the compiled path cannot be taken: numba off, a scene with a
    non-finite number (NaN handling is the reference's), or a kernel that is not the real
    :class:`~elastic.geometry.clearance.ClearanceKernel` (a test double)."""
    if not jit.compiled():
        return None
    kern = scene.kernel(arm)
    if not isinstance(kern, ClearanceKernel) or not kern._finite:
        return None
    lengths, base, radii, circles, polygons, sat, _ = clearance_compiled._args(kern)
    pairs = _writable(arm.self_pairs.reshape(-1, 2), np.int64)
    return lengths, base, radii, circles, polygons, sat, pairs


def certify_continuation(
    arm: PlanarArm,
    scene: Scene,
    motion: TimedMotion,
    margin: Margin | None = None,
    *,
    max_depth: int = 10,
) -> ContinuationCheck:
    """Whether ``motion`` (times from the snapshot of ``scene``) stays clear of the prediction
    inflated by ``margin`` (default :class:`Margin`) at its rows and between them (module
    docstring); compiled when the kernels are on.

    Args:
        arm, scene: the robot and the obstacle snapshot with its prediction.
        motion: the continuation, ``motion.n == arm.n``.
        margin: δ(τ).
        max_depth: bisection levels per segment (>= 0; at most ``2^max_depth`` pieces).

    Raises:
        InputError: wrong types, a motion for another number of joints, a bad ``max_depth``.
    """
    margin = _inputs(arm, scene, motion, margin)
    if int(max_depth) != max_depth or max_depth < 0:
        raise InputError(f"max_depth must be a non-negative integer, got {max_depth!r}")
    geo = compiled_geometry(arm, scene)
    if geo is None:
        return check_reference(arm, scene, motion.times, motion.configs, margin, int(max_depth))
    from elastic.spacetime import check_kernels

    eps, fv, ha, speed = column_params(scene, margin)
    kernel: Any = check_kernels.check  # a numba dispatcher
    ok, bad, low = kernel(_writable(motion.times), _writable(motion.configs), geo,
                          _writable(arm.reach), speed, eps, fv, ha, _writable(arm.lower),
                          _writable(arm.upper), int(max_depth))  # fmt: skip
    return ContinuationCheck(bool(ok), float(bad), float(low))


class ContinuationChecker:
    """:func:`certify_continuation` bound to one arm, scene and margin: the compiled kernel's
    arm and scene arguments and the margin's columns are prepared once, so that the several
    candidates of one control tick cost only the kernel each (validated inputs: ``motion`` a
    :class:`TimedMotion` of ``arm.n`` joints).

    Args:
        arm, scene, margin, max_depth: as for :func:`certify_continuation`.
    """

    def __init__(
        self, arm: PlanarArm, scene: Scene, margin: Margin | None = None, max_depth: int = 10
    ) -> None:
        self.arm, self.scene = arm, scene
        self.margin = _context(arm, scene, margin)
        if int(max_depth) != max_depth or max_depth < 0:
            raise InputError(f"max_depth must be a non-negative integer, got {max_depth!r}")
        self.max_depth = int(max_depth)
        self._geo = compiled_geometry(arm, scene)
        if self._geo is not None:
            eps, fv, ha, speed = column_params(scene, self.margin)
            self._bound = (_writable(arm.reach), speed, eps, fv, ha, _writable(arm.lower),
                           _writable(arm.upper), self.max_depth)  # fmt: skip

    def check(self, motion: TimedMotion) -> ContinuationCheck:
        """The verdict on ``motion`` (times from the scene's snapshot)."""
        if self._geo is None:
            return check_reference(self.arm, self.scene, motion.times, motion.configs,
                                   self.margin, self.max_depth)  # fmt: skip
        from elastic.spacetime import check_kernels

        kernel: Any = check_kernels.check  # a numba dispatcher
        ok, bad, low = kernel(_writable(motion.times), _writable(motion.configs), self._geo,
                              *self._bound)  # fmt: skip
        return ContinuationCheck(bool(ok), float(bad), float(low))

    def verdict(self, motion: TimedMotion) -> ContinuationCheck:
        """:meth:`check`'s ``ok`` and ``first_bad_time``, stopping at the first bad row or
        segment; ``min_margin`` is then the least over the rows reached (every row when ok;
        compiled; the reference measures every row)."""
        if self._geo is None:
            return self.check(motion)
        from elastic.spacetime import check_kernels

        kernel: Any = check_kernels.verdict  # a numba dispatcher
        ok, bad, low = kernel(_writable(motion.times), _writable(motion.configs), self._geo,
                              *self._bound)  # fmt: skip
        return ContinuationCheck(bool(ok), float(bad), float(low))


def _inputs(arm: Any, scene: Any, motion: Any, margin: Any) -> Margin:
    margin = _context(arm, scene, margin)
    if not isinstance(motion, TimedMotion):
        raise InputError(f"motion must be a TimedMotion, got {type(motion).__name__}")
    if motion.n != arm.n:
        raise InputError(f"the motion has {motion.n} joints, the arm {arm.n}")
    return margin


def _context(arm: Any, scene: Any, margin: Any) -> Margin:
    """The margin (default :class:`Margin`) after checking the arm, scene and margin types."""
    if not isinstance(arm, PlanarArm):
        raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
    if not isinstance(scene, Scene):
        raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
    if margin is None:
        return Margin()
    if not isinstance(margin, Margin):
        raise InputError(f"margin must be a Margin, got {type(margin).__name__}")
    return margin


def piece_bounds(
    arm: PlanarArm, params: tuple, ta: NDArray, tb: NDArray, qa: NDArray, qb: NDArray
) -> NDArray:
    """``(P, C)``: ``D + v_j (t_b - t_a) + δ_j(t_b) - δ_j(t_a)`` of pieces ``(P,)`` (module
    docstring), ``params`` the columns' :func:`~elastic.spacetime.margin.column_params`."""
    eps, fv, ha, speed = params
    d = np.zeros(len(qa))
    for i, r in enumerate(arm.reach.tolist()):  # joint by joint, as the kernel sums
        d = d + r * np.abs(qb[:, i] - qa[:, i])
    grow = delta_of(eps, fv, ha, tb[:, None]) - delta_of(eps, fv, ha, ta[:, None])
    return d[:, None] + speed * (tb - ta)[:, None] + grow


def check_reference(
    arm: PlanarArm,
    scene: Scene,
    times: NDArray,
    q: NDArray,
    margin: Margin,
    max_depth: int,
) -> ContinuationCheck:
    """The numpy reference of :func:`certify_continuation` (validated inputs): the rows, then
    the segments before the first bad row bisected breadth first, all at once."""
    cols = column_margins(arm, scene, q, times, margin)  # (K, C)
    params = column_params(scene, margin)
    rows = len(times)
    low = float(np.min(cols)) if cols.size else math.inf  # NaN propagates
    bad_rows = np.flatnonzero(~np.all(cols > 0, axis=1))
    first_row = int(bad_rows[0]) if bad_rows.size else rows
    count = rows - 1 if first_row == rows else max(first_row - 1, 0)
    failed = _first_failed(arm, scene, margin, params, times, q, cols, count, max_depth)
    if failed is not None:
        return ContinuationCheck(False, float(times[failed]), low)
    if first_row < rows:
        return ContinuationCheck(False, float(times[max(first_row - 1, 0)]), low)
    return ContinuationCheck(True, math.inf, low)


def _first_failed(
    arm: PlanarArm,
    scene: Scene,
    margin: Margin,
    params: tuple,
    times: NDArray,
    q: NDArray,
    cols: NDArray,
    count: int,
    max_depth: int,
) -> int | None:
    """The first of segments ``0 .. count - 1`` that bisection does not certify, or None."""
    seg = np.arange(count)
    ta, tb, qa, qb = times[:count], times[1 : count + 1], q[:count], q[1 : count + 1]
    ma, mb = cols[:count], cols[1 : count + 1]
    worst: int | None = None
    for depth in range(max_depth + 1):
        need = ~np.all(piece_bounds(arm, params, ta, tb, qa, qb) < ma + mb, axis=1)
        if worst is not None:  # pieces of later segments no longer matter
            need &= seg < worst
        if not need.any():
            break
        seg, ta, tb, qa, qb, ma, mb = (x[need] for x in (seg, ta, tb, qa, qb, ma, mb))
        if depth == max_depth:
            worst = int(seg.min()) if worst is None else min(worst, int(seg.min()))
            break
        qm, tm = 0.5 * (qa + qb), 0.5 * (ta + tb)
        mm = column_margins(arm, scene, qm, tm, margin)
        hit = ~np.all(mm > 0, axis=1)
        if hit.any():
            first = int(seg[hit].min())
            worst = first if worst is None else min(worst, first)
            keep = ~hit & (seg < worst)
            seg, ta, tb, qa, qb, ma, mb, qm, tm, mm = (
                x[keep] for x in (seg, ta, tb, qa, qb, ma, mb, qm, tm, mm)
            )
        seg = np.concatenate((seg, seg))
        ta, tb = np.concatenate((ta, tm)), np.concatenate((tm, tb))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ma, mb = np.concatenate((ma, mm)), np.concatenate((mm, mb))
    return worst
