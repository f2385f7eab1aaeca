"""The obstacles a scene holds: circles and convex polygons, each moving at a constant velocity or
along a predicted path (:mod:`elastic.geometry.paths`: piecewise linear, timed in seconds from the
snapshot, its last velocity kept past its end). Validated on construction, immutable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.packed import read_only
from elastic.geometry.paths import ObstaclePath, as_path
from elastic.geometry.primitives import (
    polygon_area,
    polygon_is_convex,
)
from elastic.validate import as_float_array, positive


def _vec2(value: Any, name: str) -> NDArray:
    """A finite 2-vector as a read-only array (a scalar fast path: snapshots build many)."""
    try:
        x, y = value
        x, y = float(x), float(y)
    except (TypeError, ValueError) as exc:
        shape = np.shape(value) if not isinstance(value, str) else "a string"
        raise InputError(f"{name} must be a finite 2-vector, got {shape}: {value!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{name} must be finite, got {value!r}")
    arr = np.array((x, y))
    arr.setflags(write=False)
    return arr


def _seconds(dt: Any) -> float:
    """``dt`` as a finite float (s)."""
    try:
        t = float(dt)
    except (TypeError, ValueError) as exc:
        raise InputError(f"dt must be a finite number of seconds, got {dt!r}") from exc
    if not math.isfinite(t):
        raise InputError(f"dt must be a finite number of seconds, got {dt!r}")
    return t


def _moved(points: NDArray, velocity: NDArray, dt: float) -> NDArray:
    """``points + dt velocity``, refusing a non-finite ``dt`` (s) or result."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = points + _seconds(dt) * velocity
    return _finite_moved(out, dt)


def _finite_moved(out: NDArray, dt: float) -> NDArray:
    if not np.isfinite(out).all():
        raise InputError(f"moving by dt={dt!r} s leaves the finite range: {out.tolist()}")
    return out


def _motion(reference: NDArray, velocity: Any, path: Any) -> tuple[NDArray, ObstaclePath | None]:
    """An obstacle's ``(velocity, path)`` from its arguments: one of them, not both."""
    if path is None:
        return _vec2((0.0, 0.0) if velocity is None else velocity, "velocity"), None
    if velocity is not None:
        raise InputError(
            "give an obstacle a velocity or a path, not both (a path's velocity is its slope)"
        )
    p = as_path(path, reference)
    return p.velocity, p


def _follow(
    points: NDArray, velocity: NDArray, path: ObstaclePath | None, dt: float
) -> tuple[NDArray, NDArray, ObstaclePath | None]:
    """``(points, velocity, path)`` ``dt`` seconds later: along the path (the rest of it kept,
    timed from then; its last velocity past its end) or at constant velocity."""
    if path is None:
        return _moved(points, velocity, dt), velocity, None
    t = _seconds(dt)
    with np.errstate(over="ignore", invalid="ignore"):
        shift, rest = path.after(t)
        out = _finite_moved(points + shift, dt)
    return out, (path.rates[-1] if rest is None else rest.velocity), rest


def _speed(velocity: NDArray, path: ObstaclePath | None) -> float:
    """The obstacle's speed bound: its constant speed or its path's fastest segment."""
    return float(np.hypot(*velocity)) if path is None else path.speed


@dataclass(frozen=True, eq=False)
class Circle:
    """A disc obstacle.

    Args:
        center: ``(2,)`` position now (length units).
        radius: > 0 (length units).
        velocity: ``(2,)`` constant velocity (length units / s); default at rest.
        path: instead of a velocity, the predicted path ``(times (K,), centers (K, 2))``: times
            (s from now) >= 0 and strictly increasing, the centre's positions then
            (:mod:`elastic.geometry.paths`; a knot at t = 0 must be ``center``).

    Attributes:
        center, radius: as given.
        velocity: ``(2,)`` the velocity now (a path's first segment's).
        path: the :class:`~elastic.geometry.paths.ObstaclePath` or None (constant velocity).

    Raises:
        InputError: invalid values, or both a velocity and a path.
    """

    center: NDArray
    radius: float
    velocity: NDArray = field(default_factory=lambda: np.zeros(2))
    path: ObstaclePath | None = None

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        velocity: ArrayLike | None = None,
        path: Any = None,
    ) -> None:
        c = _vec2(center, "center")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", positive(radius, "radius"))
        v, p = _motion(c, velocity, path)
        object.__setattr__(self, "velocity", v)
        object.__setattr__(self, "path", p)

    @classmethod
    def trusted(
        cls, center: NDArray, radius: float, velocity: NDArray, path: ObstaclePath | None = None
    ) -> Circle:
        """A circle from values known to be valid (finite ``(2,)`` arrays, radius > 0, ``velocity``
        the path's first velocity when there is a path), unchecked.

        For per-tick snapshots built from geometry that was validated once (a world's own
        obstacles); the arrays are copied and made read-only.
        """
        circle = object.__new__(cls)
        object.__setattr__(circle, "center", read_only(center))
        object.__setattr__(circle, "radius", float(radius))
        object.__setattr__(circle, "velocity", read_only(velocity))
        object.__setattr__(circle, "path", path)
        return circle

    @property
    def speed(self) -> float:
        """The speed bound (length units / s): ``|velocity|``, or a path's fastest segment."""
        return _speed(self.velocity, self.path)

    def moved(self, dt: float) -> Circle:
        """This circle ``dt`` seconds later: ``c + v dt``, or along its path (the rest of the
        path kept, timed from then).

        Raises:
            InputError: ``dt`` or the moved centre is not finite.
        """
        if self.path is None:
            center = _moved(self.center, self.velocity, dt)
            return Circle.trusted(center, self.radius, self.velocity)
        center, velocity, rest = _follow(self.center, self.velocity, self.path, dt)
        return Circle.trusted(center, self.radius, velocity, rest)

    def __repr__(self) -> str:
        c, v = self.center.tolist(), self.velocity.tolist()
        if self.path is not None:
            t, knots = self.path.centers(self.center)
            path = f"({t.tolist()}, {knots.tolist()})"
            return f"Circle(center={c}, radius={self.radius}, path={path})"
        return f"Circle(center={c}, radius={self.radius}, velocity={v})"


