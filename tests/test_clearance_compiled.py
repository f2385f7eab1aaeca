"""The compiled clearance kernels against the numpy reference of ClearanceKernel.

Both paths run here (the reference by :func:`elastic._jit.reference_only`): distances, witness
points, normals and origins must agree to rounding, on discs, polygons, any number of links,
with and without prediction, and in the rare cases the compiled witnesses hand back to the
reference (a circle centre on a link's centreline, a polygon crossing one). A scene with a
non-finite value stays on the reference (NaN is collision there).
"""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM
from elastic import _jit
from elastic.arm import PlanarArm
from elastic.scene import Circle, Polygon, Scene

pytestmark = pytest.mark.skipif(not _jit.available(), reason="numba is not installed")

TOL = 1e-11  # both compute the same operations; only rounding may differ


def _scene(seed: int, polygons: bool) -> Scene:
    rng = np.random.default_rng(seed)
    obs: list[Circle | Polygon] = [
        Circle(rng.uniform(-15, 15, 2), rng.uniform(0.5, 2), rng.normal(0, 1, 2)) for _ in range(3)
    ]
    if polygons:
        quad = np.array([[0, 0], [2, 0], [2.5, 1.5], [0, 1]])
        obs += [
            Polygon(quad * rng.uniform(0.5, 3) + rng.uniform(-14, 12, 2), rng.normal(0, 1, 2))
            for _ in range(3)
        ]
        obs.append(Polygon(np.array([(0, 0), (3, 0), (0, 3)]) + rng.uniform(-10, 10, 2)))
    return Scene(obs)


def _both(fn):
    fast = fn()
    with _jit.reference_only():
        ref = fn()
    return fast, ref


@pytest.mark.parametrize("seed", range(8))
def test_per_obstacle_and_clearance_agree(seed):
    scene = _scene(seed, polygons=seed % 3 != 0)
    arm = ARM if seed % 2 else PlanarArm((6.0, 5.0, 4.0), link_radius=0.3)
    kernel = scene.kernel(arm)
    rng = np.random.default_rng(seed + 50)
    q = rng.uniform(-np.pi, np.pi, (3, 40, arm.n))
    dt = rng.uniform(0, 2, (3, 40))
    for times in (None, dt, 0.5):
        for exact_below in (np.inf, 1.0, 0.0):
            fast, ref = _both(lambda: kernel.per_obstacle(q, times, exact_below))  # noqa: B023
            assert fast.shape == ref.shape == (3, 40, len(scene))
            np.testing.assert_allclose(fast, ref, rtol=0, atol=TOL)
            # the decisions a caller takes on them
            assert np.array_equal(fast <= exact_below, ref <= exact_below)
    fast, ref = _both(lambda: kernel.clearance(q, dt))
    np.testing.assert_allclose(fast, ref, rtol=0, atol=TOL)


@pytest.mark.parametrize("seed", range(8))
def test_witnesses_agree(seed):
    scene = _scene(seed, polygons=seed % 3 != 0)
    arm = ARM if seed % 2 else PlanarArm((6.0, 5.0, 4.0), link_radius=0.3)
    kernel = scene.kernel(arm)
    rng = np.random.default_rng(seed + 90)
    q = rng.uniform(-np.pi, np.pi, (25, arm.n))
    dt = rng.uniform(0, 2, 25)
    for times in (None, dt):
        for within in (np.inf, 1.5):
            fast, ref = _both(lambda: kernel.witnesses(q, times, within))  # noqa: B023
            for f, r in zip(fast, ref, strict=True):
                assert f.shape == r.shape and f.dtype == r.dtype
                np.testing.assert_allclose(f, r, rtol=0, atol=TOL)


def test_rare_witnesses_are_the_references():
    """A disc centred on link 1's centreline and a polygon across link 2."""
    scene = Scene([Circle((5.0, 0.0), 1.0), Polygon([(12, -1), (14, -1), (14, 1), (12, 1)])])
    kernel = scene.kernel(ARM)
    q = np.array([[0.0, 0.0], [0.1, -0.1]])
    fast, ref = _both(lambda: kernel.witnesses(q, None, 2.0))
    for f, r in zip(fast, ref, strict=True):
        np.testing.assert_allclose(f, r, rtol=0, atol=TOL)
    assert fast.distance[0, 0, 0] < 0 and fast.distance[0, 1, 1] < 0  # both overlap


def test_non_finite_scene_stays_on_the_reference():
    nan = Circle.trusted(np.array([np.nan, 0.0]), 1.0, np.zeros(2))
    scene = Scene([nan, Circle((5.0, 5.0), 1.0)])
    kernel = scene.kernel(ARM)
    q = np.array([[0.3, 0.2]])
    fast, ref = _both(lambda: kernel.clearance(q))
    assert np.isnan(fast).all() and np.isnan(ref).all()
