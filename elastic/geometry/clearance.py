"""The lean kernel behind ``Scene.clearance`` and the strip's forces: arm-to-obstacle distances.

Planners and certificates ask "how far is the arm from each obstacle" millions of times and need no
witness points: :meth:`ClearanceKernel.per_obstacle` and :meth:`ClearanceKernel.clearance`
compute only distances. The strip needs witness points and normals for the pairs within its
influence distance: :meth:`ClearanceKernel.witnesses`. The kernel reads only the scene's packed
form (:class:`elastic.geometry.packed.PackedScene`). Each method runs the compiled kernels
(:mod:`elastic.geometry.clearance_compiled`) when they are on and the scene is finite, else the
numpy reference (:mod:`elastic.geometry.clearance_reference`); both are the capsule distances of
:mod:`elastic.geometry.primitives` (signed: negative is penetration depth), which the tests check
them against.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.geometry import clearance_compiled, clearance_reference, self_collision
from elastic.geometry.kinematics import PlanarArm
from elastic.geometry.packed import PackedScene
from elastic.geometry.polygon_distance import PolygonAxes, polygon_axes
from elastic.geometry.witnesses import LinkWitnesses, external_torques_witnesses

_T = TypeVar("_T")


class _lazy(Generic[_T]):
    """A property computed once per instance and kept in its ``__dict__`` (a non-data
    descriptor, shadowed after the first get): ``cached_property`` without its lock, since a
    kernel is built per snapshot and first accesses are the common case."""

    def __init__(self, fn: Callable[[Any], _T]) -> None:
        self._fn, self._name, self.__doc__ = fn, fn.__name__, fn.__doc__

    def __get__(self, obj: Any, owner: Any = None) -> _T:
        if obj is None:
            raise AttributeError(self._name)
        value = self._fn(obj)
        obj.__dict__[self._name] = value
        return value


class ClearanceKernel:
    """Per-obstacle signed clearance of ``arm`` against the obstacles of a packed scene.

    Args:
        arm: the robot.
        packed: the obstacles, :attr:`elastic.geometry.scene.Scene.packed` (the kernel reads
            nothing else).

    Build it once per (arm, scene) pair; ``Scene.kernel`` caches one per arm. The methods take
    arrays the caller has validated (finite, ``(..., n)``); ``Scene.clearance`` validates.
    """

    def __init__(self, arm: PlanarArm, packed: PackedScene) -> None:
        self.arm = arm
        self.packed = packed
        self.m = packed.size
        self.circle_index, self.polygon_index = packed.circle_index, packed.polygon_index
        self.lengths = arm.lengths
        self.lr = arm.link_radii[:, None]  # (n, 1): each link's radius
        self.compiled_args: tuple | None = None  # built by elastic.geometry.clearance_compiled
        # Built on first use (a kernel is made per scene snapshot, every control tick): the
        # polygons' separating axes, and whether the scene is finite.

    @_lazy
    def _finite(self) -> bool:
        """Every obstacle number is finite (the compiled kernels take finite scenes only; NaN
        handling stays the reference's)."""
        pk = self.packed
        parts = [a.ravel() for a in pk[:-1] if a.dtype.kind == "f"]
        return bool(np.isfinite(np.concatenate(parts)).all()) if parts else True

    @_lazy
    def inv_len2(self) -> NDArray:
        """``(n, 1)``: ``1 / l_k^2`` (1 / length units^2)."""
        return (1.0 / self.lengths**2)[:, None]

    @_lazy
    def rr(self) -> NDArray:
        """``(n, Mc)`` circle radii plus each link's radius."""
        return self.packed.circle_radius + self.lr

    @_lazy
    def polygon_axes(self) -> PolygonAxes:
        """``(Mp, V)``: the polygons' separating-axis data
        (:func:`elastic.geometry.polygon_distance.polygon_axes`)."""
        return polygon_axes(self.packed.polygon_vertices)

    def per_obstacle(
        self, q: ArrayLike, dt: ArrayLike | None = None, exact_below: float = np.inf
    ) -> NDArray:
        """``(..., M)`` signed clearance between the arm at ``q (..., n)`` and each obstacle.

        Args:
            q: configurations ``(..., n)``.
            dt: optional time offsets (s) broadcastable to ``q.shape[:-1]`` (the obstacles
                predicted then: ``c + v dt``, or along their paths).
            exact_below: polygons are measured only at configurations where the clearance to some
                polygon's bounding disc (a lower bound of the clearance to the polygon) is <= this
                (length units); elsewhere the bound is reported, so any decision "clearance <= x"
                with x <= exact_below is exact.
        """
        q = np.asarray(q, dtype=float)
        if self._finite and jit.compiled():
            out = clearance_compiled.per_obstacle(self, q, dt, exact_below)
            bad = _not_finite(q, dt)
            return out if bad is None else np.where(bad[..., None], np.nan, out)
        return clearance_reference.per_obstacle(self, q, dt, exact_below)

    def witnesses(
        self, q: NDArray, dt: NDArray | None = None, within: float = np.inf
    ) -> LinkWitnesses:
        """Distances ``(..., n, M)`` of the arm at ``q (..., n)`` to every obstacle, with witnesses.

        Circles: ``p = a + s e`` and ``n = (p - c) / |p - c|`` (the link's left normal when the
        centre lies on its centreline). Polygons: the distance of :meth:`per_obstacle` per link,
        and the witness point and normal of :func:`elastic.geometry.primitives.segment_polygon`
        only for the pairs closer than ``within`` (length units; the strip passes its influence
        distance, beyond which a pair exerts no force); farther pairs get point ``o_k`` and a zero
        normal. At configurations where every polygon's bounding disc is at least ``within`` from
        every link, the polygons are not measured: their distance is the disc's (a lower bound,
        itself >= ``within``). ``dt`` (s) broadcastable to ``q.shape[:-1]`` predicts the
        obstacles (x + v dt).
        """
        if self._finite and jit.compiled():
            return clearance_compiled.witnesses(self, q, dt, within)
        return clearance_reference.witnesses(self, q, dt, within)

    def repulsion(
        self, q: NDArray, dt: NDArray | None, d0: float, k_r: float
    ) -> tuple[NDArray, NDArray | None]:
        """``(clearance (...), torques (..., n) or None)``: the least distance of
        :meth:`witnesses` ``(q, dt, within=d0)`` per configuration, and
        :func:`elastic.strip.forces.external_torques_witnesses` of them (None when no pair is within
        ``d0``). Compiled, it is one pass that keeps no witnesses. The self-terms as
        :meth:`clearance`: the self-distance's minimum and its repulsion
        (:func:`elastic.geometry.self_collision.self_repulsion`) added, ``-inf`` outside the limits.
        """
        if self.m == 0:
            clear, ext = np.full(q.shape[:-1], np.inf), None
        elif self._finite and jit.compiled() and q.ndim == 2:
            clear, ext = clearance_compiled.repulsion(self, q, dt, d0, k_r)
        else:
            w = self.witnesses(q, dt, d0)
            clear = np.minimum.reduce(np.minimum.reduce(w.distance, axis=-1), axis=-1)
            ext = external_torques_witnesses(w, d0, k_r)
        if self.arm.self_pairs.size:
            own, own_ext = self_collision.self_repulsion(self.arm, q, d0, k_r)
            clear = np.minimum(clear, own)
            if own_ext is not None:
                ext = own_ext if ext is None else ext + own_ext
        return self._fail_closed(q, dt, clear), ext

    def _fail_closed(self, q: NDArray, dt: ArrayLike | None, clear: NDArray) -> NDArray:
        """``clear`` with NaN where ``q`` or ``dt`` is not finite (whatever a kernel's ``min``
        made of it: a NaN counts as collision, never as free) and ``-inf`` at the configurations
        outside the arm's joint limits."""
        bad = _not_finite(q, dt)
        if bad is not None:
            clear = np.where(bad, np.nan, clear)
        if not self.arm.has_limits:
            return clear
        arm = self.arm
        inside = np.logical_and.reduce((q >= arm.lower) & (q <= arm.upper), axis=-1)
        return np.where(inside, clear, -np.inf)

    def clearance(
        self, q: ArrayLike, dt: ArrayLike | None = None, exact_below: float = np.inf
    ) -> NDArray:
        """``(...)`` minimum signed clearance (+inf without obstacles); arguments as above.

        The arm's own terms are part of the minimum: with ``self_collision`` the self-distance
        (:func:`elastic.geometry.self_collision.self_clearance`), and a configuration outside the
        joint
        limits has clearance ``-inf`` (it fails closed, as NaN does). :meth:`per_obstacle` and
        :meth:`witnesses` are the obstacles' alone.
        """
        q = np.asarray(q, dtype=float)
        if self.m == 0:
            out = np.full(q.shape[:-1], np.inf)
        elif self._finite and jit.compiled():  # a non-finite row is made NaN once, below
            per = clearance_compiled.per_obstacle(self, q, dt, exact_below)
            out = np.minimum.reduce(per, axis=-1)
        else:
            out = np.minimum.reduce(self.per_obstacle(q, dt, exact_below), axis=-1)
        if self.arm.self_pairs.size:
            out = np.minimum(out, self_collision.self_clearance(self.arm, q))
        return self._fail_closed(q, dt, out)


def _not_finite(q: NDArray, dt: ArrayLike | None) -> NDArray | None:
    """``(...)`` bool: the configurations ``q (..., n)`` with a non-finite joint or time offset
    ``dt`` (broadcast to ``q.shape[:-1]``); None when every one is finite (the common case)."""
    ok = np.isfinite(q).all()
    if dt is not None:
        ok = ok and bool(np.isfinite(dt).all())
    if ok:
        return None
    bad = ~np.isfinite(q).all(axis=-1)
    if dt is not None:
        bad = bad | ~np.isfinite(np.broadcast_to(np.asarray(dt, dtype=float), bad.shape))
    return bad
