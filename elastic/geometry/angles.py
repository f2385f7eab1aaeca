"""Angle arithmetic: the one wrapping convention of the framework.

Every joint-angle difference that is compared modulo a full turn (goal tests, shortest joint
motions, unwrapping planner output) goes through :func:`wrap_angle`, so the whole framework
agrees on which of ``-pi`` and ``pi`` an exact half turn maps to. Only unlimited joints wrap:
:func:`wrap_joints` and :func:`joint_motion` take the arm's ``limited`` mask and leave a limited
joint's values (an interval, not a circle) as they are.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: ArrayLike) -> NDArray:
    """Angles (rad) mapped to ``(-pi, pi]``: ``pi - ((pi - a) mod 2 pi)``.

    ``pi`` maps to ``pi`` and ``-pi`` to ``pi``; the result differs from ``a`` by a multiple of
    ``2 pi`` (up to rounding). NaN stays NaN and infinities become NaN, so callers that must not
    accept non-finite input check it themselves. Shape is preserved, ``(...)`` to ``(...)``.
    """
    a = np.asarray(angle, dtype=float)
    return math.pi - np.mod(math.pi - a, TWO_PI)


def wrap_joints(q: ArrayLike, limited: ArrayLike) -> NDArray:
    """``q (..., n)`` with its unlimited joints wrapped to ``(-pi, pi]`` (:func:`wrap_angle`) and
    its limited ones unchanged: a limited joint is an interval, never a circle.

    ``limited`` is ``(n,)`` bool, :attr:`elastic.geometry.arm.PlanarArm.limited`.
    """
    a = np.asarray(q, dtype=float)
    return np.where(np.asarray(limited, dtype=bool), a, wrap_angle(a))


def joint_motion(start: ArrayLike, goal: ArrayLike, limited: ArrayLike) -> NDArray:
    """``(..., n)`` the joint motion from ``start`` to ``goal``: the short way round,
    ``wrap_angle(goal - start)``, for an unlimited joint; ``goal - start`` for a limited one
    (which cannot go round: both ends are in its interval, and so is every value between).
    """
    return wrap_joints(np.asarray(goal, dtype=float) - np.asarray(start, dtype=float), limited)
