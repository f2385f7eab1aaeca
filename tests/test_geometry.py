"""Tests of elastic.geometry.primitives against brute force: dense sampling and exact clipping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from elastic.geometry.primitives import (
    point_segment,
    polygon_area,
    polygon_is_convex,
    segment_circle,
    segment_polygon,
)

SETTINGS = settings(max_examples=80, derandomize=True, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)
N_SEG = 401  # segment samples
H_BND = 0.02  # polygon boundary sample spacing


# ----------------------------------------------------------------------------- brute force
def sample_segment(a: np.ndarray, b: np.ndarray, n: int = N_SEG) -> np.ndarray:
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def sample_boundary(v: np.ndarray, h: float = H_BND) -> np.ndarray:
    pts = []
    for p, q in zip(v, np.roll(v, -1, axis=0), strict=True):
        k = max(2, int(np.ceil(np.linalg.norm(q - p) / h)) + 1)
        pts.append(p + np.linspace(0.0, 1.0, k)[:, None] * (q - p))
    return np.concatenate(pts)


def clip_segment(a: np.ndarray, b: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """Cyrus-Beck: the parameter range ``[t0, t1]`` of ``a + t (b - a)`` inside CCW polygon v."""
    t0, t1 = 0.0, 1.0
    d = b - a
    for p, q in zip(v, np.roll(v, -1, axis=0), strict=True):
        e = q - p
        n = np.array([e[1], -e[0]])  # outward
        num = n @ (a - p)  # inside when n . (x - p) <= 0
        den = n @ d
        if abs(den) < 1e-15:
            if num > 0:
                return 1.0, 0.0
            continue
        t = -num / den
        if den < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
    return t0, t1


def intersection_length(a: np.ndarray, b: np.ndarray, v: np.ndarray) -> float:
    """Length of the part of segment a-b inside polygon v; negative when they are disjoint."""
    t0, t1 = clip_segment(a, b, v)
    return (t1 - t0) * float(np.linalg.norm(b - a))


def point_in_polygon_depth(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``max_e n_e . (p - v_e)`` for points ``p (K, 2)``: < 0 strictly inside."""
    e = np.roll(v, -1, axis=0) - v
    n = np.stack((e[:, 1], -e[:, 0]), axis=1) / np.linalg.norm(e, axis=1)[:, None]
    return np.max(np.einsum("kvj,vj->kv", p[:, None, :] - v[None], n), axis=1)


def brute_polygon_distance(a: np.ndarray, b: np.ndarray, v: np.ndarray) -> float:
    seg = sample_segment(a, b)
    bnd = sample_boundary(v)
    d = np.linalg.norm(seg[:, None, :] - bnd[None, :, :], axis=-1)
    return float(d.min())


def random_polygon(rng: np.random.Generator, scale: float = 3.0) -> np.ndarray:
    """CCW vertices of the convex hull of 3..9 random points (strictly convex by assumption)."""
    k = int(rng.integers(3, 10))
    pts = rng.normal(size=(k, 2)) * rng.uniform(0.3, scale, 2) + rng.uniform(-3, 3, 2)
    hull = ConvexHull(pts)
    v = pts[hull.vertices]
    assume(polygon_area(v) > 0.05 and polygon_is_convex(v))
    return v


def random_segment(rng: np.random.Generator, box: float = 7.0) -> tuple[np.ndarray, np.ndarray]:
    a = rng.uniform(-box, box, 2)
    b = a + rng.normal(size=2) * rng.uniform(0.2, 8.0)
    return a, b


def on_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def boundary_distance(p: np.ndarray, v: np.ndarray) -> float:
    return min(on_segment_distance(p, q, r) for q, r in zip(v, np.roll(v, -1, axis=0), strict=True))


# ----------------------------------------------------------------------------- circles
@SETTINGS
@given(seed=SEEDS)
def test_segment_circle_distance_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = random_segment(rng)
    c, r = rng.uniform(-6, 6, 2), np.asarray(rng.uniform(0.1, 4.0))
    res = segment_circle(a, b, c, r)
    seg = sample_segment(a, b)
    brute = float(np.min(np.linalg.norm(seg - c, axis=1)) - r)
    h = np.linalg.norm(b - a) / (N_SEG - 1)
    assert res.distance <= brute + 1e-9
    assert res.distance >= brute - h / 2 - 1e-9
    # Negative iff the segment meets the open disc (exact closest point, own code).
    exact_gap = on_segment_distance(c, a, b) - r
    if abs(exact_gap) > 1e-9:
        assert (res.distance < 0) == (exact_gap < 0)
    np.testing.assert_allclose(res.distance, exact_gap, atol=1e-9)


