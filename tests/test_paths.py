"""Obstacles with predicted paths (elastic.geometry.paths, Circle/Polygon ``path=``, Scene
prediction).

Known answers of the piecewise-linear interpolation, the velocity kept past the end, validation,
the scene's distance queries against the predicted scene, and the compiled kernels against the
numpy reference on scenes with paths.
"""

from __future__ import annotations

from contextlib import nullcontext
from typing import Any

import numpy as np
import pytest

from bezier.paper import ARM
from elastic import jit
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.paths import ObstaclePath, displacement, pack_tables
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.params import StripParams
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip
from tests import oracle

TRI = np.array([(0.0, 0.0), (3.0, 0.0), (0.0, 3.0)])  # vertex centroid (1, 1)

# A circle now at (1, 2): to (3, 2) at t = 1 (speed 2), to (3, 5) at t = 2.5 (speed 2), then on.
KNOTS = ([1.0, 2.5], [(3.0, 2.0), (3.0, 5.0)])


def _circle() -> Circle:
    return Circle((1.0, 2.0), 0.5, path=KNOTS)


# ----------------------------------------------------------------------------- known answers
@pytest.mark.parametrize(
    ("t", "center", "velocity"),
    [
        (0.0, (1.0, 2.0), (2.0, 0.0)),
        (0.25, (1.5, 2.0), (2.0, 0.0)),
        (1.0, (3.0, 2.0), (0.0, 2.0)),  # at a knot: the next segment's velocity
        (1.75, (3.0, 3.5), (0.0, 2.0)),
        (2.5, (3.0, 5.0), (0.0, 2.0)),
        (4.0, (3.0, 8.0), (0.0, 2.0)),  # past the end: the last velocity kept
        (-0.5, (0.0, 2.0), (2.0, 0.0)),  # before now: the first velocity
    ],
)
def test_circle_follows_its_path(t: float, center: tuple, velocity: tuple) -> None:
    moved = _circle().moved(t)
    np.testing.assert_allclose(moved.center, center, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.velocity, velocity, rtol=0, atol=1e-12)
    assert moved.radius == 0.5
    later = Scene([_circle()]).predict(t).obstacles[0]
    assert isinstance(later, Circle)
    np.testing.assert_array_equal(later.center, moved.center)


def test_the_first_knot_may_be_later_than_now() -> None:
    """From now to the first knot the obstacle moves straight from where it is."""
    c = Circle((0.0, 0.0), 1.0, path=([2.0], [(4.0, -2.0)]))
    np.testing.assert_allclose(c.velocity, (2.0, -1.0))
    np.testing.assert_allclose(c.moved(1.0).center, (2.0, -1.0))
    np.testing.assert_allclose(c.moved(3.0).center, (6.0, -3.0))  # one knot: its velocity kept


def test_a_knot_at_zero_is_the_current_position() -> None:
    c = Circle((1.0, 2.0), 0.5, path=([0.0, *KNOTS[0]], [(1.0, 2.0), *KNOTS[1]]))
    np.testing.assert_array_equal(c.path.times, _circle().path.times)  # type: ignore[union-attr]
    np.testing.assert_array_equal(c.path.offsets, _circle().path.offsets)  # type: ignore[union-attr]


def test_polygon_translates_with_its_centroid_path() -> None:
    p = Polygon(TRI + np.array((4.0, 0.0)), path=([1.0, 3.0], [(5.0, 3.0), (7.0, 3.0)]))
    np.testing.assert_allclose(p.center, (5.0, 1.0))
    np.testing.assert_allclose(p.velocity, (0.0, 2.0))
    for t, c in ((0.5, (5.0, 2.0)), (2.0, (6.0, 3.0)), (5.0, (9.0, 3.0))):
        m = p.moved(t)
        np.testing.assert_allclose(m.center, c, atol=1e-12)
        np.testing.assert_allclose(m.vertices, p.vertices + (np.array(c) - p.center), atol=1e-12)


