"""Angle arithmetic: the one wrapping convention of the framework.

Every joint-angle difference that is compared modulo a full turn (goal tests, shortest joint
motions, unwrapping planner output) goes through :func:`wrap_angle`, so the whole framework
agrees on which of ``-pi`` and ``pi`` an exact half turn maps to.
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
