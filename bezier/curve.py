"""Bezier curves: Bernstein evaluation (vectorised), de Casteljau, derivatives.

A Bezier curve of degree n with control points p_0 .. p_n is (the paper's Bernstein-Bezier
equation)

    P(t) = sum_{i=0}^{n} C(n, i) (1 - t)^(n - i) t^i p_i,     t in [0, 1].

It passes through p_0 (t = 0) and p_n (t = 1) and lies in the convex hull of its control points.
Its derivative is the Bezier curve of degree n - 1 with control points n (p_{i+1} - p_i).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.validate import as_float_array


def bernstein(degree: int, t: ArrayLike) -> NDArray:
    """Bernstein basis ``(..., degree + 1)``: ``C(n, i) (1 - t)^(n - i) t^i`` at ``t (...)``."""
    if degree < 0:
        raise InputError(f"degree must be >= 0, got {degree}")
    t_arr = np.asarray(t, dtype=float)[..., None]
    i = np.arange(degree + 1)
    coef = np.array([comb(degree, k) for k in range(degree + 1)], dtype=float)
    return coef * (1.0 - t_arr) ** (degree - i) * t_arr**i


def _check_control(control: ArrayLike) -> NDArray:
    p = as_float_array(control, "control")
    if p.ndim < 2 or p.shape[-2] < 1:
        raise InputError(f"control points must have shape (..., n+1, d), got {p.shape}")
    return p


def evaluate(control: ArrayLike, t: ArrayLike) -> NDArray:
    """Points ``(..., M, d)`` of the curves with control points ``(..., n+1, d)`` at ``t (M,)``.

    Leading dimensions of ``control`` are a batch of curves of the same degree, all evaluated at
    the same parameters (``P = B(t) @ p`` with ``B (M, n+1)`` the Bernstein matrix).
    """
    p = _check_control(control)
    t_arr = np.atleast_1d(np.asarray(t, dtype=float))
    if t_arr.ndim != 1:
        raise InputError(f"t must be a scalar or have shape (M,), got {t_arr.shape}")
    return bernstein(p.shape[-2] - 1, t_arr) @ p


def de_casteljau(control: ArrayLike, t: float) -> NDArray:
    """One point ``(d,)`` of the curve by de Casteljau's repeated linear interpolation.

    ``p_i^(r) = (1 - t) p_i^(r-1) + t p_{i+1}^(r-1)``, ``P(t) = p_0^(n)``: numerically stable,
    used to cross-check :func:`evaluate`.
    """
    p = _check_control(control)
    if p.ndim != 2:
        raise InputError(f"de_casteljau takes one curve (n+1, d), got {p.shape}")
    tt = float(t)
    while p.shape[0] > 1:
        p = (1.0 - tt) * p[:-1] + tt * p[1:]
    return p[0]


def derivative(control: ArrayLike) -> NDArray:
    """Control points ``(..., n, d)`` of dP/dt: ``n (p_{i+1} - p_i)``.

    The derivative of a degree-0 curve is the zero curve (one zero control point).
    """
    p = _check_control(control)
    n = p.shape[-2] - 1
    if n == 0:
        return np.zeros_like(p)
    return n * np.diff(p, axis=-2)


@dataclass(frozen=True, eq=False)
class BezierCurve:
    """A Bezier curve in d dimensions.

    Attributes:
        control: ``(n+1, d)`` control points p_0 .. p_n (read-only).
    """

    control: NDArray

    def __init__(self, control: ArrayLike) -> None:
        p = _check_control(control)
        if p.ndim != 2:
            raise InputError(f"control points must have shape (n+1, d), got {p.shape}")
        p = p.copy()
        p.setflags(write=False)
        object.__setattr__(self, "control", p)

    @property
    def degree(self) -> int:
        """n, one less than the number of control points."""
        return int(self.control.shape[0] - 1)

    def __call__(self, t: ArrayLike) -> NDArray:
        """Points ``(M, d)`` at ``t (M,)`` (a scalar t gives ``(1, d)``)."""
        return evaluate(self.control, t)

    def point(self, t: float) -> NDArray:
        """One point ``(d,)`` by de Casteljau."""
        return de_casteljau(self.control, t)

    def derivative(self) -> BezierCurve:
        """dP/dt as a curve of degree n - 1."""
        return BezierCurve(derivative(self.control))
