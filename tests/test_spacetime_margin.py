"""The prediction margin δ(τ) and the inflated prediction (elastic.spacetime.margin)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic import Circle, InputError, PlanarArm, Polygon, Scene
from elastic.spacetime import Margin, column_margins, inflated_scene
from elastic.spacetime.margin import offset_polygon
from tests.nan_scene import NaNClearanceSceneDouble

ARM = PlanarArm((10.0, 7.0), link_radius=0.2)
TRI = np.array([(0.0, 0.0), (3.0, 0.0), (1.0, 2.0)])


@pytest.mark.parametrize(
    ("speed", "tau", "path", "expected"),
    [
        (1.0, 0.5, False, 0.05 + min(2 * 1.0 * 0.5, 1.0 * 0.25 / 2)),  # acceleration bound
        (0.1, 3.0, False, 0.05 + 2 * 0.1 * 3.0),  # bounce bound
        (3.0, 2.0, True, 0.05),  # a known path: epsilon only
        (3.0, 0.0, False, 0.05),
        (3.0, -1.0, False, 0.05),
    ],
)
def test_delta_is_epsilon_plus_the_smaller_bound(speed, tau, path, expected) -> None:
    assert Margin().delta(speed, tau, path) == pytest.approx(expected, abs=1e-15)


def test_infinite_accel_leaves_the_bounce_bound_and_zero_accel_epsilon() -> None:
    assert Margin(accel=math.inf).delta(2.0, 0.5) == pytest.approx(0.05 + 2 * 2.0 * 0.5)
    assert Margin(accel=math.inf).delta(2.0, 0.0) == 0.05
    assert Margin(accel=0.0).delta(2.0, 0.5) == 0.05


@pytest.mark.parametrize(
    "kwargs", [{"epsilon": -0.1}, {"accel": math.nan}, {"epsilon": math.inf}, {"factor_v": "x"}]
)
def test_invalid_margins_raise(kwargs) -> None:
    with pytest.raises(InputError):
        Margin(**kwargs)


def _point_in_convex(p: np.ndarray, verts: np.ndarray) -> bool:
    e = np.roll(verts, -1, axis=0) - verts
    w = p - verts
    return bool(np.all(e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0] >= -1e-9))


def test_offset_polygon_contains_the_minkowski_sum() -> None:
    rng = np.random.default_rng(3)
    poly = Polygon(TRI)
    grown = offset_polygon(poly.vertices, 0.4)
    for v in poly.vertices:  # points at distance 0.4 from every vertex (the sum's rounded corners)
        for a in rng.uniform(-np.pi, np.pi, 20):
            assert _point_in_convex(v + 0.4 * np.array([np.cos(a), np.sin(a)]), grown)


def test_inflated_scene_matches_the_threshold_for_discs_and_is_conservative_for_polygons() -> None:
    rng = np.random.default_rng(4)
    scene = Scene(
        [
            Circle((8.0, 6.0), 1.0, (0.5, -0.2)),
            Circle((-6.0, 9.0), 1.5, path=([1.0, 2.0], [(-6.0, 9.0), (-4.0, 8.0)])),
            Polygon(TRI + np.array((6.0, -9.0)), (-0.3, 0.4)),
        ]
    )
    margin, tau = Margin(), 0.8
    q = rng.uniform(-np.pi, np.pi, (200, 2))
    cols = column_margins(ARM, scene, q, tau, margin)
    shapes = inflated_scene(scene, tau, margin).clearance_per_obstacle(ARM, q)
    np.testing.assert_allclose(shapes[:, :2], cols[:, :2], atol=1e-12)  # discs: exact
    assert np.all(shapes[:, 2] <= cols[:, 2] + 1e-12)  # the polygon's corners are widened
    assert np.all(np.isinf(cols[:, 3]))  # no self-collision: the own column is +inf


def test_own_column_is_minus_inf_outside_the_limits_and_nan_stays_nan() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-1.0, 1.0), None))
    cols = column_margins(arm, Scene([Circle((30.0, 0.0), 1.0)]), [[1.5, 0.0], [0.5, 0.0]], 0.0,
                          Margin())  # fmt: skip
    assert cols[0, -1] == -np.inf and cols[1, -1] == np.inf
    nan_scene = NaNClearanceSceneDouble([Circle((30.0, 0.0), 1.0)])
    cols = column_margins(ARM, nan_scene, [[0.5, 0.0]], 0.3, Margin())
    assert np.isnan(cols[0, 0]) and not np.all(cols > 0)
