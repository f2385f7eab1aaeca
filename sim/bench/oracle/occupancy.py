"""Which grid configurations of the paper's 2-link arm meet a set of grown obstacles (closed form).

The oracle's arm-specific code: :func:`meets` answers, for every cell ``origin + h (i, j)`` of
lattice boxes, whether link 1's centreline meets a shape of one
:class:`~sim.bench.oracle.shapes.ShapeBatch` or link 2's meets one of another (each link has its
own margin); :func:`config_meets` answers it for one configuration over time. A planar arm with
more links replaces these two functions (issue 12); the sweeps' lattice is 2-D as well.

Both links are segments from a joint. For a convex set ``K`` not containing a point ``e``, the
directions in which a segment of length ``l`` from ``e`` meets ``K`` are the directions from
``e`` to the convex set ``K`` cap ``B(e, l)``: one interval, narrower than pi
(:func:`direction_intervals`). Its ends are directions to extreme points of that set, which lie
on the boundary of ``K``: tangent points of a vertex disc, points where a vertex disc or an offset
edge crosses the circle ``|x - e| = l``. :func:`elastic.planners.cspace_grid.hit_intervals` gives
each
vertex disc's interval (tangent or tip), the offset edges' crossings are a quadratic; the
interval is their angular hull about the direction to the shape's centroid. When ``e`` is in
``K`` every direction meets.

- Link 1 runs from the base in direction ``q1``: its intervals are computed once per tick for
  every shape (:func:`link1_intervals`), and a row is hit when ``q1`` lies in one.
- Link 2 runs from the elbow ``e = l1 u(q1)`` in direction ``theta = q1 + q2``: its intervals,
  per row and nearby shape, become intervals in ``q2 = theta - q1`` repeated every ``2 pi``,
  whose cells are enumerated (:func:`rasterise`).

A grid point counts as meeting when its centre lies in an interval; soundness margins are the
caller's (the shapes' growth).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError
from elastic.geometry.angles import TWO_PI, wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.primitives import point_segment, segment_polygon
from elastic.planners.cspace_grid import hit_intervals
from sim.bench.oracle.shapes import ShapeBatch

ORACLE_LINKS = 2
"""The oracle's grid is for arms of this many links (its closed form knows two)."""
FULL = 4.0  # half-width (rad) marking "every direction meets"; anything > pi would do


def meets(
    arm: PlanarArm,
    shapes: tuple[ShapeBatch, ShapeBatch],
    positions: NDArray,
    origin: NDArray,
    h: float,
    boxes: Sequence[tuple[int, int, int, int]],
    link1: tuple[NDArray, NDArray] | None = None,
) -> list[NDArray]:
    """Per box ``(r0, r1, c0, c1)`` a ``(r1 - r0, c1 - c0)`` bool grid: at the configuration
    ``origin + h (i, j)`` of cell ``(i, j)`` link 1 meets a shape of ``shapes[0]`` or link 2
    meets one of ``shapes[1]``.

    Args:
        arm: the 2-link arm (its lengths; the links' radius is in the shapes' margins).
        shapes: link 1's and link 2's shapes (obstacle frames).
        positions: ``(M, 2)`` the obstacles' positions now (``shapes[.].obstacle`` indexes them).
        origin: ``(2,)`` the configuration of cell ``(0, 0)`` (rad); h: the cell size (rad).
        boxes: the cell ranges to fill (half-open); rows shared by several boxes are computed
            once.
        link1: link 1's direction intervals ``(centre, half)`` each ``(S1,)`` for these
            positions (:func:`link1_intervals`), when the caller has them.
    """
    if arm.n != ORACLE_LINKS:
        raise InputError(f"the oracle's grid is for {ORACLE_LINKS}-link arms, got {arm.n} links")
    l1, l2 = (float(x) for x in arm.lengths)
    rows = _rows(boxes)
    q1 = origin[0] + h * rows
    outs = [np.zeros((b[1] - b[0], b[3] - b[2]), dtype=bool) for b in boxes]
    b2 = shapes[1]
    if len(b2) and len(rows):
        elbow = l1 * np.stack((np.cos(q1), np.sin(q1)), axis=-1)  # (n1, 2)
        verts = _world(b2, positions)
        reach = l2 + _bound(b2, verts)
        gap = np.linalg.norm(elbow[:, None, :] - verts.mean(axis=1)[None], axis=-1)
        pair_row, pair_shape = np.nonzero(gap <= reach)  # (row, shape) pairs that may meet
        centre, half = direction_intervals(elbow[pair_row], l2, b2, verts[pair_shape], pair_shape)
        cell_row = rows[pair_row]
        for out, b in zip(outs, boxes, strict=True):
            sel = (cell_row >= b[0]) & (cell_row < b[1])
            out |= rasterise(
                cell_row[sel] - b[0], q1[pair_row[sel]], centre[sel], half[sel],
                origin[1] + h * b[2], h, b[1] - b[0], b[3] - b[2],
            )  # fmt: skip
    b1 = shapes[0]
    if len(b1) and len(rows):
        centre, half = link1 if link1 is not None else link1_intervals(arm, b1, positions[None])
        centre, half = centre.reshape(-1), half.reshape(-1)
        hit = np.any(np.abs(wrap_angle(q1[:, None] - centre)) <= half, axis=1)  # half > pi: all
        for out, b in zip(outs, boxes, strict=True):
            out[hit[np.searchsorted(rows, np.arange(b[0], b[1]))]] = True
    return outs