def test_the_rest_of_the_path_is_kept() -> None:
    """``predict(a).predict(b)`` is ``predict(a + b)``, before, across and after the knots."""
    scene = Scene([_circle(), Polygon(TRI, path=([0.5, 1.5], [(2.0, 1.0), (2.0, -1.0)]))])
    for a in (0.3, 1.0, 2.0, 3.0):
        for b in (0.2, 0.7, 2.0):
            two = scene.predict(a).predict(b).obstacles
            one = scene.predict(a + b).obstacles
            for x, y in zip(two, one, strict=True):
                np.testing.assert_allclose(x.center, y.center, atol=1e-12)
                np.testing.assert_allclose(x.velocity, y.velocity, atol=1e-12)
    end = scene.predict(10.0).obstacles[0]
    assert end.path is None  # nothing left: constant velocity from there
    np.testing.assert_allclose(end.velocity, (0.0, 2.0))


def test_speed_is_the_fastest_segment() -> None:
    c = Circle((0.0, 0.0), 1.0, path=([1.0, 2.0], [(1.0, 0.0), (1.0, 3.0)]))
    assert c.speed == pytest.approx(3.0)
    scene = Scene([c, Circle((5.0, 5.0), 1.0, (0.0, 0.5))])
    np.testing.assert_allclose(scene.speeds, (3.0, 0.5))
    assert scene.max_speed == pytest.approx(3.0)


