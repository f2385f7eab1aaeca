"""The world's acceleration and jerk limits: what the arm can do with a commanded pose change.

The world (:class:`sim.world.World`) moves the arm by pose changes ``dq`` over steps ``h``; its
rate state is their finite-difference velocity, acceleration and jerk, starting at rest. Each
command is clamped by the discrete rule of :mod:`elastic.control.rate_clamp` (``|a| <= A``,
``|a - a_prev| <= J h`` per joint, for the arm's ``max_joint_accel`` and ``max_joint_jerk``), and
one asking for more than a limit is counted as a violation of it, once per command. An arm without
limits has its commands taken as they are.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.control.rate_clamp import clamp_step, exceeds
from elastic.geometry.arm import PlanarArm

__all__ = ["RATE_METRICS", "RateLimiter"]

RATE_METRICS: tuple[str, ...] = ("joint_speed", "joint_accel", "joint_jerk")
"""The metrics recorded every tick (``metrics/<name>``, :mod:`sim.schema`): the arm's largest
joint speed (rad/s), acceleration (rad/s^2) and jerk (rad/s^3) over the tick, by finite
differences of the configurations the world took (:attr:`sim.world.World.rates`, ``jerk``): what
an arm's ``max_joint_accel`` / ``max_joint_jerk`` bound."""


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
        dq = np.zeros_like(self.velocity)
        return clamp_step(dq, self.velocity, self.acceleration, h, self._accel, self._jerk)[0]

    def apply(self, dq: NDArray, h: float) -> tuple[NDArray, bool]:
        """``(dq_taken (n,), clamped)`` for the commanded pose change ``dq`` (rad) over ``h`` s;
        ``dq`` itself when nothing was clamped. Updates the state and the counts."""
        if self._accel is not None or self._jerk is not None:
            over_a, over_j = exceeds(
                dq, self.velocity, self.acceleration, h, self._accel, self._jerk
            )
            self.accel_violations += over_a
            self.jerk_violations += over_j
            dq, clamped = clamp_step(
                dq, self.velocity, self.acceleration, h, self._accel, self._jerk
            )
        else:
            clamped = False
        v = dq / h
        acc = (v - self.velocity) / h
        self.jerk = (acc - self.acceleration) / h
        self.velocity, self.acceleration = v, acc
        return dq, clamped
