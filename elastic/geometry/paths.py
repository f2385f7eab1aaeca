"""Predicted obstacle paths: the piecewise-linear motion of an obstacle's reference point.

A user's predictor gives knots ``(t_k, c_k)``: times in seconds from the snapshot (0 = now) and
the positions of the obstacle's reference point (a circle's centre, a polygon's vertex centroid)
then. The obstacle moves linearly between knots, starts from where the snapshot shows it, and
past the last knot keeps the last segment's velocity (before 0, the first segment's):

    p(t) = p_0 + d_k + w_k (t - t_k),   k = max{j : t_j <= t}  (k = 0 for t < 0),

with ``t_0 = 0``, ``d_0 = 0``, ``d_k = c_k - p_0`` and ``w_k = (d_{k+1} - d_k) / (t_{k+1} - t_k)``
(``w_{K-1} = w_{K-2}``). An obstacle at constant velocity ``v`` is the one-knot table
``t = (0,), d = (0,), w = (v,)``: ``p_0 + 0 + v (t - 0)``, the same floating-point result as
``p_0 + v t``. :func:`displacement` evaluates such tables, one per obstacle, for the scene, its
packed form and the numpy distance kernel (the compiled kernels repeat it per obstacle).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError

START_TOLERANCE = 1e-9
"""A path's knot at t = 0 must be within this (times ``max(1, |p_0|)``, length units) of the
obstacle's own position: two values for one position are a mistake, not a prediction."""


def displacement(times: NDArray, offsets: NDArray, rates: NDArray, t: ArrayLike) -> NDArray:
    """``(..., 2)``: the displacement ``d_k + w_k (t - t_k)`` of the module docstring.

    Args:
        times: ``(..., K)`` knot times (s), ascending from ``t_0 = 0``; a table padded by
            repeating its last knot gives the same result.
        offsets: ``(..., K, 2)`` displacements ``d_k`` at the knots (length units).
        rates: ``(..., K, 2)`` velocities ``w_k`` from knot k on (length units / s).
        t: time offsets (s) broadcastable to ``times.shape[:-1]`` (NaN gives NaN).
    """
    t_arr = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(times.shape[:-1], t_arr.shape)
    knots = times.shape[-1]
    k = np.sum(times <= t_arr[..., None], axis=-1) - 1
    k = np.broadcast_to(np.maximum(k, 0), shape)[..., None]  # (..., 1)
    t_k = np.take_along_axis(np.broadcast_to(times, (*shape, knots)), k, -1)[..., 0]
    k2 = k[..., None]
    d_k = np.take_along_axis(np.broadcast_to(offsets, (*shape, knots, 2)), k2, -2)[..., 0, :]
    w_k = np.take_along_axis(np.broadcast_to(rates, (*shape, knots, 2)), k2, -2)[..., 0, :]
    return d_k + w_k * (t_arr - t_k)[..., None]