def link1_intervals(
    arm: PlanarArm, batch: ShapeBatch, positions: NDArray
) -> tuple[NDArray, NDArray]:
    """Link 1's direction intervals ``(centre, half)``, each ``(T, S)``, for ``T`` obstacle
    layouts ``positions (T, M, 2)`` at once: its hit directions are those of q1 itself."""
    t, s = len(positions), len(batch)
    if s == 0:
        return np.zeros((t, 0)), np.zeros((t, 0))
    verts = positions[:, batch.obstacle][:, :, None, :] + batch.vertices  # (T, S, V, 2)
    shape = np.tile(np.arange(s), t)
    centre, half = direction_intervals(
        np.zeros((t * s, 2)), float(arm.lengths[0]), batch, verts.reshape(t * s, -1, 2), shape
    )
    return centre.reshape(t, s), half.reshape(t, s)


def _rows(boxes: Sequence[tuple[int, int, int, int]]) -> NDArray:
    """The sorted row indices of the boxes, each once."""
    spans = sorted((b[0], b[1]) for b in boxes)
    merged: list[list[int]] = []
    for lo, hi in spans:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return np.concatenate([np.arange(lo, hi) for lo, hi in merged] or [np.zeros(0, np.intp)])


def _world(batch: ShapeBatch, positions: NDArray) -> NDArray:
    """``(S, V, 2)`` the shapes' vertices in the world."""
    return positions[batch.obstacle][:, None, :] + batch.vertices


def _bound(batch: ShapeBatch, verts: NDArray) -> NDArray:
    """``(S,)`` radius about the vertex centroid of a disc containing each shape."""
    centroid = verts.mean(axis=1, keepdims=True)
    return np.linalg.norm(verts - centroid, axis=-1).max(axis=1) + batch.rounding


def direction_intervals(
    origins: NDArray, length: float, batch: ShapeBatch, w: NDArray, shape: NDArray
) -> tuple[NDArray, NDArray]:
    """The absolute directions in which a segment of ``length`` from ``origins[p]`` meets shape
    ``shape[p]`` (the module docstring's construction), for ``P`` (origin, shape) pairs.

    Args:
        origins: ``(P, 2)`` segment origins.
        length: the segment's length.
        batch: the shapes.
        w: ``(P, V, 2)`` each pair's shape's world vertices.
        shape: ``(P,)`` each pair's index into the batch.

    Returns:
        ``(centre, half)`` each ``(P,)``: a segment at angle ``theta`` meets iff
        ``|wrap_angle(theta - centre)| <= half``; ``half < 0`` never, ``half > pi`` always.
    """
    centre, half = np.zeros(len(shape)), np.full(len(shape), -1.0)
    poly = batch.polygon[shape]
    disc = ~poly
    if disc.any():
        s = shape[disc]
        a, hv = hit_intervals(origins[disc], w[disc, :1], batch.rounding[s, None], length)
        centre[disc], half[disc] = a[:, 0], hv[:, 0]
    if poly.any():
        centre[poly], half[poly] = _polygon_intervals(
            origins[poly], length, batch, w[poly], shape[poly]
        )
    return centre, half


def _polygon_intervals(
    origins: NDArray, length: float, batch: ShapeBatch, w: NDArray, shape: NDArray
) -> tuple[NDArray, NDArray]:
    """:func:`direction_intervals` for polygon shapes: the angular hull of the vertex discs'
    intervals and the offset edges' crossings, about the direction to the centroid."""
    alpha, half_v = hit_intervals(origins, w, batch.rounding[shape][:, None], length)  # (P, V)
    full = np.any(half_v > math.pi, axis=1) | _inside(origins, w, batch, shape)
    hit_v = half_v >= 0.0
    cand = [alpha - half_v, alpha + half_v]
    ok = [hit_v, hit_v]
    for direction, valid in _edge_crossings(origins, length, w, batch, shape):
        cand.append(direction)
        ok.append(valid)
    c = np.stack(cand, axis=-1)  # (P, V, C)
    valid = np.stack(ok, axis=-1)
    to_c = w.mean(axis=1) - origins  # the centroid is in conv(W): a convex combination
    beta = np.arctan2(to_c[:, 1], to_c[:, 0])
    rel = wrap_angle(c - beta[:, None, None])
    lo = np.min(np.where(valid, rel, np.inf), axis=(1, 2))
    hi = np.max(np.where(valid, rel, -np.inf), axis=(1, 2))
    any_hit = np.any(valid, axis=(1, 2))
    lo, hi = np.where(any_hit, lo, 0.0), np.where(any_hit, hi, -2.0)
    centre = beta + 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)  # -1 when nothing meets
    return centre, np.where(full, FULL, half)


