"""The compiled clearance kernels against the numpy reference of ClearanceKernel.

Both paths run here (the reference by :func:`elastic.jit.reference_only`): distances, witness
points, normals and origins must agree to rounding, on discs, polygons, any number of links,
with and without prediction, and in the rare cases the compiled witnesses hand back to the
reference (a circle centre on a link's centreline, a polygon crossing one). A scene with a
non-finite value stays on the reference (NaN is collision there).
"""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM
from elastic import jit
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba is not installed")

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
    with jit.reference_only():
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


def _n_link_arm(seed: int) -> PlanarArm:
    """An arm with a base, per-link radii, some joint limits and self-collision."""
    rng = np.random.default_rng(seed)
    n = 2 + seed % 5
    limits = [None if rng.random() < 0.3 else (-lim, lim) for lim in rng.uniform(1.0, 3.0, n)]
    return PlanarArm(
        rng.uniform(1.0, 6.0, n),
        link_radius=rng.uniform(0.0, 0.5, n),
        joint_limits=limits,
        base=rng.uniform(-4, 4, 2),
        self_collision=bool(seed % 2),
    )


@pytest.mark.parametrize("seed", range(10))
def test_n_link_arms_with_base_radii_limits_agree(seed):
    arm = _n_link_arm(seed)
    scene = _scene(seed, polygons=seed % 3 != 0)
    kernel = scene.kernel(arm)
    rng = np.random.default_rng(seed + 7)
    q = rng.uniform(-np.pi, np.pi, (60, arm.n))
    dt = rng.uniform(0, 2, 60)
    for times in (None, dt):
        fast, ref = _both(lambda: kernel.per_obstacle(q, times))  # noqa: B023
        np.testing.assert_allclose(fast, ref, rtol=0, atol=TOL)
        fast, ref = _both(lambda: kernel.clearance(q, times, 1.0))  # noqa: B023
        np.testing.assert_array_equal(np.isfinite(fast), np.isfinite(ref))
        np.testing.assert_array_equal(fast == -np.inf, ~arm.within_limits(q))
        ok = np.isfinite(ref)
        np.testing.assert_allclose(fast[ok], ref[ok], rtol=0, atol=TOL)
        fw, rw = _both(lambda: kernel.witnesses(q, times, 2.0))  # noqa: B023
        for a, b in zip(fw, rw, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
        (fc, fe), (rc, re) = _both(lambda: kernel.repulsion(q, times, 2.0, 0.8))  # noqa: B023
        np.testing.assert_array_equal(fc == -np.inf, rc == -np.inf)
        np.testing.assert_allclose(fc[ok], rc[ok], rtol=0, atol=TOL)
        assert (fe is None) == (re is None)
        if fe is not None:
            np.testing.assert_allclose(fe, re, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_per_link_radii_and_base_against_the_segment_geometry(seed):
    """The kernel's capsules: each link's segment distance (``Scene.distances`` of the same arm
    with zero radii, the geometry module's arithmetic) minus that link's radius."""
    arm = _n_link_arm(seed)
    bare = PlanarArm(arm.lengths, base=arm.base)
    scene = _scene(seed + 30, polygons=True)
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (40, arm.n))
    expected = (scene.distances(bare, q).distance - arm.link_radii[:, None]).min(axis=-2)
    for fast in (True, False):
        if fast:
            got = scene.kernel(arm).per_obstacle(q)
        else:
            with jit.reference_only():
                got = Scene(scene.obstacles).kernel(arm).per_obstacle(q)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        scene.distances(arm, q).distance.min(axis=-2), expected, rtol=0, atol=1e-12
    )