@dataclass(frozen=True, eq=False)
class Polygon:
    """A convex polygon obstacle; vertices are stored counter-clockwise.

    Args:
        vertices: ``(V, 2)``, V >= 3 distinct points forming a strictly convex polygon.
        velocity: ``(2,)`` constant velocity (length units / s); default at rest.
        path: instead of a velocity, the predicted path ``(times (K,), centers (K, 2))`` of the
            polygon's :attr:`center` (its vertex centroid; the polygon translates with it), as
            for :class:`Circle`.

    Attributes:
        vertices: ``(V, 2)`` counter-clockwise.
        velocity: ``(2,)`` the velocity now (a path's first segment's).
        path: the :class:`~elastic.geometry.paths.ObstaclePath` or None (constant velocity).

    Raises:
        InputError: invalid values, or both a velocity and a path.
    """

    vertices: NDArray
    velocity: NDArray = field(default_factory=lambda: np.zeros(2))
    path: ObstaclePath | None = None

    def __init__(
        self, vertices: ArrayLike, velocity: ArrayLike | None = None, path: Any = None
    ) -> None:
        v = as_float_array(vertices, "vertices", (None, 2))
        gaps = np.abs(v[:, None, :] - v[None, :, :]).max(axis=-1) + np.eye(len(v))
        if v.shape[0] < 3 or np.any(gaps == 0):
            raise InputError(f"a polygon needs >= 3 distinct vertices, got {v.tolist()}")
        if not polygon_is_convex(v):
            raise InputError(f"polygon vertices must form a strictly convex polygon: {v.tolist()}")
        if polygon_area(v) < 0:
            v = v[::-1]
        object.__setattr__(self, "vertices", read_only(v))
        vel, p = _motion(self.center, velocity, path)
        object.__setattr__(self, "velocity", vel)
        object.__setattr__(self, "path", p)

    @classmethod
    def trusted(
        cls, vertices: NDArray, velocity: NDArray, path: ObstaclePath | None = None
    ) -> Polygon:
        """A polygon from vertices known to be strictly convex and counter-clockwise, unchecked.

        For per-tick snapshots of validated geometry (a rigid motion of a checked polygon keeps it
        convex and counter-clockwise); the arrays are copied and made read-only.
        """
        polygon = object.__new__(cls)
        object.__setattr__(polygon, "vertices", read_only(vertices))
        object.__setattr__(polygon, "velocity", read_only(velocity))
        object.__setattr__(polygon, "path", path)
        return polygon

    @property
    def speed(self) -> float:
        """The speed bound (length units / s): ``|velocity|``, or a path's fastest segment."""
        return _speed(self.velocity, self.path)

    @property
    def center(self) -> NDArray:
        """``(2,)`` the vertices' centroid (the point control points are placed relative to)."""
        return self._bounds()[0]

    @property
    def radius(self) -> float:
        """Radius of the smallest centroid-centred disc containing the polygon."""
        return self._bounds()[1]

    def _bounds(self) -> tuple[NDArray, float]:
        """``(centroid, bounding radius)``, computed once."""
        bounds = self.__dict__.get("_bounds_cache")
        if bounds is None:
            center = self.vertices.mean(axis=0)
            center.setflags(write=False)
            radius = float(np.sqrt(((self.vertices - center) ** 2).sum(axis=1).max()))
            bounds = (center, radius)
            object.__setattr__(self, "_bounds_cache", bounds)
        return bounds

    def moved(self, dt: float) -> Polygon:
        """This polygon ``dt`` seconds later, translated at constant velocity or along its path
        (the rest of the path kept, timed from then; a translation stays valid).

        Raises:
            InputError: ``dt`` or a moved vertex is not finite.
        """
        if self.path is None:
            return Polygon.trusted(_moved(self.vertices, self.velocity, dt), self.velocity)
        vertices, velocity, rest = _follow(self.vertices, self.velocity, self.path, dt)
        return Polygon.trusted(vertices, velocity, rest)

    def __repr__(self) -> str:
        v = self.vertices.tolist()
        if self.path is not None:
            t, knots = self.path.centers(self.center)
            return f"Polygon(vertices={v}, path=({t.tolist()}, {knots.tolist()}))"
        return f"Polygon(vertices={v}, velocity={self.velocity.tolist()})"


Obstacle = Circle | Polygon
