"""The numpy reference of :class:`elastic.geometry.clearance.ClearanceKernel`: broadcast distances.

For configurations ``q (..., n)`` link k runs from ``a_k`` along ``e_k = l_k (cos theta_k, sin
theta_k)`` (``theta_k = q_0 + ... + q_k``, ``a_0`` the base, ``a_{k+1} = a_k + e_k``: the
kinematics of :mod:`elastic.geometry.kinematics`), by coordinates, each ``(..., n)``. A capsule is
at ``|c - a - s e| - r - r_k`` from a disc (:func:`elastic.geometry.segment_point.point_segment_xy`)
and at the segment-polygon distance less ``r_k`` from a polygon
(:func:`elastic.geometry.polygon_distance.segment_polygon_xy`): the package's one numpy
reference, broadcast over configurations, links and obstacles, the obstacles predicted ``dt``
seconds on along their paths (:class:`elastic.geometry.packed.PackedScene`). The compiled kernels
(:mod:`elastic.geometry.clearance_kernels`) are the same arithmetic in loops; the tests compare
the two.

``kern`` is the :class:`~elastic.geometry.clearance.ClearanceKernel` (which imports this module:
its type is not named here).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.geometry.polygon_distance import (
    polygon_witness_xy,
    segment_polygon_witness_xy,
    segment_polygon_xy,
    unit_xy,
)
from elastic.geometry.segment_point import point_segment_xy
from elastic.geometry.witnesses import LinkWitnesses

ClearanceKernel = Any
Links = tuple[NDArray, NDArray, NDArray, NDArray]
"""``(ax, ay, ex, ey)``, each ``(..., n)``: the links' start points and vectors."""


def link_vectors(kern: ClearanceKernel, q: NDArray) -> Links:
    """:data:`Links` of configurations ``q (..., n)`` (module docstring)."""
    theta = np.add.accumulate(q, axis=-1)
    ex = np.cos(theta)
    ex *= kern.lengths
    ey = np.sin(theta)
    ey *= kern.lengths
    ax = np.add.accumulate(ex, axis=-1)
    ax -= ex
    ay = np.add.accumulate(ey, axis=-1)
    ay -= ey
    bx, by = kern.arm.base
    if bx != 0.0 or by != 0.0:
        ax += bx
        ay += by
    return ax, ay, ex, ey


def select(links: Links, index: Any) -> Links:
    """The links at ``index`` (a mask or index into the batch)."""
    ax, ay, ex, ey = links
    return ax[index], ay[index], ex[index], ey[index]


def _trailing(links: Links) -> Links:
    """The links with a trailing axis for the obstacles, ``(..., n, 1)``."""
    ax, ay, ex, ey = links
    return ax[..., None], ay[..., None], ex[..., None], ey[..., None]


def _shift(kern: ClearanceKernel, polygons: bool, dt: NDArray) -> tuple[NDArray, NDArray]:
    """``(sx, sy)`` each ``(..., M_f)``: the circles' (or polygons') displacements ``dt`` (s,
    broadcastable to ``(M_f,)``) after the snapshot."""
    pk = kern.packed
    d = pk.polygon_shift(dt) if polygons else pk.circle_shift(dt)
    return d[..., 0], d[..., 1]


def circles(
    kern: ClearanceKernel,
    links: Links,
    dt: NDArray | None,
    bound: bool = False,
    per_link: bool = False,
) -> NDArray:
    """``(..., Mc)``: ``min_k |c - a_k - s e_k| - r - r_k``, the capsules' distances to the discs.

    ``bound=True`` measures the polygons' bounding discs instead; ``dt (..., 1, 1)`` (s) predicts
    the centres; ``per_link`` keeps the links apart, ``(..., n, Mc)``.
    """
    pk = kern.packed
    if bound:
        c, r = pk.polygon_center, pk.polygon_radius
    else:
        c, r = pk.circle_center, pk.circle_radius
    cx, cy = c[:, 0], c[:, 1]
    if dt is not None:
        sx, sy = _shift(kern, bound, dt)  # (..., 1, Mc)
        cx, cy = cx + sx, cy + sy
    d = point_segment_xy(cx, cy, *_trailing(links), kern.inv_len2)[0]  # (..., n, Mc)
    d -= r
    d -= kern.lr
    return d if per_link else np.minimum.reduce(d, axis=-2)