def test_displacement_reads_padded_tables_the_same() -> None:
    a = _circle().path
    b = ObstaclePath.from_knots([2.0], [(0.0, 4.0)], np.zeros(2))
    assert a is not None
    times, offsets, rates = pack_tables([a.table(), b.table()])
    assert times.shape == (2, 3)
    t = np.linspace(-1.0, 5.0, 61)
    for j, path in enumerate((a, b)):
        got = displacement(times[j], offsets[j], rates[j], t)
        want = np.array([path.at(x) for x in t])
        np.testing.assert_array_equal(got, want)
    assert np.isnan(displacement(times, offsets, rates, np.nan)).all()


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"path": ([1.0, 1.0], [(0, 0), (1, 1)])}, "strictly increasing"),
        ({"path": ([2.0, 1.0], [(0, 0), (1, 1)])}, "strictly increasing"),
        ({"path": ([-1.0, 1.0], [(0, 0), (1, 1)])}, ">= 0"),
        ({"path": ([1.0, np.nan], [(0, 0), (1, 1)])}, "finite"),
        ({"path": ([1.0, 2.0], [(0, 0), (1, np.inf)])}, "finite"),
        ({"path": ([1.0, 2.0], [(0, 0)])}, r"\(K, 2\)"),
        ({"path": ([1.0, 2.0], [(0, 0, 0), (1, 1, 1)])}, r"\(K, 2\)"),
        ({"path": ([[1.0, 2.0]], [(0, 0), (1, 1)])}, "dimension"),
        ({"path": ([], np.zeros((0, 2)))}, "K >= 1"),
        ({"path": ([0.0], [(9.0, 9.0)])}, "not the obstacle's position"),
        ({"path": ([0.0], [(1.0, 2.0)])}, "time > 0"),
        ({"path": ([1.0],)}, "pair"),
        ({"path": 3.0}, "pair"),
        ({"path": (["a"], [(1, 1)])}, "numeric"),
        ({"path": ([1.0], [(1, 1)]), "velocity": (1.0, 0.0)}, "not both"),
    ],
)
def test_invalid_paths_raise_input_error(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(InputError, match=match):
        Circle((1.0, 2.0), 1.0, **kwargs)
    shifted = dict(kwargs)
    with pytest.raises(InputError, match=match):
        Polygon(TRI + np.array((0.0, 1.0)), **shifted)  # centroid (1, 2), as the circle's centre


def test_a_path_too_long_to_follow_raises() -> None:
    with pytest.raises(InputError, match="finite"):
        _circle().moved(1e308)


# ----------------------------------------------------------------------------- distances
def _path_scene(seed: int) -> Scene:
    """Paths of 1-4 knots beside constant-velocity and static obstacles, circles and polygons."""
    rng = np.random.default_rng(seed)
    obs: list[Circle | Polygon] = []
    quad = np.array([[0, 0], [2, 0], [2.5, 1.5], [0, 1]])
    for j in range(6):
        start = rng.uniform(-12, 12, 2)
        times = np.cumsum(rng.uniform(0.2, 1.0, 1 + j % 4))
        knots = start + np.cumsum(rng.normal(0, 2, (len(times), 2)), axis=0)
        if j % 2:
            verts = quad * rng.uniform(0.5, 2) + start
            verts = verts - verts.mean(axis=0) + start  # centroid at start
            obs.append(Polygon(verts, path=(times, knots)) if j != 5 else Polygon(verts, (1, 0)))
        else:
            r = rng.uniform(0.5, 2)
            obs.append(Circle(start, r, path=(times, knots)) if j != 4 else Circle(start, r))
    return Scene(obs)


@pytest.mark.parametrize("seed", range(4))
def test_distances_with_dt_equal_distances_on_the_predicted_scene(seed: int) -> None:
    scene = _path_scene(seed)
    arm = PlanarArm((6.0, 5.0, 4.0), 0.2)
    rng = np.random.default_rng(seed + 7)
    q = rng.uniform(-np.pi, np.pi, (30, 3))
    dt = rng.uniform(-0.5, 5.0, 30)  # before, along and past the paths
    d = scene.distances(arm, q, dt)
    c = scene.clearance_per_obstacle(arm, q, dt)
    with jit.reference_only():
        c_ref = scene.clearance_per_obstacle(arm, q, dt)
    for i in range(len(q)):
        later = scene.predict(dt[i])
        np.testing.assert_allclose(d.distance[i], later.distances(arm, q[i]).distance, atol=1e-9)
        want = later.clearance_per_obstacle(arm, q[i])
        np.testing.assert_allclose(c[i], want, atol=1e-9)
        np.testing.assert_allclose(c_ref[i], want, atol=1e-9)


def test_constant_velocity_numbers_do_not_change_beside_a_path() -> None:
    """The constant-velocity obstacles' distances are bitwise those of a scene without paths."""
    plain = [Circle((8.0, 3.0), 1.0, (0.5, -0.2)), Polygon(TRI + np.array((3.0, 9.0)), (-0.3, 0.4))]
    with_path = Scene([*plain, _circle(), Polygon(TRI - 6.0, path=([1.0], [(-3.0, -5.0)]))])
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (40, 2))
    dt = np.random.default_rng(4).uniform(0, 3, 40)
    for compiled in (True, False):
        with nullcontext() if compiled else jit.reference_only():
            a = Scene(plain).kernel(ARM)
            b = with_path.kernel(ARM)
            np.testing.assert_array_equal(a.per_obstacle(q, dt), b.per_obstacle(q, dt)[:, :2])
            wa, wb = a.witnesses(q, dt), b.witnesses(q, dt)
            np.testing.assert_array_equal(wa.distance, wb.distance[..., :2])
            if compiled:
                np.testing.assert_array_equal(wa.normal, wb.normal[..., :2])
            else:  # the reference's polygon normals: to 1e-14 (the shift through the path tables)
                np.testing.assert_allclose(wa.normal, wb.normal[..., :2], rtol=0, atol=1e-14)
        np.testing.assert_array_equal(
            Scene(plain).distances(ARM, q, dt).distance,
            with_path.distances(ARM, q, dt).distance[..., :2],
        )


# ----------------------------------------------------------------------------- compiled
TOL = 1e-11

needs_numba = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _both(fn: Any) -> tuple[Any, Any]:
    fast = fn()
    with jit.reference_only():
        ref = fn()
    return fast, ref


