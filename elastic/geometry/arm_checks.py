"""The checks of :class:`elastic.geometry.kinematics.PlanarArm`'s arguments: radii and limits.

Each turns what a caller may pass (one number or one per link; None or one ``(lo, hi)`` or None
per joint) into the arrays the arm holds, or raises :class:`~elastic.errors.InputError` naming
what is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError
from elastic.validate import as_float_array, positive


def frozen(arr: NDArray) -> NDArray:
    """``arr``, made read-only in place."""
    arr.setflags(write=False)
    return arr


def radii_of(link_radius: Any, n: int) -> NDArray:
    """``(n,)`` link radii from one number or one per link, each finite and >= 0."""
    if np.ndim(link_radius) == 0:
        return np.full(n, positive(link_radius, "link_radius", allow_zero=True))
    radii = as_float_array(link_radius, "link_radius", (n,))
    if np.any(radii < 0):
        raise InputError(f"link_radius must be >= 0 for every link, got {radii.tolist()}")
    return radii.copy()


def limits_of(joint_limits: Any, n: int) -> tuple[NDArray, NDArray]:
    """``(lower (n,), upper (n,))`` from None or one ``(lo, hi)`` or None per joint.

    Raises:
        InputError: not one entry per joint, an entry not a pair of finite numbers, or lo >= hi.
    """
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    if joint_limits is None:
        return lower, upper
    if isinstance(joint_limits, (str, bytes)) or not isinstance(joint_limits, Sequence):
        raise InputError(f"joint_limits must be None or a (lo, hi) per joint, got {joint_limits!r}")
    if len(joint_limits) != n:
        raise InputError(f"joint_limits needs one entry per joint ({n}), got {len(joint_limits)}")
    for k, pair in enumerate(joint_limits):
        if pair is None:
            continue
        lo, hi = as_float_array(pair, f"joint_limits[{k}]", (2,))
        if not lo < hi:
            raise InputError(f"joint_limits[{k}] must have lo < hi, got ({lo:g}, {hi:g})")
        lower[k], upper[k] = lo, hi
    return lower, upper


def rate_limits_of(value: Any, n: int, name: str) -> NDArray | None:
    """``(n,)`` read-only per-joint rate limits (rad/s^k) from None, one number or one per joint.

    None stays None (no limit). Every value must be finite and > 0.

    Raises:
        InputError: not a number or one per joint, not finite, or <= 0 (the message names
            ``name``).
    """
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise InputError(f"{name} must be None, a number or one per joint, got {value!r}")
    if np.ndim(value) == 0:
        return frozen(np.full(n, positive(value, name)))
    arr = as_float_array(value, name, (n,))
    if np.any(arr <= 0):
        raise InputError(f"{name} must be > 0 for every joint, got {arr.tolist()}")
    return frozen(arr.copy())
