"""The one capsule-disc and capsule-polygon distance: the compiled kernels
(elastic.geometry.distance_kernels, inlined into a jitted loop as their callers use them) against
the numpy reference (elastic.geometry.primitives), on random and degenerate inputs, with known
answers and NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic import jit
from elastic.geometry.primitives import (
    inv_length2,
    point_segment_xy,
    polygon_axes,
    polygon_witness_xy,
    segment_polygon,
    segment_polygon_xy,
)

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba (the fast extra) is absent")

if jit.available():
    import numba

    from elastic.geometry import distance_kernels as dk

    @numba.njit
    def _point_batch(px, py, ax, ay, ex, ey, out):
        for i in range(px.shape[0]):
            inv = dk.inv_length2(ex[i], ey[i])
            d, s, gx, gy = dk.point_segment(px[i], py[i], ax[i], ay[i], ex[i], ey[i], inv)
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = d, s, gx, gy

    @numba.njit
    def _polygon_batch(ax, ay, ex, ey, sx, sy, sat, out):
        for i in range(ax.shape[0]):
            inv = dk.inv_length2(ex[i], ey[i])
            root = math.sqrt(inv)
            out[i] = dk.segment_polygon_sat(i, ax[i], ay[i], ex[i], ey[i], inv, root, sx[i], sy[i],
                                            sat)  # fmt: skip

    @numba.njit
    def _witness_batch(ax, ay, ex, ey, sx, sy, sat, out):
        for i in range(ax.shape[0]):
            inv = dk.inv_length2(ex[i], ey[i])
            px, py, nx, ny = dk.polygon_witness(i, ax[i], ay[i], ex[i], ey[i], inv, sx[i], sy[i],
                                                sat)  # fmt: skip
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = px, py, nx, ny


def _kernel_point(px, py, ax, ay, ex, ey):
    args = [np.ascontiguousarray(np.broadcast_to(np.asarray(x, float), np.shape(px))) for x in
            (px, py, ax, ay, ex, ey)]  # fmt: skip
    out = np.empty((len(args[0]), 4))
    _point_batch(*args, out)
    return out.T


def _random_polygons(rng: np.random.Generator, k: int, v: int = 6) -> np.ndarray:
    """``(k, v, 2)`` convex CCW polygons, some padded by repeating vertex 0."""
    out = np.empty((k, v, 2))
    for i in range(k):
        m = int(rng.integers(3, v + 1))
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, m))
        if np.min(np.diff(np.append(angles, angles[0] + 2 * np.pi))) < 0.05:
            angles = np.linspace(0.0, 2 * np.pi, m, endpoint=False) + rng.uniform(0, 1)
        r = rng.uniform(0.5, 3.0)
        pts = rng.uniform(-5, 5, 2) + r * np.stack((np.cos(angles), np.sin(angles)), -1)
        out[i, :m] = pts
        out[i, m:] = pts[0]
    return out


def _segments(rng: np.random.Generator, k: int) -> np.ndarray:
    """``(k, 4)`` segments ``(ax, ay, ex, ey)``: random, a tenth of zero length, a tenth tiny."""
    seg = np.concatenate((rng.uniform(-8, 8, (k, 2)), rng.uniform(-6, 6, (k, 2))), axis=1)
    seg[: k // 10, 2:] = 0.0
    seg[k // 10 : k // 5, 2:] *= 1e-14
    return seg


def _kernel_polygon(seg, verts, shift, witness=False):
    sat = tuple(dk.prepare_sat(np.ascontiguousarray(verts)))
    cols = [np.ascontiguousarray(x) for x in (*seg.T, *shift.T)]
    if witness:
        out = np.empty((len(seg), 4))
        _witness_batch(*cols, sat, out)
        return out.T
    out = np.empty(len(seg))
    _polygon_batch(*cols, sat, out)
    return out


def _reference_polygon(seg, verts, shift):
    axes = polygon_axes(verts).translated(shift[:, 0], shift[:, 1])
    return segment_polygon_xy(*seg.T, axes, inv_length2(seg[:, 2], seg[:, 3]))


@pytest.mark.parametrize("seed", range(4))
def test_point_segment_kernel_is_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = 2000
    p, a, e = rng.uniform(-5, 5, (k, 2)), rng.uniform(-5, 5, (k, 2)), rng.uniform(-3, 3, (k, 2))
    e[:200] = 0.0  # zero length: the distance to a
    t = rng.uniform(0, 1, 200)
    p[200:400] = a[200:400] + t[:, None] * e[200:400]  # the point on the segment
    fast = _kernel_point(*p.T, *a.T, *e.T)
    ref = np.array(point_segment_xy(*p.T, *a.T, *e.T))
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref[0, :200], np.hypot(*(p[:200] - a[:200]).T), atol=1e-12)
    assert np.all(ref[1, :200] == 0.0)
    assert np.all(ref[0, 200:400] < 1e-12) and np.all(fast[0, 200:400] < 1e-12)
    np.testing.assert_allclose(ref[1, 200:400], t, atol=1e-9)
    dense = a[:, None] + np.linspace(0, 1, 2001)[:, None] * e[:, None]  # the brute force
    brute = np.min(np.hypot(*np.moveaxis(dense - p[:, None], -1, 0)), axis=1)
    assert np.all(ref[0] <= brute + 1e-12) and np.all(brute - ref[0] <= 5e-3 * np.abs(e).max())


@pytest.mark.parametrize("seed", range(4))
def test_segment_polygon_kernel_is_the_reference(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    k = 1500
    verts = _random_polygons(rng, k)
    seg = _segments(rng, k)
    shift = rng.uniform(-1, 1, (k, 2)) * (rng.random((k, 1)) < 0.5)
    centre = verts.mean(axis=1) + shift  # inside the moved polygon
    seg[k // 5 : k // 3, :2] = centre[k // 5 : k // 3]  # from inside (zero length: a point in it)
    seg[k // 5 : k // 4, 2:] = 0.0
    fast = _kernel_polygon(seg, verts, shift)
    ref = _reference_polygon(seg, verts, shift)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    # ... and the reference is the signed distance of segment_polygon (its witnesses' source)
    moved = verts + shift[:, None, :]
    full = segment_polygon(seg[:, :2], seg[:, :2] + seg[:, 2:], moved)
    np.testing.assert_allclose(full.distance, ref, rtol=0, atol=1e-12)
    assert np.any(ref < 0) and np.any(ref > 0)
    assert np.all(ref[k // 5 : k // 4] < 0)  # a point inside is at minus its depth
    apart = ref > 1e-9
    wf = _kernel_polygon(seg[apart], verts[apart], shift[apart], witness=True)
    axes = polygon_axes(verts[apart]).translated(shift[apart, 0], shift[apart, 1])
    _, px, py, ox, oy = polygon_witness_xy(*seg[apart].T, axes)
    np.testing.assert_allclose(wf[:2], (px, py), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(px - ox, py - oy), ref[apart], rtol=0, atol=1e-12)
    gx, gy = px - ox, py - oy
    np.testing.assert_allclose(wf[2:], (gx, gy) / np.hypot(gx, gy), rtol=0, atol=1e-12)


def test_segment_polygon_known_answers() -> None:
    box = np.array([[4.0, -2.0], [6.0, -2.0], [6.0, 2.0], [4.0, 2.0]])  # CCW
    cases = [  # (ax, ay, ex, ey), signed distance
        ((0.0, 0.0, 10.0, 0.0), -2.0),  # crossing, no vertex or end point near: -least overlap
        ((0.0, 3.0, 10.0, 0.0), 1.0),  # parallel above
        ((0.0, 0.0, 3.0, 0.0), 1.0),  # short of the box
        ((5.0, 0.5, 0.0, 0.0), -1.0),  # a point inside, 1 from the nearest edge
        ((8.0, 0.0, 0.0, 0.0), 2.0),  # a point outside
        ((7.0, 3.0, 0.0, 0.0), math.sqrt(2.0)),  # a point off a corner
        ((5.0, -5.0, 0.0, 10.0), -1.0),  # vertical through the middle
    ]
    seg = np.array([c[0] for c in cases])
    verts = np.broadcast_to(box, (len(cases), 4, 2)).copy()
    expected = np.array([c[1] for c in cases])
    shift = np.zeros((len(cases), 2))
    np.testing.assert_allclose(_reference_polygon(seg, verts, shift), expected, atol=1e-12)
    np.testing.assert_allclose(_kernel_polygon(seg, verts, shift), expected, atol=1e-12)
    moved = _kernel_polygon(seg - [0.5, 0.25, 0, 0], verts, np.tile([-0.5, -0.25], (7, 1)))
    np.testing.assert_allclose(moved, expected, atol=1e-12)  # the translation, both moved


def test_prepare_sat_is_polygon_axes() -> None:
    verts = _random_polygons(np.random.default_rng(7), 200)
    fast = dk.prepare_sat(np.ascontiguousarray(verts))
    for f, r in zip(fast, polygon_axes(verts), strict=True):
        np.testing.assert_allclose(f, r, rtol=0, atol=1e-12)


@pytest.mark.parametrize("where", range(6))
def test_nan_point_or_segment_gives_nan(where: int) -> None:
    x = [np.array([1.0, 3.0, -2.0]) for _ in range(6)]  # px, py, ax, ay, ex, ey
    x[4] = np.array([2.0, 0.0, 1.0])
    x[where] = np.full(3, np.nan)
    fast = _kernel_point(*x)
    ref = np.array(point_segment_xy(*x))
    assert np.all(np.isnan(fast[[0, 2, 3]])) and np.all(np.isnan(ref[[0, 2, 3]]))


@pytest.mark.parametrize("where", range(6))
def test_nan_segment_or_translation_gives_nan_for_polygons(where: int) -> None:
    rng = np.random.default_rng(where)
    verts = _random_polygons(rng, 40)
    seg = _segments(rng, 40)
    shift = rng.uniform(-1, 1, (40, 2))
    cols = np.concatenate((seg, shift), axis=1)
    cols[:, where] = np.nan
    assert np.all(np.isnan(_kernel_polygon(cols[:, :4], verts, cols[:, 4:])))
    assert np.all(np.isnan(_reference_polygon(cols[:, :4], verts, cols[:, 4:])))
    # one NaN vertex: the reference gives NaN too (the kernels take finite polygons only)
    bad = verts.copy()
    bad[:, 1, where % 2] = np.nan
    assert np.all(np.isnan(segment_polygon_xy(*seg.T, polygon_axes(bad))))
