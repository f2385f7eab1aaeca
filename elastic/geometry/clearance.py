"""The lean kernel behind ``Scene.clearance`` and the strip's forces: arm-to-obstacle distances.

Planners and certificates ask "how far is the arm from each obstacle" millions of times and need no
witness points: :meth:`ClearanceKernel.per_obstacle` and :meth:`ClearanceKernel.clearance`
compute only distances. The strip needs witness points and normals for the pairs within its
influence distance: :meth:`ClearanceKernel.witnesses`. Links and circle centres are complex
numbers ``x + iy`` (fewer numpy calls than coordinate pairs; reductions over a length-2 axis are
slow); the polygons' separating-axis data is built once per scene, on first need. The kernel
reads only the scene's packed form (:class:`elastic.geometry.packed.PackedScene`). The arithmetic
is that of :func:`elastic.geometry.primitives.segment_circle` and
:func:`elastic.geometry.primitives.segment_polygon`
(signed: negative is penetration depth), which the tests check it against.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.geometry import clearance_compiled, self_collision
from elastic.geometry.arm import PlanarArm
from elastic.geometry.packed import PackedScene
from elastic.geometry.primitives import segment_polygon
from elastic.geometry.witnesses import LinkWitnesses, external_torques_witnesses


def _unit_clip(x: NDArray) -> NDArray:
    """``clip(x, 0, 1)`` in place, by two ufuncs (``np.clip`` costs several times more)."""
    np.maximum(x, 0.0, out=x)
    return np.minimum(x, 1.0, out=x)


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
        self.m = packed.size
        self.circle_index, self.polygon_index = packed.circle_index, packed.polygon_index
        self.radii, self.poly_vel = packed.circle_radius, packed.polygon_velocity
        self.bound_radii = packed.polygon_radius
        self.lengths = arm.lengths
        self.lr = arm.link_radii[:, None]  # (n, 1): each link's radius
        self._base = complex(arm.base[0], arm.base[1])
        self._verts = packed.polygon_vertices
        self._prepared = False  # the polygons' separating-axis data, built on first need
        self._packed = packed
        self.compiled_args: tuple | None = None  # built by elastic.geometry.clearance_compiled
        # Built on first use (a kernel is made per scene snapshot, every control tick): the
        # reference's complex coordinates below, and whether the scene is finite.

    @_lazy
    def _finite(self) -> bool:
        """Every obstacle number is finite (the compiled kernels take finite scenes only; NaN
        handling stays the reference's)."""
        pk = self._packed
        parts = [a.ravel() for a in pk[:-1] if a.dtype.kind == "f"]
        return bool(np.isfinite(np.concatenate(parts)).all()) if parts else True

    @_lazy
    def inv_len2(self) -> NDArray:
        """``(n, 1)``: ``1 / l_k^2``."""
        return (1.0 / self.lengths**2)[:, None]

    @_lazy
    def cz(self) -> NDArray:
        """``(Mc,)`` circle centres as complex numbers ``x + iy``."""
        c = self._packed.circle_center
        return c[:, 0] + 1j * c[:, 1]

    @_lazy
    def vz(self) -> NDArray:
        """``(Mc,)`` circle velocities, complex."""
        v = self._packed.circle_velocity
        return v[:, 0] + 1j * v[:, 1]

    @_lazy
    def bound_z(self) -> NDArray:
        """``(Mp,)`` the centres of the polygons' bounding discs, complex."""
        c = self._packed.polygon_center
        return c[:, 0] + 1j * c[:, 1]

    @_lazy
    def poly_vz(self) -> NDArray:
        """``(Mp,)`` polygon velocities, complex."""
        return self.poly_vel[:, 0] + 1j * self.poly_vel[:, 1]

    @_lazy
    def rr(self) -> NDArray:
        """``(n, Mc)`` circle radii plus each link's radius."""
        return self.radii + self.lr

    def shift_z(self, polygons: bool, dt: NDArray) -> NDArray:
        """``(..., M_f)`` complex: the circles' (or the polygons') displacements ``dt`` (s,
        broadcastable to ``(M_f,)``) after the snapshot: ``dt v`` at constant velocity, the
        path tables' otherwise (:meth:`elastic.geometry.packed.PackedScene.circle_shift`)."""
        pk = self._packed
        if not pk.has_paths:
            return dt * (self.poly_vz if polygons else self.vz)
        d = pk.polygon_shift(dt) if polygons else pk.circle_shift(dt)
        return d[..., 0] + 1j * d[..., 1]

    def polygon_shift_z(self, poly: NDArray, dt: ArrayLike) -> NDArray:
        """``(K,)`` complex: the translation of polygon ``poly[i]`` (family index) at ``dt[i]``
        (s; or one ``dt`` for all)."""
        if not self._packed.has_paths:
            return self.poly_vz[poly] * dt
        d = self._packed.polygon_shift(np.broadcast_to(dt, poly.shape), poly)
        return d[..., 0] + 1j * d[..., 1]

    def _prepare_polygons(self) -> None:
        """Edges, edge normals and the vertices' projections on them (the separating axes)."""
        self._prepared = True
        verts = self._verts  # (Mp, V, 2), padded with vertex 0 (zero-length edges)
        vz = verts[..., 0] + 1j * verts[..., 1]
        ez = np.concatenate((vz[:, 1:], vz[:, :1]), axis=1) - vz
        length = np.abs(ez)
        real = length > 1e-12
        nz = -1j * ez / np.maximum(length, 1e-300)  # outward for CCW vertices
        nz = np.where(real, nz, nz[:, :1])  # padded edges: repeat axis 0
        proj = (nz.conj()[:, :, None] * vz[:, None, :]).real  # (Mp, axes, V)
        self.vx, self.vy = verts[..., 0], verts[..., 1]
        self.ex, self.ey = ez.real, ez.imag
        self.inv_elen2 = np.where(real, 1.0 / np.maximum(length * length, 1e-300), 0.0)
        self.nx, self.ny = nz.real, nz.imag
        self.pmin = np.minimum.reduce(proj, axis=-1)
        self.pmax = np.maximum.reduce(proj, axis=-1)
        self.poly_z, self.edge_z = vz, ez

    def _links(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """Link start points ``a`` and vectors ``e_k = l_k exp(i theta_k)``, complex, ``(..., n)``.

        ``theta_k`` is the absolute angle of link k (the sum of the joint angles up to k); ``a_0``
        is the base.
        """
        e = np.exp(1j * np.add.accumulate(q, axis=-1))
        e *= self.lengths
        a = np.add.accumulate(e, axis=-1)
        a -= e
        if self._base:
            a += self._base
        return a, e

    def _circles(
        self,
        a: NDArray,
        e: NDArray,
        dt: NDArray | None,
        bound: bool = False,
        per_link: bool = False,
    ) -> NDArray:
        """``(..., Mc)``: ``min_k |c - a_k - s e_k| - r - r_k``, ``s = clip(Re((c-a) e*) / l^2,
        0, 1)``, the capsules' distances (``r_k`` the link radii).

        ``bound=True`` measures the polygons' bounding discs instead; ``dt (..., 1, 1)`` moves the
        centres by their velocities; ``per_link`` keeps the links apart, ``(..., n, Mc)``.
        """
        if bound:
            c, r = self.bound_z, self.bound_radii
        else:
            c, r = self.cz, self.radii
        if dt is not None:
            c = c + self.shift_z(bound, dt)  # (..., 1, Mc)
        ac = c - a[..., None]  # (..., n, Mc)
        ez = e[..., None]
        s = (ac * ez.conj()).real
        s *= self.inv_len2
        ac -= _unit_clip(s) * ez
        d = np.abs(ac)
        d -= r
        d -= self.lr
        return d if per_link else np.minimum.reduce(d, axis=-2)

    def _polygons(
        self,
        ax: NDArray,
        ay: NDArray,
        dx: NDArray,
        dy: NDArray,
        dt: NDArray | None,
        per_link: bool = False,
    ) -> NDArray:
        """``(..., Mp)``: segment to convex polygon, as
        :func:`elastic.geometry.primitives.segment_polygon`.

        Apart: the least of end points to edges and vertices to the segment. Overlapping (the
        projections overlap on every edge normal and on the segment's normal): minus the least
        overlap. ``dt (..., 1, 1)`` translates the polygons by their velocities. The least over
        the links, or ``(..., n, Mp)`` per link with ``per_link``; each link's radius subtracted.
        """
        if not self._prepared:
            self._prepare_polygons()
        ax, ay = ax[..., None, None], ay[..., None, None]  # (..., n, 1, 1)
        bx, by = ax + dx[..., None, None], ay + dy[..., None, None]
        dx, dy = dx[..., None, None], dy[..., None, None]
        inv_l2 = self.inv_len2[:, :, None]  # (n, 1, 1)
        vx, vy, pmin, pmax = self.vx, self.vy, self.pmin, self.pmax
        if dt is not None:
            if self._packed.has_paths:
                shift = self._packed.polygon_shift(dt)[..., None, :]  # (..., 1, Mp, 1, 2)
                sx, sy = shift[..., 0], shift[..., 1]
            else:
                sx = dt[..., None] * self.poly_vel[:, 0, None]  # (..., 1, Mp, 1)
                sy = dt[..., None] * self.poly_vel[:, 1, None]
            vx, vy = vx + sx, vy + sy
            shift = self.nx * sx + self.ny * sy  # projections move with the translation
            pmin, pmax = pmin + shift, pmax + shift

        def to_edges(px: NDArray, py: NDArray) -> NDArray:
            wx, wy = px - vx, py - vy
            t = _unit_clip((wx * self.ex + wy * self.ey) * self.inv_elen2)
            gx, gy = wx - t * self.ex, wy - t * self.ey
            return gx * gx + gy * gy

        wx, wy = vx - ax, vy - ay  # (..., n, Mp, V) vertices relative to a
        s = _unit_clip((wx * dx + wy * dy) * inv_l2)
        gx, gy = wx - s * dx, wy - s * dy
        d2 = np.minimum(np.minimum(to_edges(ax, ay), to_edges(bx, by)), gx * gx + gy * gy)
        apart = np.sqrt(d2.min(axis=-1))  # (..., n, Mp)
        pa, pb = self.nx * ax + self.ny * ay, self.nx * bx + self.ny * by
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        over_e = np.minimum(pmax - lo, hi - pmin).min(axis=-1)
        side = (wy * dx - wx * dy) * np.sqrt(inv_l2)  # vertices along the segment's normal
        over_s = np.minimum(side.max(axis=-1), -side.min(axis=-1))
        over = np.minimum(over_e, over_s)
        raw = np.where(over > 0, -over, apart)
        raw -= self.lr
        return raw if per_link else raw.min(axis=-2)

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
            return clearance_compiled.per_obstacle(self, q, dt, exact_below)
        out = np.empty((*q.shape[:-1], self.m))
        a, e = self._links(q)
        dt_arr = None
        if dt is not None:
            dt_arr = np.asarray(dt, dtype=float)
            if dt_arr.shape != q.shape[:-1]:
                dt_arr = np.broadcast_to(dt_arr, q.shape[:-1])
            dt_arr = dt_arr[..., None, None]
        if self.circle_index.size:
            out[..., self.circle_index] = self._circles(a, e, dt_arr)
        if self.polygon_index.size:
            disc = self._circles(a, e, dt_arr, bound=True)  # (..., Mp)
            near = np.any(disc <= exact_below, axis=-1)
            if np.all(near):
                disc = self._polygons(a.real, a.imag, e.real, e.imag, dt_arr)
            elif np.any(near):
                sub_dt = None if dt_arr is None else dt_arr[near]
                an, en = a[near], e[near]
                disc[near] = self._polygons(an.real, an.imag, en.real, en.imag, sub_dt)
            out[..., self.polygon_index] = disc
        return out

    def _circle_witnesses(self, a: NDArray, e: NDArray, dt: NDArray | None) -> LinkWitnesses:
        """Distances and witnesses of the links ``a + s e`` (:meth:`_links`) to the circles.

        The arithmetic of :func:`elastic.geometry.primitives.segment_circle_xy`
        (``Scene.distances`` for the
        circle columns) in complex numbers, about half the numpy calls: link k runs from
        ``a_k`` along ``e_k = l_k exp(i theta_k)``; ``s = clip(Re((c - a) conj(e)) / l^2, 0, 1)``,
        ``p = a + s e``. ``dt`` (s) broadcastable to the batch shape predicts the centres
        (c + v dt).
        """
        c = self.cz
        if dt is not None:
            c = c + self.shift_z(False, np.asarray(dt)[..., None, None])
        ac = c - a[..., None]  # (..., n, Mc)
        ez = e[..., None]
        s = (ac * ez.conj()).real
        s *= self.inv_len2
        _unit_clip(s)
        g = s * ez
        g -= ac  # p - c
        d = np.abs(g)
        if d.size and np.minimum.reduce(d, axis=None) < 1e-12:  # a centre on a centreline
            on = d < 1e-12
            normal = np.where(on, 1j * ez / self.lengths[:, None], g / np.where(on, 1.0, d))
        else:
            normal = g / d
        d -= self.rr
        return LinkWitnesses(d, c + g, normal, a)

    def witnesses(
        self, q: NDArray, dt: NDArray | None = None, within: float = np.inf
    ) -> LinkWitnesses:
        """Distances ``(..., n, M)`` of the arm at ``q (..., n)`` to every obstacle, with witnesses.

        Circles as :meth:`_circle_witnesses`. Polygons: the distance of :meth:`per_obstacle` per
        link, and the witness point and normal of
        :func:`elastic.geometry.primitives.segment_polygon` only
        for the pairs closer than ``within`` (length units; the strip passes its influence
        distance, beyond which a pair exerts no force); farther pairs get point ``o_k`` and a zero
        normal. At configurations where every polygon's bounding disc is at least ``within`` from
        every link, the polygons are not measured: their distance is the disc's (a lower bound,
        itself >= ``within``). ``dt`` (s) broadcastable to ``q.shape[:-1]`` predicts the
        obstacles (x + v dt).
        """
        if self._finite and jit.compiled():
            return clearance_compiled.witnesses(self, q, dt, within)
        origin, link_e = self._links(q)
        if not self.polygon_index.size:
            return self._circle_witnesses(origin, link_e, dt)
        n = q.shape[-1]
        shape = (*q.shape[:-1], n, self.m)
        distance = np.empty(shape)
        point = np.zeros(shape, dtype=complex)
        normal = np.zeros(shape, dtype=complex)
        if self.circle_index.size:
            wc = self._circle_witnesses(origin, link_e, dt)
            cols = self.circle_index
            distance[..., cols], point[..., cols], normal[..., cols] = wc[:3]
        dt_b = None
        if dt is not None:
            dt_b = np.broadcast_to(np.asarray(dt, dtype=float), q.shape[:-1])
        dt_p = None if dt_b is None else dt_b[..., None, None]
        raw = self._circles(origin, link_e, dt_p, bound=True, per_link=True)  # (..., n, Mp)
        near = np.any(raw < within, axis=(-2, -1))  # (...,)
        if np.all(near):
            raw = self._polygons(origin.real, origin.imag, link_e.real, link_e.imag, dt_p, True)
        elif np.any(near):
            a_n, e_n = origin[near], link_e[near]
            dt_n = None if dt_p is None else dt_p[near]
            raw[near] = self._polygons(a_n.real, a_n.imag, e_n.real, e_n.imag, dt_n, True)
        distance[..., self.polygon_index] = raw
        active = raw < within  # (..., n, Mp)
        if np.any(active):
            where = np.nonzero(active)
            link, poly = where[:-1], where[-1]
            a, e = origin[link], link_e[link]  # (K,)
            shift = self.polygon_shift_z(poly, 0.0 if dt_b is None else dt_b[where[:-2]])
            v = self.poly_z[poly] + shift[:, None]  # (K, V)
            pt, nm = self._polygon_witnesses(a, e, v, self.edge_z[poly], self.inv_elen2[poly])
            # The centreline touches the polygon: SAT witnesses.
            inside = raw[active] + self.lr[link[-1], 0] <= 1e-12
            if np.any(inside):
                a2, b2 = a[inside], a[inside] + e[inside]
                res = segment_polygon(
                    np.stack((a2.real, a2.imag), -1),
                    np.stack((b2.real, b2.imag), -1),
                    np.stack((v[inside].real, v[inside].imag), -1),
                )
                pt[inside] = res.point_segment[..., 0] + 1j * res.point_segment[..., 1]
                nm[inside] = res.normal[..., 0] + 1j * res.normal[..., 1]
            sub_p = np.zeros(active.shape, dtype=complex)
            sub_n = np.zeros(active.shape, dtype=complex)
            sub_p[active], sub_n[active] = pt, nm
            point[..., self.polygon_index], normal[..., self.polygon_index] = sub_p, sub_n
        return LinkWitnesses(distance, point, normal, origin)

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
        return self._limited(q, clear), ext

    def _limited(self, q: NDArray, clear: NDArray) -> NDArray:
        """``clear`` with ``-inf`` at the configurations outside the arm's joint limits."""
        if not self.arm.has_limits:
            return clear
        arm = self.arm
        inside = np.logical_and.reduce((q >= arm.lower) & (q <= arm.upper), axis=-1)
        return np.where(inside, clear, -np.inf)

    @staticmethod
    def _polygon_witnesses(
        a: NDArray, e: NDArray, v: NDArray, ed: NDArray, inv_elen2: NDArray
    ) -> tuple[NDArray, NDArray]:
        """Witness on the segment ``a -> a + e`` ``(K,)`` and unit normal from polygon ``v (K, V)``.

        The closest pair of two disjoint convex sets involves a vertex of one of them: end points
        against edges ``v_j -> v_j + ed_j``, vertices against the segment, 3V candidates, the
        least taken (complex coordinates). The normal is ``(p - o) / |p - o|`` (undefined, and
        replaced by the caller, when the segment touches the polygon).
        """
        b = a + e
        a_, b_, e_ = a[:, None], b[:, None], e[:, None]

        def on_edges(p: NDArray) -> NDArray:
            t = ((p - v) * ed.conj()).real
            t *= inv_elen2
            return v + _unit_clip(t) * ed

        s = ((v - a_) * e_.conj()).real
        s /= (e * e.conj()).real[:, None]
        on_seg = a_ + _unit_clip(s) * e_
        p_link = np.concatenate(
            (np.broadcast_to(a_, v.shape), np.broadcast_to(b_, v.shape), on_seg), axis=1
        )
        p_obs = np.concatenate((on_edges(a_), on_edges(b_), v), axis=1)
        g = p_link - p_obs
        d2 = g.real * g.real + g.imag * g.imag
        pick = np.argmin(d2, axis=1)[:, None]
        p, o = np.take_along_axis(p_link, pick, 1)[:, 0], np.take_along_axis(p_obs, pick, 1)[:, 0]
        g = p - o
        d = np.abs(g)
        return p, g / np.where(d > 0, d, 1.0)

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
        else:
            out = np.minimum.reduce(self.per_obstacle(q, dt, exact_below), axis=-1)
        if self.arm.self_pairs.size:
            out = np.minimum(out, self_collision.self_clearance(self.arm, q))
        return self._limited(q, out)
