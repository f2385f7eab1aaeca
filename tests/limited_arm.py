"""Arms with joint limits for the planners' tests, before and after the arm branch of issue 12.

:func:`limited_arm` builds ``PlanarArm(lengths, joint_limits=limits)`` when the constructor takes
limits; until then it returns :class:`LimitedArmDouble`, a test double: a ``PlanarArm`` carrying
the agreed attributes ``lower``, ``upper`` and ``limited`` (which the planners read), while its
kinematics and ``Scene.clearance`` stay those of the plain arm.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence

import numpy as np

from elastic.geometry.arm import PlanarArm

Limits = Sequence[tuple[float, float] | None]


class LimitedArmDouble(PlanarArm):
    """Test double: a PlanarArm with issue 12's limit attributes (no other behaviour changes)."""

    def __init__(self, lengths: Sequence[float], limits: Limits, link_radius: float = 0.0) -> None:
        super().__init__(lengths, link_radius)
        pairs = [(-np.inf, np.inf) if p is None else p for p in limits]
        self._lo = np.array([p[0] for p in pairs], dtype=float)
        self._hi = np.array([p[1] for p in pairs], dtype=float)

    @property  # type: ignore[override]
    def lower(self) -> np.ndarray:
        return self._lo

    @property  # type: ignore[override]
    def upper(self) -> np.ndarray:
        return self._hi

    @property  # type: ignore[override]
    def limited(self) -> np.ndarray:
        return np.isfinite(self._lo)


def limited_arm(lengths: Sequence[float], limits: Limits, link_radius: float = 0.0) -> PlanarArm:
    """An arm with joint limits: the real one when ``PlanarArm`` takes them, else the double."""
    if "joint_limits" in inspect.signature(PlanarArm.__init__).parameters:
        return PlanarArm(lengths, link_radius=link_radius, joint_limits=tuple(limits))  # type: ignore[call-arg]
    return LimitedArmDouble(lengths, limits, link_radius)