def polygons(
    kern: ClearanceKernel, links: Links, dt: NDArray | None, per_link: bool = False
) -> NDArray:
    """``(..., Mp)``: the capsules' signed distances to the polygons (the least over the links,
    or ``(..., n, Mp)`` per link with ``per_link``); ``dt (..., 1, 1)`` (s) moves them."""
    axes = kern.polygon_axes
    if dt is not None:
        axes = axes.translated(*_shift(kern, True, dt))  # (..., 1, Mp, V)
    raw = segment_polygon_xy(*_trailing(links), axes, kern.inv_len2)  # (..., n, Mp)
    raw -= kern.lr
    return raw if per_link else raw.min(axis=-2)


def per_obstacle(
    kern: ClearanceKernel, q: NDArray, dt: ArrayLike | None, exact_below: float
) -> NDArray:
    """``kern.per_obstacle`` by numpy: the polygons measured only where some bounding disc is
    within ``exact_below``."""
    out = np.empty((*q.shape[:-1], kern.m))
    links = link_vectors(kern, q)
    dt_arr = None
    if dt is not None:
        dt_arr = np.asarray(dt, dtype=float)
        if dt_arr.shape != q.shape[:-1]:
            dt_arr = np.broadcast_to(dt_arr, q.shape[:-1])
        dt_arr = dt_arr[..., None, None]
    if kern.circle_index.size:
        out[..., kern.circle_index] = circles(kern, links, dt_arr)
    if kern.polygon_index.size:
        disc = circles(kern, links, dt_arr, bound=True)  # (..., Mp)
        near = np.any(disc <= exact_below, axis=-1)
        if np.all(near):
            disc = polygons(kern, links, dt_arr)
        elif np.any(near):
            sub_dt = None if dt_arr is None else dt_arr[near]
            disc[near] = polygons(kern, select(links, near), sub_dt)
        out[..., kern.polygon_index] = disc
    return out


def circle_witnesses(kern: ClearanceKernel, links: Links, dt: ArrayLike | None) -> LinkWitnesses:
    """Distances ``(..., n, Mc)`` and witnesses of the links to the circles (``dt`` (s)
    broadcastable to the batch shape predicts them): ``p = a + s e``, the normal ``(p - c) /
    |p - c|`` or the link's left normal when the centre lies on its centreline."""
    pk = kern.packed
    cx, cy = pk.circle_center[:, 0], pk.circle_center[:, 1]
    if dt is not None:
        sx, sy = _shift(kern, False, np.asarray(dt, dtype=float)[..., None, None])
        cx, cy = cx + sx, cy + sy
    ax, ay, ex, ey = _trailing(links)
    d, _, gx, gy = point_segment_xy(cx, cy, ax, ay, ex, ey, kern.inv_len2)
    if d.size and np.minimum.reduce(d, axis=None) < 1e-12:  # a centre on a centreline
        on = d < 1e-12
        safe = np.where(on, 1.0, d)
        length = kern.lengths[:, None]
        normal = np.where(on, -ey / length, gx / safe) + 1j * np.where(on, ex / length, gy / safe)
    else:
        normal = gx / d + 1j * (gy / d)
    point = (cx + gx) + 1j * (cy + gy)
    return LinkWitnesses(d - kern.rr, point, normal, links[0] + 1j * links[1])


