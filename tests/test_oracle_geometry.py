"""The oracle's geometry (sim.bench.oracle.shapes, .occupancy) against brute-force sampling.

``tests/oracle.py`` (an independent dense collision check, unrelated to the ``oracle`` strategy)
gives the sampled signed distance of the links' centrelines; a link meets ``K_R`` exactly when
that distance is below ``R``.
"""

from __future__ import annotations

import numpy as np
import pytest

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from sim.bench.oracle.occupancy import config_meets, meets
from sim.bench.oracle.shapes import batch, erode, grow
from sim.scenarios import random_polygon
from tests.oracle import clearance_dense

ARM0 = PlanarArm((10.0, 7.0), link_radius=0.0)  # centrelines: margins carry the links' radius


def _point_polygon(p: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Signed distance of points ``(N, 2)`` to a CCW convex polygon, by its edges."""
    v0, v1 = verts, np.roll(verts, -1, axis=0)
    e = v1 - v0
    n = np.stack((e[:, 1], -e[:, 0]), axis=-1) / np.linalg.norm(e, axis=-1)[:, None]
    side = np.einsum("pvk,vk->pv", p[:, None, :] - v0, n)
    t = np.clip(np.einsum("pvk,vk->pv", p[:, None, :] - v0, e) / np.sum(e * e, -1), 0, 1)
    d = np.linalg.norm(p[:, None, :] - (v0 + t[..., None] * e), axis=-1).min(axis=1)
    inside = np.all(side < 0, axis=1)
    return np.where(inside, side.max(axis=1), d)


@pytest.mark.parametrize("seed", range(4))
def test_erosion_is_the_points_deeper_than_the_depth(seed: int) -> None:
    rng = np.random.default_rng(seed)
    verts = random_polygon(rng, rng.uniform(0.6, 1.6))
    depth = rng.uniform(0.02, 0.4)
    eroded = erode(verts, depth)
    p = rng.uniform(-1.7, 1.7, (4000, 2))
    deep = _point_polygon(p, verts) < -depth
    if len(eroded) < 3:
        assert not np.any(_point_polygon(p, verts) < -depth - 1e-9)
        return
    in_eroded = _point_polygon(p, eroded) < 0
    sure = np.abs(_point_polygon(p, verts) + depth) > 1e-9
    assert np.array_equal(in_eroded[sure], deep[sure])


def test_grow_discs_and_polygons() -> None:
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    assert grow(0.5, None, -0.6) is None  # a disc shrunk to nothing
    disc = grow(0.5, None, 0.2)
    assert disc is not None and disc.rounding == pytest.approx(0.7)
    rounded = grow(1.0, square, 0.3)
    assert rounded is not None and rounded.rounding == 0.3 and len(rounded.vertices) == 4
    eroded = grow(1.0, square, -0.25)
    assert eroded is not None and eroded.rounding == 0.0
    assert np.allclose(np.abs(eroded.vertices), 0.75)
    assert grow(1.0, square, -1.0) is None


def _world(rng: np.random.Generator, m: int = 6) -> tuple[np.ndarray, list, np.ndarray]:
    radii = rng.uniform(0.6, 1.6, m)
    local = [random_polygon(rng, r) if rng.random() < 0.5 else None for r in radii]
    return radii, local, rng.uniform(-15.0, 15.0, (m, 2))


def _scene(radii: np.ndarray, local: list, pos: np.ndarray) -> Scene:
    return Scene(
        [
            Circle(p, r) if v is None else Polygon(p + v)
            for r, v, p in zip(radii, local, pos, strict=True)
        ]
    )


@pytest.mark.parametrize("margin", [0.3, 0.05, -0.05, -0.3])
def test_grid_agrees_with_sampled_distances(margin: float) -> None:
    rng = np.random.default_rng(7)
    radii, local, pos = _world(rng)
    shapes = (batch(radii, local, margin), batch(radii, local, margin))
    origin, h = rng.uniform(-3, 3, 2), 0.021
    box = (-40, 40, -150, 150)
    grid = meets(ARM0, shapes, pos, origin, h, [box])[0]
    i, j = rng.integers(0, 80, 500), rng.integers(0, 300, 500)
    q = origin + h * np.stack((i + box[0], j + box[2]), axis=-1)
    step = 0.01
    dense = clearance_dense(ARM0, _scene(radii, local, pos), q, point_step=step)
    sure = np.abs(dense - margin) > step  # the sampled distance errs by at most step / 2
    assert sure.mean() > 0.9 and grid.any() and not grid.all()
    assert np.array_equal(grid[i, j][sure], (dense < margin)[sure])


@pytest.mark.parametrize("seed", range(3))
def test_grid_agrees_with_direct_segment_tests(seed: int) -> None:
    rng = np.random.default_rng(seed)
    radii, local, pos = _world(rng, 8)
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)
    shapes = (batch(radii, local, 0.08), batch(radii, local, -0.04))  # a margin per link
    origin, h = rng.uniform(-3, 3, 2), 0.013
    a = origin[0] - 20 * h  # obstacle 0, a polygon, contains the elbow of rows near -20
    local[0], pos[0] = random_polygon(rng, 1.2), 10.0 * np.array([np.cos(a), np.sin(a)])
    boxes = [(-60, 10, -300, 420), (-20, 70, 100, 160)]  # overlapping rows computed once
    grids = meets(arm, shapes, pos, origin, h, boxes)
    for grid, (r0, _, c0, _) in zip(grids, boxes, strict=True):
        cells = zip(
            rng.integers(0, grid.shape[0], 300), rng.integers(0, grid.shape[1], 300), strict=True
        )
        for i, j in cells:
            q = origin + h * np.array([r0 + i, c0 + j])
            assert grid[i, j] == config_meets(arm, shapes, pos[None], q)[0]


def test_config_meets_over_time() -> None:
    """One configuration against a disc sliding past it: meets only while it is near."""
    q = np.array([0.0, 0.0])  # both links along +x, from 0 to 17
    xs = np.linspace(-5.0, 25.0, 61)
    positions = np.stack((xs, np.full_like(xs, 1.0)), axis=-1)[:, None, :]
    shapes = (batch(np.array([0.5]), [None], 0.6), batch(np.array([0.5]), [None], 0.6))
    hit = config_meets(ARM0, shapes, positions, q)
    # distance from (x, 1) to the segment [0, 17] x {0} is below 1.1 exactly for x in (-0.46,
    # 17.46)
    expected = (xs > -np.sqrt(1.1**2 - 1)) & (xs < 17 + np.sqrt(1.1**2 - 1))
    assert np.array_equal(hit, expected)


@pytest.mark.parametrize("margin", [0.05, -0.05])
def test_link2_from_inside_a_polygon_meets_every_direction(margin: float) -> None:
    """The elbow inside a polygon: link 2 meets it whatever q2 (link 1 sees nothing here)."""
    rng = np.random.default_rng(3)
    local = [random_polygon(rng, 1.4)]
    pos = np.array([[10.0, 0.0]])  # the elbow of q1 = 0
    shapes = (batch(np.ones(1), local, -5.0), batch(np.ones(1), local, margin))
    assert len(shapes[0]) == 0
    grid = meets(ARM0, shapes, pos, np.zeros(2), 0.01, [(-2, 3, -320, 320)])[0]
    assert grid[2].all()  # q1 = 0, every q2
    for j in range(0, 640, 37):
        q = np.array([0.0, 0.01 * (j - 320)])
        assert config_meets(ARM0, shapes, pos[None], q)[0]


@pytest.mark.parametrize("lengths", [(10.0, 7.0), (3.0, 2.0, 1.0)])
def test_bubbles_bound_every_link_points_motion(lengths: tuple[float, ...]) -> None:
    """No point of link k moves more than bubbles()[k] when every joint moves by at most dq,
    and some point comes close (the bound is the far end's, along a straight joint motion)."""
    from itertools import product

    from elastic.geometry.arm import PlanarArm as Arm
    from sim.bench.oracle import bubbles

    arm, dq = Arm(lengths), 0.01
    bound = bubbles(arm, dq)
    rng = np.random.default_rng(0)
    worst = np.zeros(arm.n)
    for q in rng.uniform(-np.pi, np.pi, (50, arm.n)):
        for signs in product((-1.0, 1.0), repeat=arm.n):
            path = q + np.linspace(0.0, 1.0, 11)[:, None] * dq * np.array(signs)
            a, b = arm.segments(path)  # (11, n, 2)
            for s in np.linspace(0.0, 1.0, 5):
                p = a + s * (b - a)
                worst = np.maximum(worst, np.linalg.norm(p - p[0], axis=-1).max(axis=0))
    assert np.all(worst <= bound + 1e-12)
    assert np.all(worst >= 0.7 * bound)
