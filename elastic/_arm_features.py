"""TEMPORARY accessor for issue 12's arm features (limits, per-link radii, base, self-collision).

The arm branch adds ``PlanarArm.lower``, ``upper``, ``limited``, ``link_radii``, ``base`` and
``self_collision`` (the agreed API); the planners of this branch read them through these functions
so they work before and after it lands, with today's defaults where an attribute is missing
(unlimited joints, ``link_radius`` for every link, base at the origin, no self-collision). Once the
arm branch is merged, the callers read the attributes directly and this module goes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def joint_bounds(arm: Any) -> tuple[NDArray, NDArray]:
    """``(lower, upper)``, each ``(n,)`` rad: a joint's limits, ``-inf``/``+inf`` when unlimited."""
    n = int(arm.n)
    lower = np.asarray(getattr(arm, "lower", np.full(n, -np.inf)), dtype=float).reshape(n)
    upper = np.asarray(getattr(arm, "upper", np.full(n, np.inf)), dtype=float).reshape(n)
    return lower, upper


def limited(arm: Any) -> NDArray:
    """``(n,)`` bool: the joints with limits (an interval, never wrapped)."""
    lower, upper = joint_bounds(arm)
    return np.isfinite(lower) | np.isfinite(upper)


def link_radii(arm: Any) -> NDArray:
    """``(n,)`` link capsule radii (length units)."""
    radii = getattr(arm, "link_radii", None)
    if radii is None:
        radii = np.full(int(arm.n), float(arm.link_radius))
    return np.asarray(radii, dtype=float).reshape(int(arm.n))


def base(arm: Any) -> NDArray:
    """``(2,)`` the world position of joint 0."""
    return np.asarray(getattr(arm, "base", (0.0, 0.0)), dtype=float).reshape(2)


def self_collision(arm: Any) -> bool:
    """True when non-adjacent links are checked against each other."""
    return bool(getattr(arm, "self_collision", False))


def plain(arm: Any) -> bool:
    """True for an arm of today's model: no limits, one radius, base at the origin, no
    self-collision (what the 2-link grid code and its compiled kernels assume)."""
    radii = link_radii(arm)
    return (
        not limited(arm).any()
        and bool(np.all(radii == radii[0]))
        and not base(arm).any()
        and not self_collision(arm)
    )