def _inside(origins: NDArray, w: NDArray, batch: ShapeBatch, shape: NDArray) -> NDArray:
    """``(P,)``: the origin is in the polygon shape (signed distance to ``conv(W)`` below the
    rounding). Meaningless for discs, whose vertex interval covers this case."""
    n, ok = batch.normals[shape], batch.edge_ok[shape]
    rel = origins[:, None, :] - w  # (P, V, 2)
    side = np.sum(rel * n, axis=-1)
    strictly_in = np.all(np.where(ok, side < 0.0, True), axis=1)
    edge_d = point_segment(origins[:, None, :], w, np.roll(w, -1, axis=1))[0]
    near = np.min(np.where(ok, edge_d, np.inf), axis=1) < batch.rounding[shape]
    return strictly_in | near


def _edge_crossings(
    origins: NDArray, length: float, w: NDArray, batch: ShapeBatch, shape: NDArray
) -> list[tuple[NDArray, NDArray]]:
    """Directions from each origin to the points where an offset edge ``v_i + rho n_i ->
    v_{i+1} + rho n_i`` crosses the circle ``|x - origin| = length``: two ``(direction, valid)``
    pairs, each ``(P, V)``."""
    off = batch.rounding[shape][:, None, None] * batch.normals[shape]
    a = w + off
    d = np.roll(w, -1, axis=1) + off - a  # (P, V, 2)
    f = a - origins[:, None, :]
    qa = np.sum(d * d, axis=-1)
    qb = 2.0 * np.sum(f * d, axis=-1)
    qc = np.sum(f * f, axis=-1) - length * length
    disc = qb * qb - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    usable = batch.edge_ok[shape] & (qa > 0.0) & (disc >= 0.0)
    out = []
    for sign in (-1.0, 1.0):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-qb + sign * root) / (2.0 * qa)
        valid = usable & (t >= 0.0) & (t <= 1.0)
        p = f + np.where(valid, t, 0.0)[..., None] * d
        out.append((np.arctan2(p[..., 1], p[..., 0]), valid))
    return out


def rasterise(
    rows: NDArray,
    q1: NDArray,
    centre: NDArray,
    half: NDArray,
    q2_0: float,
    h: float,
    n1: int,
    n2: int,
) -> NDArray:
    """``(n1, n2)`` bool: ``q1_p + q2_0 + j h`` lies in interval p ``[centre_p - half_p, centre_p +
    half_p]`` (mod 2 pi) of row ``rows[p]`` (``q1_p`` its joint 1 value); ``half > pi`` fills the
    row. Each interval becomes runs of columns, whose cells are enumerated."""
    out = np.zeros((n1, n2), dtype=bool)
    full = half > math.pi
    some = (half >= 0.0) & ~full
    r = rows[some]
    base = q1[some] + q2_0
    lo = centre[some] - half[some] - base  # q2 offsets from q2_0 (rad)
    hi = centre[some] + half[some] - base
    firsts: list[NDArray] = []
    counts: list[NDArray] = []
    z = np.ceil(-hi / TWO_PI)
    for _ in range(int((n2 - 1) * h // TWO_PI) + 2):
        j_lo = np.maximum(np.ceil((lo + TWO_PI * z) / h), 0).astype(np.intp)
        j_hi = np.minimum(np.floor((hi + TWO_PI * z) / h), n2 - 1).astype(np.intp)
        keep = j_lo <= j_hi
        firsts.append(r[keep] * n2 + j_lo[keep])
        counts.append(j_hi[keep] - j_lo[keep] + 1)
        z = z + 1.0
    first, count = np.concatenate(firsts), np.concatenate(counts)
    total = int(count.sum())
    if total:
        start = np.cumsum(count) - count
        flat = np.repeat(first - start, count) + np.arange(total)
        out.ravel()[flat] = True
    out[rows[full]] = True
    return out


def config_meets(
    arm: PlanarArm, shapes: tuple[ShapeBatch, ShapeBatch], positions: NDArray, q: NDArray
) -> NDArray:
    """``(T,)`` bool: at configuration ``q (2,)``, link 1 meets a shape of ``shapes[0]`` or link 2
    one of ``shapes[1]``, for each of ``T`` obstacle layouts ``positions (T, M, 2)``.

    Direct segment distances (no direction intervals): the test of the oracle's single points
    (the start and the goal), and an independent check of :func:`meets`.
    """
    a, b = arm.segments(np.asarray(q, dtype=float))  # (2, 2) each
    out = np.zeros(len(positions), dtype=bool)
    for link, batch in enumerate(shapes):
        if not len(batch):
            continue
        verts = positions[:, batch.obstacle][:, :, None, :] + batch.vertices  # (T, S, V, 2)
        d = np.empty(verts.shape[:2])
        disc, poly = ~batch.polygon, batch.polygon
        if disc.any():
            d[:, disc] = point_segment(verts[:, disc, 0], a[link], b[link])[0]
        if poly.any():
            d[:, poly] = segment_polygon(a[link], b[link], verts[:, poly]).distance
        out |= np.any(~(d >= batch.rounding), axis=1)
    return out