def polygon_witnesses(
    kern: ClearanceKernel,
    pairs: tuple[NDArray, NDArray, NDArray, NDArray, NDArray],
    poly: NDArray,
    dt: ArrayLike,
    centreline: NDArray,
) -> tuple[NDArray, NDArray]:
    """``(point, normal)`` complex ``(K,)`` of the pairs of link segments ``pairs = (ax, ay, ex,
    ey, inv_len2)`` (each ``(K,)``) and polygons ``poly (K,)`` (family indices) at ``dt`` (s):
    the witnesses of :func:`~elastic.geometry.polygon_distance.segment_polygon_witness_xy`, the
    closest pair's when apart; ``centreline`` marks the pairs whose centreline may touch the
    polygon (distance <= 1e-12), whose distance is measured again for them."""
    ax, ay, ex, ey, inv = pairs
    sx, sy = _shift_of(kern, poly, dt)
    axes = kern.polygon_axes.take(poly).translated(sx, sy)  # (K, V)
    if not np.any(centreline):
        _, px, py, ox, oy = polygon_witness_xy(ax, ay, ex, ey, axes, inv)
        nx, ny = unit_xy(px - ox, py - oy)
        return px + 1j * py, nx + 1j * ny
    dist = np.ones(len(poly))  # apart, unless the centreline is measured touching
    sub = (ax[centreline], ay[centreline], ex[centreline], ey[centreline])
    dist[centreline] = segment_polygon_xy(*sub, axes.take(centreline), inv[centreline])
    _, px, py, _, _, nx, ny = segment_polygon_witness_xy(ax, ay, ex, ey, axes, dist)
    return px + 1j * py, nx + 1j * ny


def _shift_of(kern: ClearanceKernel, poly: NDArray, dt: ArrayLike) -> tuple[NDArray, NDArray]:
    """``(sx, sy)`` each ``(K,)``: the translation of polygon ``poly[i]`` at ``dt[i]`` (s; or one
    ``dt`` for all)."""
    d = kern.packed.polygon_shift(np.broadcast_to(np.asarray(dt, dtype=float), poly.shape), poly)
    return d[..., 0], d[..., 1]


def witnesses(
    kern: ClearanceKernel, q: NDArray, dt: NDArray | None, within: float
) -> LinkWitnesses:
    """``kern.witnesses`` by numpy: every pair's distance, the witnesses of the pairs closer than
    ``within`` (the others get point ``o_k`` and a zero normal)."""
    links = link_vectors(kern, q)
    if not kern.polygon_index.size:
        return circle_witnesses(kern, links, dt)
    n = q.shape[-1]
    shape = (*q.shape[:-1], n, kern.m)
    distance = np.empty(shape)
    point = np.zeros(shape, dtype=complex)
    normal = np.zeros(shape, dtype=complex)
    if kern.circle_index.size:
        wc = circle_witnesses(kern, links, dt)
        cols = kern.circle_index
        distance[..., cols], point[..., cols], normal[..., cols] = wc[:3]
    dt_b = None
    if dt is not None:
        dt_b = np.broadcast_to(np.asarray(dt, dtype=float), q.shape[:-1])
    dt_p = None if dt_b is None else dt_b[..., None, None]
    raw = circles(kern, links, dt_p, bound=True, per_link=True)  # (..., n, Mp)
    near = np.any(raw < within, axis=(-2, -1))  # (...,)
    if np.all(near):
        raw = polygons(kern, links, dt_p, per_link=True)
    elif np.any(near):
        sub_dt = None if dt_p is None else dt_p[near]
        raw[near] = polygons(kern, select(links, near), sub_dt, per_link=True)
    distance[..., kern.polygon_index] = raw
    active = raw < within  # (..., n, Mp)
    if np.any(active):
        where = np.nonzero(active)
        link, poly = where[:-1], where[-1]
        pairs = (*select(links, link), kern.inv_len2[link[-1], 0])
        centreline = raw[active] + kern.lr[link[-1], 0] <= 1e-12
        t = 0.0 if dt_b is None else dt_b[where[:-2]]
        pt, nm = polygon_witnesses(kern, pairs, poly, t, centreline)
        sub_p = np.zeros(active.shape, dtype=complex)
        sub_n = np.zeros(active.shape, dtype=complex)
        sub_p[active], sub_n[active] = pt, nm
        point[..., kern.polygon_index], normal[..., kern.polygon_index] = sub_p, sub_n
    return LinkWitnesses(distance, point, normal, links[0] + 1j * links[1])