@needs_numba
@pytest.mark.parametrize("seed", range(4))
def test_compiled_kernels_agree_with_the_reference_on_paths(seed: int) -> None:
    scene = _path_scene(seed)
    arm = ARM if seed % 2 else PlanarArm((6.0, 5.0, 4.0), link_radius=0.3)
    kernel = scene.kernel(arm)
    rng = np.random.default_rng(seed + 50)
    q = rng.uniform(-np.pi, np.pi, (60, arm.n))
    dt = rng.uniform(-0.5, 5.0, 60)
    for exact_below in (np.inf, 1.0):
        fast, ref = _both(lambda: kernel.per_obstacle(q, dt, exact_below))  # noqa: B023
        np.testing.assert_allclose(fast, ref, rtol=0, atol=TOL)
    for within in (np.inf, 2.0):
        fast, ref = _both(lambda: kernel.witnesses(q, dt, within))  # noqa: B023
        for f, r in zip(fast, ref, strict=True):
            np.testing.assert_allclose(f, r, rtol=0, atol=TOL)
    fast, ref = _both(lambda: kernel.repulsion(q, dt, 3.0, 1.0))
    np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=TOL)
    assert (fast[1] is None) == (ref[1] is None)
    if fast[1] is not None:
        np.testing.assert_allclose(fast[1], ref[1], rtol=0, atol=1e-9)


# ----------------------------------------------------------------------------- the strip
def test_the_strip_checks_each_node_against_the_path() -> None:
    """The strip's per-node clearance is the scene's at the nodes' prediction times, along the
    path (and it differs from the constant-velocity prediction with the same first velocity)."""
    q = np.linspace([0.3, 0.4], [1.6, 0.9], 12)
    path_obstacle = Circle((14.0, 8.0), 1.0, path=([0.3, 1.0], [(13.0, 7.0), (4.0, 14.0)]))
    scene = Scene([path_obstacle])
    strip = ElasticStrip(ARM, Trajectory(q), StripParams(sweeps=1, prediction_horizon=5.0))
    strip.update(scene, q[0], 0.0)
    want = scene.clearance(ARM, strip.configs, strip.prediction_times)
    np.testing.assert_allclose(strip.clearance, want, atol=1e-9)
    straight = Scene([Circle((14.0, 8.0), 1.0, path_obstacle.velocity)])
    other = straight.clearance(ARM, strip.configs, strip.prediction_times)
    assert np.abs(other - want).max() > 0.5


# ----------------------------------------------------------------------------- the oracle
@pytest.mark.parametrize("seed", range(3))
def test_clearance_with_paths_matches_the_independent_oracle(seed: int) -> None:
    """``Scene.clearance(q, dt)`` against the brute-force oracle, which interpolates the knots
    itself (``np.interp``): equal where apart (the samples never read below), both in contact
    where the scene says so."""
    scene = _path_scene(seed)
    arm = PlanarArm((6.0, 5.0, 4.0), 0.2)
    rng = np.random.default_rng(seed + 11)
    q = rng.uniform(-np.pi, np.pi, (40, 3))
    dt = rng.uniform(-0.5, 5.0, 40)
    got = scene.clearance(arm, q, dt)
    dense = oracle.clearance_dense(arm, scene, q, dt, point_step=0.01)
    apart = got > 0  # penetration depths are measured differently (samples vs separating axes)
    assert 5 <= apart.sum() <= 39  # both kinds occur
    np.testing.assert_allclose(dense[apart], got[apart], atol=2e-3)
    assert np.all(dense[apart] >= got[apart] - 1e-9)
    assert np.all(dense[~apart] <= 2e-3)


def test_certified_motions_among_paths_are_free_for_the_oracle() -> None:
    """``certify_path`` with times among obstacles on paths: what it certifies the dense oracle
    finds free (the speed bound is the paths' fastest segment), and it refuses what collides."""
    certified = refused = 0
    for seed in range(6):
        scene = _path_scene(seed + 20)
        rng = np.random.default_rng(seed)
        for _ in range(6):
            q = np.linspace(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-np.pi, np.pi, 2), 6)
            t = np.linspace(0.0, rng.uniform(0.5, 4.0), 6)
            cert = certify_path(ARM, scene, q, t)
            hit = oracle.first_collision(ARM, scene, q, t)
            if cert.ok:
                certified += 1
                assert hit is None
            if hit is not None:
                refused += 1
                assert not cert.ok
    assert certified >= 3 and refused >= 3  # both outcomes were checked
