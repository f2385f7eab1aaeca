"""Input validation shared by the public constructors and planners."""

from __future__ import annotations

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
    if not np.all(np.isfinite(arr)):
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
