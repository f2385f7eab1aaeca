"""Input validation shared by the public constructors and planners.

Two facts every planner honours are defined here once: the range of ``resolution_deg``
(:data:`RESOLUTION_DEG_RANGE`, :func:`check_resolution_deg`) and the bounds on the joint values of
a plan's end points (:data:`MAX_JOINT_ANGLE`, :data:`MAX_JOINT_TRAVEL`, :func:`planner_endpoints`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError


def as_float_array(value: Any, name: str, shape: tuple[int | None, ...] | None = None) -> NDArray:
    """Convert ``value`` to a finite float64 array, checking its shape.

    Args:
        value: anything ``np.asarray`` accepts.
        name: the argument's name, for the error message.
        shape: expected trailing shape; ``None`` entries match any size. ``None`` skips the check.

    Raises:
        InputError: not numeric, not finite, or of the wrong shape.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == d for s, d in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise InputError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():  # the method: np.all's dispatch costs more than the test
        raise InputError(f"{name} must be finite, got {value!r}")
    return arr


def as_config(value: Any, n: int, name: str) -> NDArray:
    """A single configuration of an ``n``-joint arm: a finite ``(n,)`` float array."""
    return as_float_array(value, name, (n,))


def positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """A finite positive (or non-negative with ``allow_zero``) float."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be finite and {bound}, got {value!r}")
    return v


RESOLUTION_DEG_RANGE: tuple[float, float] = (0.5, 90.0)
"""The planners' ``resolution_deg`` range (degrees, both ends included): the largest joint change
between a plan's rows and the C-space grid's spacing. 0.5 degrees is the finest every planner
honours: there the grid search over its widest window (a joint travel of ``MAX_JOINT_TRAVEL``)
peaks at about 1.4 GB and 5 s on this project's machine, and four times that at 0.25 degrees. 90
degrees leaves the grid four cells per joint."""

MAX_JOINT_ANGLE = 1e6
"""Largest ``|q_k|`` (rad) a planner accepts in a start or goal. Beyond it a float64 angle is too
coarse to step by a resolution and be certified exactly (its spacing is 1.2e-10 rad at 1e6); an
unlimited joint reads that far only from an unwrapped encoder: reduce it modulo 2 pi first
(:func:`elastic.geometry.angles.wrap_angle`)."""

MAX_JOINT_TRAVEL = 4 * math.pi
"""Largest ``|goal_k - start_k|`` (rad, two turns) a planner accepts. A plan ends at the goal as
given, so this bounds the motion a plan makes and the window the grid search covers."""


def check_resolution_deg(value: Any, name: str = "resolution_deg") -> float:
    """``value`` as a float in :data:`RESOLUTION_DEG_RANGE` (degrees).

    Raises:
        InputError: not a number, not finite, or outside the range; before anything is allocated.
    """
    lo, hi = RESOLUTION_DEG_RANGE
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number of degrees, got {value!r}") from exc
    if not lo <= v <= hi:  # NaN fails too
        raise InputError(f"{name} must be in [{lo:g}, {hi:g}] degrees, got {value!r}")
    return v


def planner_endpoints(start: Any, goal: Any, n: int) -> tuple[NDArray, NDArray]:
    """A plan's ``(start, goal)``: finite ``(n,)`` arrays within the joint-angle bounds.

    Raises:
        InputError: a malformed or non-finite configuration, ``|q_k| > MAX_JOINT_ANGLE`` or
            ``|goal_k - start_k| > MAX_JOINT_TRAVEL``.
    """
    q0 = planner_start(start, n, "start")
    q1 = planner_start(goal, n, "goal")
    travel = np.abs(q1 - q0)
    if (travel > MAX_JOINT_TRAVEL).any():
        k = int(np.argmax(travel))
        raise InputError(
            f"goal is {travel[k]:.6g} rad from start in joint {k}, more than two turns "
            f"({MAX_JOINT_TRAVEL:.6g} rad): a plan ends at the goal as given, so this would turn "
            "the joint that far; for the shortest way round pass start + wrap_angle(goal - start)"
        )
    return q0, q1


def planner_start(value: Any, n: int, name: str) -> NDArray:
    """One end point of a plan: a finite ``(n,)`` array with ``|q_k| <= MAX_JOINT_ANGLE``."""
    q = as_config(value, n, name)
    if (np.abs(q) > MAX_JOINT_ANGLE).any():
        raise InputError(
            f"{name} joint angles must be within +-{MAX_JOINT_ANGLE:g} rad, got {q.tolist()}: "
            "reduce unlimited joints modulo 2 pi (elastic.geometry.angles.wrap_angle)"
        )
    return q