@SETTINGS
@given(seed=SEEDS)
def test_segment_circle_witnesses_and_normal(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = random_segment(rng)
    c, r = rng.uniform(-6, 6, 2), np.asarray(rng.uniform(0.1, 4.0))
    res = segment_circle(a, b, c, r)
    d = float(res.distance)
    np.testing.assert_allclose(res.point_segment, a + res.s * (b - a), atol=1e-9)
    assert 0.0 <= res.s <= 1.0
    np.testing.assert_allclose(np.linalg.norm(res.point_obstacle - c), r, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(res.normal), 1.0, atol=1e-12)
    if d > 0:
        np.testing.assert_allclose(
            np.linalg.norm(res.point_segment - res.point_obstacle), d, atol=1e-9
        )
    # Translating the segment along the normal by delta changes the distance by delta.
    n = res.normal
    for delta in (1e-3, 0.5):
        moved = segment_circle(a + delta * n, b + delta * n, c, r)
        np.testing.assert_allclose(moved.distance, d + delta, atol=1e-7)


def test_segment_circle_centre_on_segment_normal_is_perpendicular() -> None:
    a, b = np.array([-1.0, 0.0]), np.array([3.0, 0.0])
    res = segment_circle(a, b, np.array([1.0, 0.0]), np.asarray(0.5))
    np.testing.assert_allclose(res.distance, -0.5)
    np.testing.assert_allclose(abs(res.normal @ (b - a)), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(res.normal), 1.0)


def test_segment_circle_broadcasts() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(4, 1, 2)), rng.normal(size=(4, 1, 2))
    c, r = rng.normal(size=(3, 2)), rng.uniform(0.1, 1, 3)
    res = segment_circle(a, b, c, r)
    assert res.distance.shape == (4, 3) and res.normal.shape == (4, 3, 2)
    for i in range(4):
        for j in range(3):
            one = segment_circle(a[i, 0], b[i, 0], c[j], r[j])
            np.testing.assert_allclose(res.distance[i, j], one.distance)
            np.testing.assert_allclose(res.point_obstacle[i, j], one.point_obstacle)


