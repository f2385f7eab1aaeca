"""The world's acceleration and jerk limits: what the arm can do with a commanded pose change.

The world (:class:`sim.world.World`) moves the arm by pose changes ``dq`` over steps ``h``. Its
own state is the finite-difference velocity, acceleration and jerk of the poses it took,

    v_k = dq_k / h,   a_k = (v_k - v_{k-1}) / h,   j_k = (a_k - a_{k-1}) / h,

starting at rest (``v = a = 0``). So ``a_k`` is exactly the configurations' second difference
``(q_k - 2 q_{k-1} + q_{k-2}) / h^2``. A command asks for ``a = (dq / h - v) / h``; per joint, the
limits allow ``|a| <= A`` (the arm's ``max_joint_accel``) and ``|a - a_prev| <= J h`` (its
``max_joint_jerk``). The command is clamped into both boxes (they intersect, ``a_prev`` being
inside the first) and the pose change becomes ``(v + a h) h``. A command that asks for more than a
limit by more than :data:`TOLERANCE` (relative, for the rounding of the differences) is counted
as a violation of it, once per command. An arm without limits has its commands taken as they are.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm

__all__ = ["TOLERANCE", "RateLimiter"]

TOLERANCE = 1e-6
"""Relative slack of a violation: ``|a| > A (1 + TOLERANCE)`` (the same for the jerk); the
differences of a command that respects a limit exactly round to within it."""


class RateLimiter:
    """The arm's rate state in the world, and the clamp of each command (module docstring).

    Attributes:
        velocity, acceleration, jerk: ``(n,)`` the last step's finite differences (rad/s,
            rad/s^2, rad/s^3).
        accel_violations, jerk_violations: commands that asked for more than the limit.
    """

    def __init__(self, arm: PlanarArm) -> None:
        self._accel = arm.max_joint_accel
        self._jerk = arm.max_joint_jerk
        self.reset(arm.n)
        self.accel_violations = 0
        self.jerk_violations = 0

    def reset(self, n: int) -> None:
        """At rest (a teleport): zero velocity, acceleration and jerk."""
        self.velocity = np.zeros(n)
        self.acceleration = np.zeros(n)
        self.jerk = np.zeros(n)

    def braking(self, h: float) -> NDArray:
        """``(n,)`` the pose change over ``h`` s of the hardest stop the limits allow (the clamp of
        ``dq = 0``); the state is not changed."""
        saved = (self.velocity, self.acceleration, self.jerk)
        counts = (self.accel_violations, self.jerk_violations)
        dq, _ = self.apply(np.zeros_like(self.velocity), h)
        self.velocity, self.acceleration, self.jerk = saved
        self.accel_violations, self.jerk_violations = counts
        return dq

    def apply(self, dq: NDArray, h: float) -> tuple[NDArray, bool]:
        """``(dq_taken (n,), clamped)`` for the commanded pose change ``dq`` (rad) over ``h`` s;
        ``dq`` itself when nothing was clamped. Updates the state and the counts."""
        asked = (dq / h - self.velocity) / h
        a = asked
        clamped = False
        if self._jerk is not None:
            step = self._jerk * h
            lo, hi = self.acceleration - step, self.acceleration + step
            if np.any(np.abs(asked - self.acceleration) > step * (1 + TOLERANCE)):
                self.jerk_violations += 1
            if np.any((a < lo) | (a > hi)):
                a, clamped = np.clip(a, lo, hi), True
        if self._accel is not None:
            if np.any(np.abs(asked) > self._accel * (1 + TOLERANCE)):
                self.accel_violations += 1
            if np.any(np.abs(a) > self._accel):
                a, clamped = np.clip(a, -self._accel, self._accel), True
        taken = (self.velocity + a * h) * h if clamped else dq
        v = taken / h
        acc = (v - self.velocity) / h
        self.jerk = (acc - self.acceleration) / h
        self.velocity, self.acceleration = v, acc
        return taken, clamped
