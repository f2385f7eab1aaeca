"""The sampled configuration space of a 2-link arm: occupancy and clearance on a grid.

The configuration space of a 2-link arm is the torus [0, 2 pi)^2. :func:`cspace_grid` samples it at
``N = round(360 / resolution_deg)`` points per joint, exploiting its structure: link 1's collision
depends on q1 only, link 2's on the elbow ``e(q1)`` and its absolute angle ``theta = q1 + q2``. For
a disc ``(c, R)`` (``R`` = obstacle radius + link radius + margin) and a segment of length ``l``
from ``e`` with direction ``theta``, the ray's first contact with the disc is at distance
``d cos phi - sqrt(R^2 - d^2 sin^2 phi)`` (``d = |c - e|``, ``phi`` the angle from the direction of
``c - e``), increasing in ``|phi|``, so the directions that hit form one interval
``|phi| <= phi_max``:

    d <= R: every direction;   d - R > l: none;
    sqrt(d^2 - R^2) <= l: phi_max = asin(R / d)      (the tangent is reached);
    otherwise: phi_max = acos((d^2 + l^2 - R^2) / (2 d l))   (the tip is on the circle).

These intervals are rasterised into the grid with a cumulative sum. The clearance grid and the
polygons' occupancy use the package's capsule distances over the grid,
:func:`elastic.geometry.primitives.point_segment_xy` for discs and
:func:`elastic.geometry.primitives.segment_polygon_xy` for polygons (the numpy reference of the
compiled search, :mod:`elastic.planners.grid_astar_kernels`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from elastic.errors import InputError
from elastic.geometry.angles import TWO_PI, wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.packed import PackedScene
from elastic.geometry.primitives import point_segment_xy, polygon_axes, segment_polygon_xy
from elastic.geometry.scene import Scene
from elastic.validate import check_resolution_deg, positive

_POLY_CHUNK = 400_000  # segment-polygon pairs per vectorised batch


class CSpace(NamedTuple):
    """A sampled configuration space of a 2-link arm over the torus ``[0, 2 pi)^2``.

    Attributes:
        occupied: ``(N, N)`` bool; ``occupied[i, k]`` is True when the configuration at the grid
            point ``(angles[i], angles[k])`` collides (clearance <= margin); a cell is labelled by
            its grid point only, not by the region around it.
        angles: ``(N,)`` grid angles ``i * step`` (rad), the same for both joints.
        step: grid spacing ``2 pi / N`` (rad).
        clearance: ``(N, N)`` signed clearance (length units, margin not subtracted) at the grid
            points, or ``None`` when not requested.
    """

    occupied: NDArray
    angles: NDArray
    step: float
    clearance: NDArray | None


def grid_size(resolution_deg: float) -> int:
    """Cells per joint, ``N = round(360 / resolution_deg)``: 4 to 720 over the planners' range.

    Raises:
        InputError: ``resolution_deg`` outside :data:`elastic.RESOLUTION_DEG_RANGE`.
    """
    return round(360.0 / check_resolution_deg(resolution_deg))


def hit_intervals(
    start: NDArray, centers: NDArray, radii: NDArray, length: float
) -> tuple[NDArray, NDArray]:
    """Directions in which a segment of ``length`` from ``start`` touches each disc (closed form).

    Args:
        start: ``(..., 2)`` segment origins; centers ``(M, 2)``; radii ``(M,)`` (inflated).

    Returns:
        ``(alpha, half)`` each ``(..., M)``: the segment at absolute angle ``theta`` touches disc j
        iff ``|wrap_angle(theta - alpha)| <= half``; ``half < 0`` means never, ``half > pi`` always.
    """
    v = centers - start[..., None, :]
    d2 = np.sum(v * v, axis=-1)
    d = np.sqrt(d2)
    alpha = np.arctan2(v[..., 1], v[..., 0])
    r = radii
    with np.errstate(divide="ignore", invalid="ignore"):
        half_tangent = np.arcsin(np.clip(r / d, -1.0, 1.0))
        cos_tip = (d2 + length * length - r * r) / (2.0 * d * length)
        half_tip = np.arccos(np.clip(cos_tip, -1.0, 1.0))
    tangent_len = np.sqrt(np.maximum(d2 - r * r, 0.0))
    half = np.where(tangent_len <= length, half_tangent, half_tip)
    half = np.where(d - r > length, -1.0, half)
    half = np.where(d <= r, 4.0, half)
    return alpha, half


def _rasterise(alpha: NDArray, half: NDArray, step: float, n: int) -> NDArray:
    """``(N1, N)`` bool: ``[i, k]`` hit when ``|wrap_angle((i + k) step - alpha[i, j])| <= half``.

    Each interval of absolute-angle indices ``t in [lo, hi]`` becomes the q2 indices ``t - i``
    (mod N); the hit cells of all intervals are enumerated at once (O(number of hit cells)).
    """
    n1 = alpha.shape[0]
    i = np.arange(n1)[:, None]
    lo = np.ceil((alpha - half) / step).astype(np.int64) - i
    hi = np.floor((alpha + half) / step).astype(np.int64) - i
    count = np.where(half < 0, 0, np.clip(hi - lo + 1, 0, n))
    full_row = np.any((count >= n) | (half > np.pi), axis=1)
    out = np.zeros((n1, n), dtype=bool)
    out[full_row] = True
    c = np.where(full_row[:, None], 0, count).ravel()
    total = int(c.sum())
    if total:
        first = np.repeat(np.cumsum(c) - c, c)
        col = np.repeat(lo.ravel(), c) + (np.arange(total) - first)
        row = np.repeat(np.broadcast_to(i, lo.shape).ravel(), c)
        out.ravel()[row * n + np.mod(col, n)] = True
    return out


def _polygon_clearance(start: NDArray, e: NDArray, length: float, verts: NDArray) -> NDArray:
    """``(..., Mp)`` signed distances from the segments ``start -> start + e`` (``(..., 2)``, of
    ``length``) to the polygons ``verts (Mp, V, 2)``, evaluated in chunks along axis 0."""
    a = np.broadcast_to(start, np.broadcast_shapes(start.shape, e.shape))
    e = np.broadcast_to(e, a.shape)
    axes = polygon_axes(verts)
    inv = 1.0 / (length * length)
    rows = max(1, _POLY_CHUNK // max(1, int(np.prod(a.shape[1:-1])) * len(verts)))
    out = []
    for s in range(0, a.shape[0], rows):
        ax, ay = a[s : s + rows, ..., 0, None], a[s : s + rows, ..., 1, None]
        ex, ey = e[s : s + rows, ..., 0, None], e[s : s + rows, ..., 1, None]
        out.append(segment_polygon_xy(ax, ay, ex, ey, axes, inv))
    return np.concatenate(out, axis=0)


def cspace_grid(
    arm: PlanarArm,
    scene: Scene,
    resolution_deg: float,
    *,
    margin: float = 0.0,
    with_clearance: bool = False,
) -> CSpace:
    """The sampled C-space of a 2-link arm: occupancy (and optionally clearance) at grid points.

    Occupancy of discs comes from the closed-form hit intervals (module docstring) rasterised per
    q1 row; polygons from ``segment_polygon_xy`` over every grid configuration. Cost: O(N M)
    interval evaluations plus an O(N^2) cumulative sum for discs.

    Args:
        arm: a 2-link :class:`PlanarArm`.
        scene: the obstacles (their positions now; velocities are ignored).
        resolution_deg: target grid spacing (degrees, in ``elastic.RESOLUTION_DEG_RANGE``,
            [0.5, 90]);
            the grid has ``N = round(360 / resolution_deg)`` points per joint, spacing
            ``2 pi / N``.
        margin: required clearance (length units, >= 0); a configuration with clearance <= margin
            counts as occupied.
        with_clearance: also compute the ``(N, N)`` signed clearance grid (vectorised, closed form
            for discs).

    An obstacle with a non-finite coordinate (possible only through the unchecked ``trusted``
    constructors) occupies every cell, with a NaN clearance: unknown counts as collision.

    Raises:
        InputError: an arm that is not 2-link, a resolution outside the range.
    """
    if not isinstance(arm, PlanarArm) or arm.n != 2:
        raise InputError(f"the C-space grid is for 2-link PlanarArms, got {arm!r}")
    if not isinstance(scene, Scene):
        raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
    n = grid_size(resolution_deg)
    margin = positive(margin, "margin", allow_zero=True)
    step = TWO_PI / n
    angles = np.arange(n) * step
    packed = scene.packed
    if not all(np.isfinite(a).all() for a in packed[:-1]):  # an unknown obstacle: nothing is free
        full = np.full((n, n), np.nan) if with_clearance else None
        return CSpace(np.ones((n, n), dtype=bool), angles, step, full)
    u = np.stack((np.cos(angles), np.sin(angles)), axis=-1)  # (N, 2) unit vectors at grid angles
    occupied = _disc_occupancy(arm, packed, angles, u, margin)
    polygons = packed.polygon_vertices
    dirs = _link2_directions(u) if with_clearance or len(polygons) else None
    clearance = None
    if with_clearance:
        assert dirs is not None
        clearance = _disc_clearance(arm, packed, u, dirs)
    if len(polygons):
        assert dirs is not None
        poly = _polygon_grid(arm, polygons, u, dirs)
        occupied |= ~(poly - arm.link_radius > margin)  # NaN counts as collision
        if clearance is not None:
            clearance = np.minimum(clearance, poly)
    if clearance is not None:
        clearance = clearance - arm.link_radius
    return CSpace(occupied, angles, step, clearance)


def _disc_occupancy(
    arm: PlanarArm, packed: PackedScene, angles: NDArray, u: NDArray, margin: float
) -> NDArray:
    """``(N, N)`` cells where a link is within ``margin`` of a disc: hit intervals, rasterised.

    Link 1 at angle ``angles[i]`` hits a row outright; link 2 from the elbow ``l1 u[i]`` hits the
    cells of its absolute-angle intervals (:func:`hit_intervals`, :func:`_rasterise`).
    """
    n = len(angles)
    if not len(packed.circle_radius):
        return np.zeros((n, n), dtype=bool)
    l1, l2 = (float(x) for x in arm.lengths)
    grown = packed.circle_radius + arm.link_radius + margin
    centers = packed.circle_center
    a1, h1 = hit_intervals(np.zeros(2), centers, grown, l1)
    row_hit = np.any(np.abs(wrap_angle(angles[:, None] - a1)) <= h1, axis=1)
    a2, h2 = hit_intervals(l1 * u, centers, grown, l2)
    occupied = _rasterise(a2, h2, TWO_PI / n, n)
    occupied[row_hit] = True
    return occupied


def _link2_directions(u: NDArray) -> tuple[NDArray, NDArray]:
    """``(cos, sin)`` of link 2's absolute angle ``(i + k) h``, each ``(N, N)``: sliding windows
    of the doubled table of grid unit vectors ``u (N, 2)``."""
    n = len(u)
    table = np.concatenate((u, u[:-1]))
    cos_t = np.ascontiguousarray(sliding_window_view(table[:, 0], n))
    sin_t = np.ascontiguousarray(sliding_window_view(table[:, 1], n))
    return cos_t, sin_t


def _disc_clearance(
    arm: PlanarArm, packed: PackedScene, u: NDArray, dirs: tuple[NDArray, NDArray]
) -> NDArray:
    """``(N, N)`` least distance from the links' centrelines to the discs (+inf without discs):
    link 1 along ``l1 u[i]`` from the base, link 2 along ``l2 (cos, sin)[i, k]`` from the elbow,
    one disc at a time (:func:`elastic.geometry.primitives.point_segment_xy`)."""
    n = len(u)
    centers, radii = packed.circle_center, packed.circle_radius
    if not len(radii):
        return np.full((n, n), np.inf)
    l1, l2 = (float(x) for x in arm.lengths)
    e0, e1 = l1 * u[:, 0], l1 * u[:, 1]  # link 1's vector, the elbow
    f0, f1 = l2 * dirs[0], l2 * dirs[1]  # link 2's vectors
    inv1, inv2 = 1.0 / (l1 * l1), 1.0 / (l2 * l2)
    best1, best2 = np.full(n, np.inf), np.full((n, n), np.inf)
    for (cx, cy), r in zip(centers, radii, strict=True):
        np.minimum(best1, point_segment_xy(cx, cy, 0.0, 0.0, e0, e1, inv1)[0] - r, out=best1)
        d2 = point_segment_xy(cx, cy, e0[:, None], e1[:, None], f0, f1, inv2)[0]
        d2 -= r
        np.minimum(best2, d2, out=best2)
    return np.minimum(best2, best1[:, None])


def _polygon_grid(
    arm: PlanarArm, polygons: NDArray, u: NDArray, dirs: tuple[NDArray, NDArray]
) -> NDArray:
    """``(N, N)`` least signed distance from the links' centrelines to the polygons."""
    n = len(u)
    l1, l2 = (float(x) for x in arm.lengths)
    elbow = l1 * u
    p1 = _polygon_clearance(np.zeros((n, 2)), elbow, l1, polygons).min(axis=-1)
    p2 = _polygon_clearance(elbow[:, None, :], l2 * np.stack(dirs, axis=-1), l2, polygons)
    return np.minimum(p2.min(axis=-1), p1[:, None])