# ----------------------------------------------------------------------------- polygons
@SETTINGS
@given(seed=SEEDS)
def test_segment_polygon_sign_negative_iff_intersecting(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    a, b = random_segment(rng, box=5.0)
    inside = intersection_length(a, b, v)
    assume(abs(inside) > 1e-6)
    res = segment_polygon(a, b, v)
    assert (res.distance < 0) == (inside > 0)


def test_segment_crossing_polygon_with_both_ends_outside_is_negative() -> None:
    square = np.array([[9.0, -9.0], [12.0, -9.0], [12.0, -6.0], [9.0, -6.0]])
    a, b = np.array([8.93436049, -4.49190412]), np.array([12.01820471, -10.77600349])
    res = segment_polygon(a, b, square)
    assert res.distance < 0
    thin = np.array([[0.0, -0.1], [1.0, -0.1], [1.0, 0.1], [0.0, 0.1]])
    res = segment_polygon(np.array([0.5, -3.0]), np.array([0.5, 3.0]), thin)
    np.testing.assert_allclose(res.distance, -0.5)  # push sideways by half the width


@SETTINGS
@given(seed=SEEDS)
def test_segment_polygon_distance_matches_brute_force_when_apart(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    a, b = random_segment(rng)
    assume(intersection_length(a, b, v) < -1e-6)
    res = segment_polygon(a, b, v)
    brute = brute_polygon_distance(a, b, v)
    h_seg = np.linalg.norm(b - a) / (N_SEG - 1)
    assert res.distance > 0
    assert res.distance <= brute + 1e-9
    assert res.distance >= brute - (h_seg + H_BND) / 2 - 1e-9


@SETTINGS
@given(seed=SEEDS)
def test_segment_polygon_witnesses_when_apart(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    a, b = random_segment(rng)
    assume(intersection_length(a, b, v) < -1e-6)
    res = segment_polygon(a, b, v)
    assert 0.0 <= res.s <= 1.0
    np.testing.assert_allclose(res.point_segment, a + res.s * (b - a), atol=1e-9)
    assert boundary_distance(res.point_obstacle, v) < 1e-9
    np.testing.assert_allclose(
        np.linalg.norm(res.point_segment - res.point_obstacle), res.distance, atol=1e-9
    )
    np.testing.assert_allclose(np.linalg.norm(res.normal), 1.0, atol=1e-12)


@SETTINGS
@given(seed=SEEDS)
def test_segment_polygon_normal_is_distance_gradient_when_apart(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    a, b = random_segment(rng)
    res = segment_polygon(a, b, v)
    assume(res.distance > 1e-2)
    h = 1e-6

    def moved(u: np.ndarray) -> float:
        return float(segment_polygon(a + u, b + u, v).distance)

    n = res.normal
    perp = np.array([-n[1], n[0]])
    along = (moved(h * n) - moved(-h * n)) / (2 * h)
    across = (moved(h * perp) - moved(-h * perp)) / (2 * h)
    np.testing.assert_allclose(along, 1.0, atol=1e-4)
    np.testing.assert_allclose(across, 0.0, atol=1e-4)


@SETTINGS
@given(seed=SEEDS)
def test_segment_polygon_penetration_depth_is_minimum_translation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    a = rng.uniform(-3, 3, 2)
    b = a + rng.normal(size=2) * rng.uniform(0.2, 6.0)
    assume(intersection_length(a, b, v) > 1e-3)
    res = segment_polygon(a, b, v)
    depth = -float(res.distance)
    assert depth > 0
    eps = 1e-3 * depth
    n = res.normal
    np.testing.assert_allclose(np.linalg.norm(n), 1.0, atol=1e-12)
    out = (depth + eps) * n
    assert intersection_length(a + out, b + out, v) < 0
    # No translation shorter than the depth separates them, whatever its direction.
    for ang in np.linspace(0.0, 2 * np.pi, 24, endpoint=False):
        u = (depth - eps) * np.array([np.cos(ang), np.sin(ang)])
        assert intersection_length(a + u, b + u, v) > 0
    assert intersection_length(a + (depth - eps) * n, b + (depth - eps) * n, v) > 0


def test_segment_polygon_padded_vertices_and_broadcast() -> None:
    rng = np.random.default_rng(1)
    tri = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]])
    padded = np.vstack((tri, tri[:1], tri[:1]))
    sq = np.array([[3.0, 3.0], [4.0, 3.0], [4.0, 4.0], [3.0, 4.0], [3.0, 3.0]])
    verts = np.stack((padded, sq))  # (2, 5, 2)
    a = rng.uniform(-2, 5, (6, 1, 2))
    b = rng.uniform(-2, 5, (6, 1, 2))
    res = segment_polygon(a, b, verts)
    assert res.distance.shape == (6, 2) and res.point_obstacle.shape == (6, 2, 2)
    for i in range(6):
        one = segment_polygon(a[i, 0], b[i, 0], tri)
        np.testing.assert_allclose(res.distance[i, 0], one.distance, atol=1e-12)
        np.testing.assert_allclose(res.normal[i, 0], one.normal, atol=1e-12)
        two = segment_polygon(a[i, 0], b[i, 0], sq[:4])
        np.testing.assert_allclose(res.distance[i, 1], two.distance, atol=1e-12)


def test_segment_inside_polygon_depth() -> None:
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    res = segment_polygon(np.array([1.0, 1.5]), np.array([1.0, 2.5]), square)
    np.testing.assert_allclose(res.distance, -1.0)  # push left by 1
    np.testing.assert_allclose(res.normal, [-1.0, 0.0], atol=1e-12)


# ----------------------------------------------------------------------------- point_segment
def test_point_segment_matches_brute_force() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        a, b = random_segment(rng)
        p = rng.uniform(-8, 8, 2)
        d, t, closest = point_segment(p, a, b)
        seg = sample_segment(a, b, 4001)
        brute = np.min(np.linalg.norm(seg - p, axis=1))
        assert d <= brute + 1e-12
        assert d >= brute - np.linalg.norm(b - a) / 8000 - 1e-12
        np.testing.assert_allclose(closest, a + t * (b - a), atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(p - closest), d, atol=1e-12)


# ----------------------------------------------------------------------------- convexity
@pytest.mark.parametrize(
    "vertices",
    [
        [[0, 0], [4, 0], [4, 4], [2, 1], [0, 4]],  # dart: one reflex vertex
        [[0, 0], [2, 2], [2, 0], [0, 2]],  # bow-tie
        [[0, 0], [1, 0], [2, 0], [1, 1]],  # collinear vertices: not strictly convex
        [[0, 0], [1, 0], [2, 0]],  # degenerate
        [[np.cos(t), np.sin(t)] for t in np.arange(5) * 4 * np.pi / 5],  # pentagram
    ],
)
def test_polygon_is_convex_rejects(vertices: list[list[float]]) -> None:
    assert not polygon_is_convex(np.asarray(vertices, dtype=float))


def test_polygon_is_convex_accepts_both_orientations() -> None:
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_is_convex(sq) and polygon_is_convex(sq[::-1])
    assert polygon_area(sq) == pytest.approx(1.0) and polygon_area(sq[::-1]) == pytest.approx(-1)


@SETTINGS
@given(seed=SEEDS)
def test_polygon_is_convex_true_only_for_cyclic_orders_of_hull(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = random_polygon(rng)
    k = len(v)
    assert polygon_is_convex(np.roll(v, int(rng.integers(k)), axis=0))
    assert polygon_is_convex(v[::-1])
    perm = rng.permutation(k)
    cyclic = {tuple(np.roll(np.arange(k), i)) for i in range(k)}
    cyclic |= {tuple(np.roll(np.arange(k)[::-1], i)) for i in range(k)}
    assert polygon_is_convex(v[perm]) == (tuple(perm) in cyclic)


def test_brute_force_helpers_agree() -> None:
    """The clipping test and the half-plane depth agree on sampled points (self-check)."""
    v = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 2.0]])
    p = np.array([[1.0, 0.5], [3.0, 3.0]])
    depth = point_in_polygon_depth(p, v)
    assert depth[0] < 0 < depth[1]
    assert intersection_length(p[0], p[0] + [0.01, 0.0], v) > 0
    assert intersection_length(p[1], p[1] + [0.01, 0.0], v) < 0