@dataclass(frozen=True, eq=False)
class ObstaclePath:
    """The knot table of one obstacle's predicted path (see the module docstring).

    Build it with :meth:`from_knots` (validated) from a user's ``(times, centers)``.

    Attributes:
        times: ``(K,)`` knot times (s), ``times[0] == 0``, strictly increasing, K >= 2.
        offsets: ``(K, 2)`` displacements from the snapshot position, ``offsets[0] == 0``.
        rates: ``(K, 2)`` velocity on each segment from knot k; the last repeats the one before
            (the velocity kept past the end).
    """

    times: NDArray
    offsets: NDArray
    rates: NDArray

    @classmethod
    def from_knots(cls, times: ArrayLike, centers: ArrayLike, start: NDArray) -> ObstaclePath:
        """The path through ``centers (K, 2)`` at ``times (K,)`` of an obstacle now at ``start``.

        Raises:
            InputError: times not a finite strictly increasing 1-D array of values >= 0 with one
                > 0; centers not finite ``(K, 2)``; a knot at t = 0 away from ``start``.
        """
        t = _array(times, "path times", 1)
        c = _array(centers, "path centers", 2)
        if t.size == 0 or c.shape != (len(t), 2):
            raise InputError(
                f"a path needs times (K,) and centers (K, 2) with K >= 1, got {t.shape} and "
                f"{c.shape}"
            )
        if t[0] < 0 or np.any(np.diff(t) <= 0):
            raise InputError(f"path times must be >= 0 and strictly increasing, got {t.tolist()}")
        if t[0] == 0:
            gap = float(np.hypot(*(c[0] - start)))
            if not gap <= START_TOLERANCE * max(1.0, float(np.hypot(*start))):
                raise InputError(
                    f"the path's centre at t = 0 {c[0].tolist()} is not the obstacle's position "
                    f"{start.tolist()}"
                )
            t, c = t[1:], c[1:]
            if t.size == 0:
                raise InputError("a path needs a knot at a time > 0")
        return cls.trusted(np.concatenate(([0.0], t)), np.vstack((np.zeros(2), c - start)))

    @classmethod
    def trusted(cls, times: NDArray, offsets: NDArray) -> ObstaclePath:
        """The path of knots known valid (``times[0] == 0`` strictly increasing, finite, K >= 2;
        ``offsets[0] == 0``), unchecked; the rates are computed."""
        rates = np.diff(offsets, axis=0) / np.diff(times)[:, None]
        rates = np.vstack((rates, rates[-1:]))
        return cls(_frozen(times), _frozen(offsets), _frozen(rates))

    @property
    def velocity(self) -> NDArray:
        """``(2,)`` the velocity now (the first segment's)."""
        return self.rates[0]

    @property
    def speed(self) -> float:
        """The fastest speed along the path (length units / s), the bound planners use."""
        return float(np.hypot(self.rates[:, 0], self.rates[:, 1]).max())

    @property
    def end(self) -> float:
        """The last knot's time (s)."""
        return float(self.times[-1])

    def at(self, t: float) -> NDArray:
        """``(2,)`` the displacement at ``t`` seconds (:func:`displacement`)."""
        return displacement(self.times, self.offsets, self.rates, t)

    def after(self, t: float) -> tuple[NDArray, ObstaclePath | None]:
        """``(displacement at t, the path from there)``: the knots after ``t``, relative to the
        position at ``t`` and timed from it; None when no knot is left (the obstacle then keeps
        its last velocity, ``rates[-1]``). ``t`` finite (s)."""
        d = self.at(t)
        later = self.times > t
        if not later.any():
            return d, None
        times = np.concatenate(([0.0], self.times[later] - t))
        offsets = np.vstack((np.zeros(2), self.offsets[later] - d))
        if np.any(np.diff(times) <= 0):  # a knot within rounding of t: drop it
            keep = np.concatenate(([True], np.diff(times) > 0))
            times, offsets = times[keep], offsets[keep]
            if len(times) < 2:
                return d, None
        return d, ObstaclePath.trusted(times, offsets)

    def centers(self, start: NDArray) -> tuple[NDArray, NDArray]:
        """``(times (K,), centers (K, 2))``: the knots as positions of an obstacle at ``start``."""
        return self.times, start + self.offsets

    def table(self) -> tuple[NDArray, NDArray, NDArray]:
        """``(times, offsets, rates)``."""
        return self.times, self.offsets, self.rates


def constant_table(velocity: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """The one-knot table of constant ``velocity (2,)``."""
    return np.zeros(1), np.zeros((1, 2)), np.asarray(velocity, dtype=float).reshape(1, 2)


def pack_tables(
    tables: list[tuple[NDArray, NDArray, NDArray]],
) -> tuple[NDArray, NDArray, NDArray]:
    """``(times (M, K), offsets (M, K, 2), rates (M, K, 2))``: one table per obstacle, the
    shorter ones padded by repeating their last knot (which :func:`displacement` reads the same);
    ``K = 1`` when no obstacle has a path."""
    width = max((len(t[0]) for t in tables), default=1)
    times = np.empty((len(tables), width))
    offsets = np.empty((len(tables), width, 2))
    rates = np.empty((len(tables), width, 2))
    for i, (t, d, w) in enumerate(tables):
        k = len(t)
        times[i, :k], offsets[i, :k], rates[i, :k] = t, d, w
        times[i, k:], offsets[i, k:], rates[i, k:] = t[-1], d[-1], w[-1]
    return times, offsets, rates


def as_path(path: Any, start: NDArray) -> ObstaclePath:
    """An obstacle's ``path`` argument: an :class:`ObstaclePath` (kept) or ``(times, centers)``.

    Raises:
        InputError: not a pair, or invalid knots (:meth:`ObstaclePath.from_knots`).
    """
    if isinstance(path, ObstaclePath):
        return path
    try:
        times, centers = path
    except (TypeError, ValueError) as exc:
        raise InputError(f"path must be a pair (times, centers), got {path!r}") from exc
    return ObstaclePath.from_knots(times, centers, start)


def _array(value: Any, name: str, ndim: int) -> NDArray:
    """A finite float array of ``ndim`` dimensions."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim != ndim:
        raise InputError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _frozen(arr: NDArray) -> NDArray:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out
