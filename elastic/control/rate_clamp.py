"""The discrete rule of acceleration and jerk limits, shared by the world and the command filter.

A motion sampled every ``h`` s with pose changes ``dq_k`` has the finite-difference state

    v_k = dq_k / h,   a_k = (v_k - v_{k-1}) / h,   j_k = (a_k - a_{k-1}) / h,

so ``a_k`` is the configurations' second difference ``(q_k - 2 q_{k-1} + q_{k-2}) / h^2`` and
``j_k`` their third over ``h^3``. A pose change asks for ``a = (dq / h - v) / h``; per joint the
limits allow ``|a| <= A`` and ``|a - a_prev| <= J h``. :func:`clamp_step` clamps ``a`` into both
boxes (they intersect: ``a_prev`` is inside the first) and gives the pose change ``(v + a h) h``;
:func:`exceeds` tells a request beyond a limit by more than :data:`TOLERANCE` (relative: the
differences of a motion that respects a limit exactly round to within it). The world
(:mod:`sim.rate_limits`) enforces this rule and the filter
(:class:`~elastic.control.command_filter.CommandFilter`) keeps to it, so a filtered command is never
clamped.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["FILTER_SLACK", "TOLERANCE", "clamp_step", "exceeds"]

TOLERANCE = 1e-6
"""Relative slack of a violation: ``|a| > A (1 + TOLERANCE)``, and the same for the jerk."""

FILTER_SLACK = 1e-8
"""Relative slack under which the command filter leaves its own step unclamped (the rounding of a
profile that keeps a limit exactly); well inside :data:`TOLERANCE`, so never a violation."""


def exceeds(
    dq: NDArray, v: NDArray, a: NDArray, h: float, accel: NDArray | None, jerk: NDArray | None
) -> tuple[bool, bool]:
    """``(accel exceeded, jerk exceeded)`` by the pose change ``dq (n,)`` over ``h`` s from the
    finite-difference velocity ``v`` and acceleration ``a`` (module docstring)."""
    asked = (dq / h - v) / h
    over_a = accel is not None and bool(np.any(np.abs(asked) > accel * (1 + TOLERANCE)))
    over_j = jerk is not None and bool(np.any(np.abs(asked - a) > jerk * h * (1 + TOLERANCE)))
    return over_a, over_j


def clamp_step(
    dq: NDArray,
    v: NDArray,
    a: NDArray,
    h: float,
    accel: NDArray | None,
    jerk: NDArray | None,
    slack: float = 0.0,
) -> tuple[NDArray, bool]:
    """``(dq_taken (n,), clamped)``: the pose change the limits allow for ``dq`` over ``h`` s
    from the finite-difference state ``v``, ``a`` (``dq`` itself when nothing is clamped).
    With ``slack`` (relative), a request beyond a limit by less than that is left as it is."""
    asked = (dq / h - v) / h
    clamped = False
    if jerk is not None:
        step = jerk * h
        if np.any(np.abs(asked - a) > step * (1 + slack)):
            asked, clamped = np.clip(asked, a - step, a + step), True
    if accel is not None and np.any(np.abs(asked) > accel * (1 + slack)):
        asked, clamped = np.clip(asked, -accel, accel), True
    return ((v + asked * h) * h if clamped else dq), clamped
