"""The values :mod:`bezier.ik` and its compiled path share: tunables, joint limits, the result.

:class:`IKParams` (the gains of the equation in :mod:`bezier.ik`'s docstring), :class:`Limits`
(the arm's joint limits as arrays), :class:`Tracked` (what tracking a batch of curves returns)
and its status codes. Both :mod:`bezier.ik` (the numpy reference) and :mod:`bezier.ik_compiled`
(the numba kernel of :mod:`bezier._kernels_ik`) read them from here, so neither imports the other
for its types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm

LIMIT_BAND = 0.05
"""Fraction of a limited joint's range, at each end, in which the limit term pushes inward."""
HOMED = 1e-9
"""rad: homing stops once every tracked posture is this close to the goal."""


@dataclass(frozen=True)
class IKParams:
    """Tunables of the redundancy-resolving IK (:mod:`bezier.ik`'s docstring for the equation).

    Attributes:
        damping: ``lambda`` (length units, > 0) of the damped least-squares task step.
        obstacle_gain: ``k_o`` (rad per length^2 per iteration, >= 0).
        influence_distance: ``d0`` (length units, > 0): farther pairs exert nothing.
        posture_gain: ``k_p`` (per iteration, in [0, 1]).
        limit_gain: ``k_l`` (per iteration, in [0, 1]).
        max_step: rad (> 0), the largest change of any joint per iteration.
        iterations: iterations per tracked point (integer >= 1).
        tolerance: length units (> 0): a point is reached when ``|e| <= tolerance``.
        home_iterations: iterations (integer >= 0) at the last point pulling the posture onto
            the goal configuration (posture gain ``home_gain``, no obstacle term).
        home_gain: in (0, 1], the posture gain while homing.
    """

    damping: float = 0.05
    obstacle_gain: float = 2e-3
    influence_distance: float = 3.0
    posture_gain: float = 0.05
    limit_gain: float = 0.5
    max_step: float = 0.1
    iterations: int = 3
    tolerance: float = 1e-4
    home_iterations: int = 150
    home_gain: float = 0.5

    def __post_init__(self) -> None:
        for name in ("damping", "influence_distance", "max_step", "tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InputError(f"{name} must be finite and > 0, got {v!r}")
        if not (np.isfinite(self.obstacle_gain) and self.obstacle_gain >= 0):
            raise InputError(f"obstacle_gain must be finite and >= 0, got {self.obstacle_gain!r}")
        for name in ("posture_gain", "limit_gain"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise InputError(f"{name} must be in [0, 1], got {v!r}")
        if not 0 < self.home_gain <= 1:
            raise InputError(f"home_gain must be in (0, 1], got {self.home_gain!r}")
        for name, low in (("iterations", 1), ("home_iterations", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise InputError(f"{name} must be an integer >= {low}, got {v!r}")


class Limits(NamedTuple):
    """Joint limits ``lower, upper (n,)`` (rad, +-inf where unlimited) and ``limited (n,)``."""

    lower: NDArray
    upper: NDArray
    limited: NDArray


def limits_of(arm: PlanarArm) -> Limits:
    """The arm's joint limits (``PlanarArm.lower/upper/limited``: -inf/+inf when unlimited)."""
    return Limits(arm.lower, arm.upper, arm.limited)


def within(limits: Limits, q: NDArray) -> NDArray:
    """``(...)`` bool: every joint of ``q (..., n)`` inside its limits (NaN is outside)."""
    return np.all((q >= limits.lower) & (q <= limits.upper), axis=-1)


TRACKED = 0
UNREACHED = 1
COLLIDED = 2
UNHOMED = 3
STATUSES = ("tracked", "unreached", "collided", "unhomed")
"""What :func:`bezier.ik.track` reports per curve: followed to the goal; a point not reached
within the tolerance; a configuration with clearance at most the margin; homing ended farther than
``home_gap_max`` from the goal."""


class Tracked(NamedTuple):
    """Configurations that follow target points, and how closely.

    Attributes:
        q: ``(K, D + H, n)`` the configuration at each of the D points, then the homing
            iterates at the last point; rows after a curve's ``rows`` are NaN.
        error: ``(K, D + H)`` the end effector's distance to its point (length units; NaN
            after ``rows``).
        rows: ``(K,)`` how many rows of each curve are valid: up to and including the first
            failing one, or to the end of its homing (stopped once its posture is within 1e-9
            rad of the goal, at most ``home_iterations`` iterations).
        status: ``(K,)`` one of :data:`TRACKED`, :data:`UNREACHED`, :data:`COLLIDED`,
            :data:`UNHOMED` (the first failure along the curve), or -1 for a curve not tried.
        steps: ``(K,)`` the largest joint change between consecutive valid rows (rad).
        winner: the first curve from ``first`` on that was tracked with ``steps <= res``, or K.
    """

    q: NDArray
    error: NDArray
    rows: NDArray
    status: NDArray
    steps: NDArray
    winner: int
