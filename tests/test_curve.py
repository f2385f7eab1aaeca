"""Bezier curve evaluation: end points, de Casteljau agreement, derivative, convex hull."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from bezier.curve import BezierCurve, bernstein, de_casteljau, derivative, evaluate
from elastic.errors import InputError

RNG = np.random.default_rng(7)
CURVES = [RNG.normal(size=(n + 1, 2)) * 5 for n in (1, 2, 3, 5, 8)]


@pytest.mark.parametrize("control", CURVES)
def test_endpoints_are_first_and_last_control_points(control: np.ndarray) -> None:
    p = evaluate(control, [0.0, 1.0])
    np.testing.assert_allclose(p[0], control[0], atol=1e-12)
    np.testing.assert_allclose(p[1], control[-1], atol=1e-12)


@pytest.mark.parametrize("control", CURVES)
def test_bernstein_equals_de_casteljau(control: np.ndarray) -> None:
    t = np.linspace(0, 1, 37)
    p = evaluate(control, t)
    ref = np.array([de_casteljau(control, ti) for ti in t])
    np.testing.assert_allclose(p, ref, atol=1e-10)


def test_bernstein_basis_is_a_partition_of_unity() -> None:
    t = np.linspace(0, 1, 11)
    b = bernstein(6, t)
    assert b.shape == (11, 7)
    assert np.all(b >= 0)
    np.testing.assert_allclose(b.sum(axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("control", CURVES)
def test_derivative_matches_finite_differences(control: np.ndarray) -> None:
    t = np.linspace(0.01, 0.99, 25)
    h = 1e-6
    fd = (evaluate(control, t + h) - evaluate(control, t - h)) / (2 * h)
    d = evaluate(derivative(control), t)
    np.testing.assert_allclose(d, fd, atol=1e-5 * (1 + np.abs(fd).max()))


def test_derivative_of_a_point_is_zero() -> None:
    np.testing.assert_array_equal(derivative([[1.0, 2.0]]), [[0.0, 0.0]])


@pytest.mark.parametrize("control", CURVES[1:])
def test_curve_lies_in_convex_hull_of_control_points(control: np.ndarray) -> None:
    hull = ConvexHull(control)
    p = evaluate(control, np.linspace(0, 1, 201))
    # hull.equations: rows (normal, offset) with normal . x + offset <= 0 inside.
    side = p @ hull.equations[:, :2].T + hull.equations[:, 2]
    assert np.all(side <= 1e-9)


def test_batched_evaluation_matches_single() -> None:
    batch = RNG.normal(size=(4, 3, 4, 2))
    t = np.linspace(0, 1, 9)
    p = evaluate(batch, t)
    assert p.shape == (4, 3, 9, 2)
    np.testing.assert_allclose(p[2, 1], evaluate(batch[2, 1], t), atol=1e-12)


def test_curve_class() -> None:
    c = BezierCurve(CURVES[2])
    assert c.degree == 3
    np.testing.assert_allclose(c.point(0.3), c(0.3)[0], atol=1e-12)
    np.testing.assert_allclose(c.derivative().control, derivative(CURVES[2]))
    with pytest.raises(ValueError):
        c.control[0, 0] = 1.0


def test_bad_input() -> None:
    with pytest.raises(InputError):
        evaluate([[np.nan, 0.0], [1.0, 1.0]], 0.5)
    with pytest.raises(InputError):
        evaluate([1.0, 2.0], 0.5)
    with pytest.raises(InputError):
        BezierCurve(np.zeros((2, 3, 2)))
