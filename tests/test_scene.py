"""Tests of elastic.geometry.scene: validation, immutability, and distances checked by the
dense oracle."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from bezier.paper import ARM, PARK
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.packed import PackedScene
from elastic.geometry.scene import Circle, Polygon, Scene
from tests.oracle import DEFAULT_POINT_STEP, clearance_dense

TRI = [[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]]


def shoelace(v: np.ndarray) -> float:
    return 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


def mixed_scene(velocities: bool = False) -> Scene:
    rng = np.random.default_rng(11)

    def vel() -> np.ndarray:
        return rng.uniform(-2, 2, 2) if velocities else np.zeros(2)

    return Scene(
        [
            Circle((5.0, 12.0), 1.5, vel()),
            Polygon([(-8, -3), (-5, -3), (-6, 0)], vel()),
            Circle((-10.0, 4.0), 2.0, vel()),
            Polygon([(9, -9), (12, -9), (12, -6), (9, -6)], vel()),
            Polygon([(2, 2), (3, 2.5), (2.5, 3.5), (1.5, 3.0)], vel()),
        ]
    )


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "make",
    [
        lambda: Circle((np.nan, 0.0), 1.0),
        lambda: Circle((0.0, np.inf), 1.0),
        lambda: Circle((0.0, 0.0), -1.0),
        lambda: Circle((0.0, 0.0), 0.0),
        lambda: Circle((0.0, 0.0), np.nan),
        lambda: Circle((0.0, 0.0, 0.0), 1.0),
        lambda: Circle([[0.0, 0.0]], 1.0),
        lambda: Circle((0.0, 0.0), 1.0, velocity=(1.0,)),
        lambda: Circle((0.0, 0.0), 1.0, velocity=(np.nan, 0.0)),
        lambda: Circle("ab", 1.0),
        lambda: Polygon([[0, 0], [4, 0], [4, 4], [2, 1], [0, 4]]),  # non-convex
        lambda: Polygon([[0, 0], [2, 2], [2, 0], [0, 2]]),  # bow-tie
        lambda: Polygon([[0, 0], [1, 0]]),  # < 3 vertices
        lambda: Polygon([[0, 0], [1, 0], [0, 0]]),  # < 3 distinct
        lambda: Polygon([[0, 0], [1, 0], [2, 0]]),  # collinear
        lambda: Polygon([[0, 0, 0], [1, 0, 0], [0, 1, 0]]),  # wrong shape
        lambda: Polygon([0, 1, 2]),
        lambda: Polygon([[0, 0], [1, np.nan], [0, 1]]),  # type: ignore[arg-type]
        lambda: Polygon(TRI, velocity=(0.0, 0.0, 1.0)),
        lambda: Scene([Circle((0, 0), 1.0), "not an obstacle"]),  # type: ignore[list-item]
        lambda: Scene([(0.0, 0.0, 1.0)]),  # type: ignore[list-item]
    ],
)
def test_invalid_obstacles_raise_input_error(make: Callable[[], object]) -> None:
    with pytest.raises(InputError):
        make()


def test_input_error_is_value_error() -> None:
    with pytest.raises(ValueError):
        Circle((0.0, 0.0), -1.0)


def test_clockwise_polygon_is_stored_counter_clockwise() -> None:
    cw = np.array(TRI)[::-1]
    assert shoelace(cw) < 0
    p = Polygon(cw)
    assert shoelace(p.vertices) > 0
    assert {tuple(x) for x in p.vertices.tolist()} == {tuple(x) for x in cw.tolist()}
    assert shoelace(Polygon(TRI).vertices) > 0


def test_polygon_center_and_radius() -> None:
    p = Polygon(TRI)
    np.testing.assert_allclose(p.center, [1.0, 0.5])
    assert p.radius == pytest.approx(np.sqrt(1.25))  # (0, 0) and (2, 0) are farthest
    assert np.all(np.linalg.norm(p.vertices - p.center, axis=1) <= p.radius + 1e-12)


# ----------------------------------------------------------------------------- immutability
def test_obstacles_are_immutable() -> None:
    c = Circle((1.0, 2.0), 1.0, (0.5, 0.0))
    p = Polygon(TRI, (0.0, 1.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.radius = 2.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.vertices = np.zeros((3, 2))  # type: ignore[misc]
    for arr in (c.center, c.velocity, p.vertices, p.velocity):
        with pytest.raises(ValueError):
            arr[0] = 9.0


def test_obstacles_copy_their_inputs() -> None:
    center, verts = np.array([1.0, 2.0]), np.array(TRI)
    c, p = Circle(center, 1.0), Polygon(verts)
    center[0], verts[0, 0] = 100.0, 100.0
    np.testing.assert_array_equal(c.center, [1.0, 2.0])
    assert p.vertices.max() < 100


def test_scene_is_immutable() -> None:
    scene = mixed_scene(velocities=True)
    with pytest.raises(AttributeError):
        scene.obstacles = ()  # type: ignore[misc]
    assert isinstance(scene.obstacles, tuple)
    with pytest.raises(ValueError):
        scene.speeds[0] = 0.0


def test_scene_accepts_any_iterable_and_keeps_order() -> None:
    obs = list(mixed_scene().obstacles)
    scene = Scene(o for o in obs)
    assert len(scene) == len(obs)
    assert all(a is b for a, b in zip(scene.obstacles, obs, strict=True))


# ----------------------------------------------------------------------------- motion
def test_speeds_and_predict() -> None:
    scene = mixed_scene(velocities=True)
    speeds = [np.linalg.norm(o.velocity) for o in scene.obstacles]
    np.testing.assert_allclose(scene.speeds, speeds)
    assert scene.max_speed == pytest.approx(max(speeds))
    assert Scene().max_speed == 0.0 and mixed_scene().max_speed == 0.0
    later = scene.predict(0.7)
    for o, m in zip(scene.obstacles, later.obstacles, strict=True):
        assert type(o) is type(m)
        np.testing.assert_array_equal(o.velocity, m.velocity)
        if isinstance(o, Circle):
            np.testing.assert_allclose(m.center, o.center + 0.7 * o.velocity)
            assert m.radius == o.radius
        else:
            assert isinstance(o, Polygon) and isinstance(m, Polygon)
            np.testing.assert_allclose(m.vertices, o.vertices + 0.7 * o.velocity)


@pytest.mark.parametrize("dt", [np.nan, np.inf, -np.inf, 1e308, "soon"])
def test_moving_by_a_non_finite_time_raises(dt: object) -> None:
    # The case: a NaN time made a NaN centre, whose clearance passed every check.
    moving = [Circle((30.0, 30.0), 1.0, (2.0, 0.0)), Polygon(TRI, (0.0, 2.0))]
    for o in moving:
        with pytest.raises(InputError, match="finite"):
            o.moved(dt)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="finite"):
        Scene(moving).predict(dt)  # type: ignore[arg-type]
    if dt != 1e308:  # a non-finite time is refused even where nothing moves
        with pytest.raises(InputError):
            Circle((30.0, 30.0), 1.0).moved(dt)  # type: ignore[arg-type]
        with pytest.raises(InputError):
            Scene().predict(dt)  # type: ignore[arg-type]


def test_moving_a_static_obstacle_any_finite_time() -> None:
    c = Circle((30.0, 30.0), 1.0)
    np.testing.assert_array_equal(c.moved(1e308).center, c.center)


# ----------------------------------------------------------------------------- distances
def test_distances_and_clearance_shapes() -> None:
    arm = PlanarArm((10.0, 7.0, 2.0))
    scene = mixed_scene()
    q = np.random.default_rng(0).uniform(-3, 3, (4, 6, 3))
    d = scene.distances(arm, q)
    assert d.distance.shape == d.s.shape == (4, 6, 3, 5)
    assert d.point_link.shape == d.point_obstacle.shape == d.normal.shape == (4, 6, 3, 5, 2)
    assert scene.clearance(arm, q).shape == (4, 6)
    assert scene.clearance(arm, q[0, 0]).shape == ()
    np.testing.assert_allclose(scene.clearance(arm, q), d.distance.min(axis=(-2, -1)))


@pytest.mark.parametrize("link_radius", [0.0, 0.4])
def test_clearance_matches_dense_oracle(link_radius: float) -> None:
    arm = PlanarArm((10.0, 7.0), link_radius)
    scene = mixed_scene()
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (300, 2))
    ours = scene.clearance(arm, q)
    oracle = clearance_dense(arm, scene, q)
    h = DEFAULT_POINT_STEP
    # The oracle samples points, so it never under-estimates a gap; for overlapping polygons the
    # reported depth (minimum translation) is at least any sampled point's depth.
    assert np.all(ours <= oracle + 1e-9)
    apart = ours > 0
    assert np.all(oracle[apart] <= ours[apart] + h / 2 + 1e-9)
    clear_cut = np.abs(oracle) > h
    np.testing.assert_array_equal((ours < 0)[clear_cut], (oracle < 0)[clear_cut])
    assert apart.sum() > 50 and (~apart).sum() > 20  # both regimes exercised


def test_three_link_clearance_matches_dense_oracle() -> None:
    arm = PlanarArm((6.0, 5.0, 4.0), 0.2)
    scene = mixed_scene()
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (200, 3))
    ours = scene.clearance(arm, q)
    oracle = clearance_dense(arm, scene, q)
    assert np.all(ours <= oracle + 1e-9)
    apart = ours > 0
    assert np.all(oracle[apart] <= ours[apart] + DEFAULT_POINT_STEP / 2 + 1e-9)


def test_distances_with_dt_equal_distances_on_predicted_scene() -> None:
    arm = PlanarArm((10.0, 7.0), 0.1)
    scene = mixed_scene(velocities=True)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (8, 2))
    dt = rng.uniform(0.0, 2.0, 8)
    batched = scene.distances(arm, q, dt)
    for i in range(8):
        ref = scene.predict(dt[i]).distances(arm, q[i])
        for got, want in zip(batched, ref, strict=True):
            np.testing.assert_allclose(got[i], want, atol=1e-12)
    # A scalar dt applies to every configuration.
    scalar = scene.distances(arm, q, 0.5)
    np.testing.assert_allclose(scalar.distance, scene.predict(0.5).distances(arm, q).distance)
    np.testing.assert_allclose(
        scene.clearance(arm, q, dt),
        [scene.predict(t).clearance(arm, qi) for qi, t in zip(q, dt, strict=True)],
    )


def test_clearance_with_dt_matches_oracle() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = mixed_scene(velocities=True)
    rng = np.random.default_rng(4)
    q = rng.uniform(-np.pi, np.pi, (100, 2))
    dt = rng.uniform(0.0, 3.0, 100)
    ours = scene.clearance(arm, q, dt)
    oracle = clearance_dense(arm, scene, q, dt)
    assert np.all(ours <= oracle + 1e-9)
    apart = ours > 0
    assert np.all(oracle[apart] <= ours[apart] + DEFAULT_POINT_STEP / 2 + 1e-9)


def test_mixed_scene_keeps_obstacle_order() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = mixed_scene()
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, (20, 2))
    full = scene.distances(arm, q)
    for j, o in enumerate(scene.obstacles):
        alone = Scene([o]).distances(arm, q)
        for got, want in zip(full, alone, strict=True):
            column = got[:, :, j : j + 1]  # (20, n, 1) or (20, n, 1, 2)
            np.testing.assert_allclose(column, want, atol=1e-12)


def test_link_radius_is_subtracted() -> None:
    scene = mixed_scene()
    q = np.random.default_rng(6).uniform(-np.pi, np.pi, (30, 2))
    thin = scene.distances(PlanarArm((10.0, 7.0)), q)
    thick = scene.distances(PlanarArm((10.0, 7.0), 0.35), q)
    np.testing.assert_allclose(thick.distance, thin.distance - 0.35, atol=1e-12)
    np.testing.assert_allclose(thick.point_link, thin.point_link)
    np.testing.assert_allclose(thick.normal, thin.normal)


def test_witness_points_and_normals_when_apart() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = mixed_scene()
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (50, 2))
    d = scene.distances(arm, q)
    a, b = arm.segments(q)
    np.testing.assert_allclose(
        d.point_link, a[..., None, :] + d.s[..., None] * (b - a)[..., None, :], atol=1e-9
    )
    apart = d.distance > 0
    gap = np.linalg.norm(d.point_link - d.point_obstacle, axis=-1)
    np.testing.assert_allclose(gap[apart], d.distance[apart], atol=1e-9)
    direction = (d.point_link - d.point_obstacle)[apart] / gap[apart][:, None]
    np.testing.assert_allclose(d.normal[apart], direction, atol=1e-9)


BAD_CONFIGS = [
    [0.0, 1.0, 2.0],  # three joints for a two-link arm
    np.zeros((5, 3)),
    np.zeros((5, 1)),
    0.5,
    [],
    [0.0, np.nan],
    [[0.0, 0.0], [np.inf, 0.0]],
    "ab",
    [[0.0, 1.0], [2.0]],  # ragged
]


@pytest.mark.parametrize("scene", [mixed_scene(), Scene()], ids=["obstacles", "empty"])
@pytest.mark.parametrize("q", BAD_CONFIGS, ids=range(len(BAD_CONFIGS)))
def test_distance_queries_validate_configurations(scene: Scene, q: object) -> None:
    arm = PlanarArm((10.0, 7.0))
    for query in (scene.clearance, scene.clearance_per_obstacle, scene.distances):
        with pytest.raises(InputError):
            query(arm, q)  # type: ignore[arg-type]


def test_distance_queries_validate_time_offsets() -> None:
    arm, scene = PlanarArm((10.0, 7.0)), mixed_scene(velocities=True)
    q = np.zeros((4, 2))
    for dt in (np.nan, [0.0, 1.0, np.inf, 0.0], np.zeros(3), np.zeros((4, 2)), "later"):
        for query in (scene.clearance, scene.clearance_per_obstacle, scene.distances):
            with pytest.raises(InputError):
                query(arm, q, dt)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="PlanarArm"):
        scene.clearance((10.0, 7.0), q)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="PlanarArm"):
        scene.kernel((10.0, 7.0))  # type: ignore[arg-type]
    # Valid offsets broadcast: one per configuration, or one for all.
    np.testing.assert_allclose(scene.clearance(arm, q, np.ones(4)), scene.clearance(arm, q, 1.0))


def test_empty_scene() -> None:
    arm = PlanarArm((10.0, 7.0))
    q = np.zeros((3, 4, 2))
    c = Scene().clearance(arm, q)
    assert c.shape == (3, 4) and np.all(np.isinf(c)) and np.all(c > 0)
    assert Scene().distances(arm, q).distance.shape == (3, 4, 2, 0)
    assert np.isinf(Scene().clearance(arm, [0.0, 0.0]))
    assert len(Scene()) == 0 and Scene().speeds.shape == (0,)


# ----------------------------------------------------------------------------- the oracle itself
def test_oracle_known_answers() -> None:
    """Self-check of tests/oracle.py, on which the distance tests above rely."""
    from tests.oracle import first_collision, forward_kinematics, min_clearance_dense

    np.testing.assert_allclose(
        forward_kinematics(ARM.lengths, PARK)[-1],
        [-7 / np.sqrt(2), 10 + 7 / np.sqrt(2)],
        atol=1e-12,
    )
    arm = PlanarArm((10.0, 7.0), 0.5)
    q = np.array([0.0, 0.0])  # along +x from 0 to 17
    disc = Scene([Circle((5.0, 4.0), 1.0)])
    square = Scene([Polygon([(20.0, -1.0), (22.0, -1.0), (22.0, 1.0), (20.0, 1.0)])])
    np.testing.assert_allclose(clearance_dense(arm, disc, q), 4.0 - 1.0 - 0.5, atol=1e-12)
    np.testing.assert_allclose(clearance_dense(arm, square, q), 3.0 - 0.5, atol=1e-12)
    inside = Scene([Polygon([(4.0, -1.0), (6.0, -1.0), (6.0, 3.0), (4.0, 3.0)])])
    np.testing.assert_allclose(clearance_dense(arm, inside, q), -1.0 - 0.5, atol=1e-12)
    # Rotating the arm by pi/2 sweeps through the disc; the first hit is on segment 0.
    path = np.array([[0.0, 0.0], [np.pi / 2, 0.0]])
    hit = first_collision(arm, disc, path)
    assert hit is not None and hit.segment == 0 and hit.obstacle == 0 and hit.distance < 0
    assert np.linalg.norm(hit.point - [5.0, 4.0]) < 1.0 + 0.5
    assert min_clearance_dense(arm, disc, path) < 0
    assert first_collision(arm, square, path) is None


def test_clearance_kernel_matches_distances_with_prediction():
    """The distance-only kernel equals the witness-carrying distances, moving obstacles included."""
    rng = np.random.default_rng(11)
    for link_radius in (0.0, 0.3):
        arm = PlanarArm((10.0, 7.0), link_radius)
        obstacles = []
        for _ in range(3):
            obstacles.append(
                Circle(rng.uniform(-14, 14, 2), rng.uniform(0.5, 3), rng.normal(0, 2, 2))
            )
            c = rng.uniform(-14, 14, 2)
            square = c + rng.uniform(0.5, 2) * np.array([[1, 0], [0, 1], [-1, 0], [0, -1.0]])
            obstacles.append(Polygon(square, rng.normal(0, 2, 2)))
        scene = Scene(obstacles)
        q = rng.uniform(-np.pi, np.pi, (200, 2))
        dt = rng.uniform(0, 2, 200)
        ref = scene.distances(arm, q, dt).distance.min(axis=-2)  # (200, M)
        np.testing.assert_allclose(scene.clearance_per_obstacle(arm, q, dt), ref, atol=1e-9)
        np.testing.assert_allclose(scene.clearance(arm, q, dt), ref.min(axis=-1), atol=1e-9)
        assert np.any(ref < 0) and np.any(ref > 0)


# ----------------------------------------------------------------------------- the packed form
def test_packed_form_holds_each_family_in_scene_order() -> None:
    scene = mixed_scene(velocities=True)
    pk = scene.packed
    assert pk.size == len(scene) == 5
    np.testing.assert_array_equal(pk.circle_index, [0, 2])
    np.testing.assert_array_equal(pk.polygon_index, [1, 3, 4])
    for j, i in enumerate(pk.circle_index):
        o = scene.obstacles[i]
        assert isinstance(o, Circle)
        np.testing.assert_array_equal(pk.circle_center[j], o.center)
        assert pk.circle_radius[j] == o.radius
        np.testing.assert_array_equal(pk.circle_velocity[j], o.velocity)
    assert pk.polygon_vertices.shape == (3, 4, 2)  # the most vertices: 4
    for j, i in enumerate(pk.polygon_index):
        o = scene.obstacles[i]
        assert isinstance(o, Polygon)
        v = len(o.vertices)
        np.testing.assert_array_equal(pk.polygon_vertices[j, :v], o.vertices)
        np.testing.assert_array_equal(
            pk.polygon_vertices[j, v:], np.repeat(o.vertices[:1], 4 - v, 0)
        )
        np.testing.assert_array_equal(pk.polygon_velocity[j], o.velocity)
        # The bounding disc: centred on the vertex centroid, touching the farthest vertex.
        np.testing.assert_allclose(pk.polygon_center[j], o.vertices.mean(axis=0), atol=1e-12)
        gap = np.linalg.norm(o.vertices - pk.polygon_center[j], axis=1)
        assert pk.polygon_radius[j] == pytest.approx(gap.max(), abs=1e-12)
    for field in pk[:-1]:
        with pytest.raises(ValueError):
            field.flat[0] = 0
    assert scene.has_polygons and not Scene([Circle((0, 0), 1.0)]).has_polygons
    assert not Scene().has_polygons and Scene().packed.size == 0


def test_kernel_needs_only_the_packed_form() -> None:
    """A kernel fed a PackedScene made by hand (no Scene behind it) gives Scene's clearances."""
    scene = mixed_scene(velocities=True)
    circles = [o for o in scene.obstacles if isinstance(o, Circle)]
    polygons = [o for o in scene.obstacles if isinstance(o, Polygon)]
    padded = np.array([np.vstack((p.vertices, p.vertices[:1]))[:4] for p in polygons])
    packed = PackedScene(
        circle_index=np.array([0, 2]),
        circle_center=np.array([c.center for c in circles]),
        circle_radius=np.array([c.radius for c in circles]),
        circle_velocity=np.array([c.velocity for c in circles]),
        polygon_index=np.array([1, 3, 4]),
        polygon_vertices=padded,
        polygon_velocity=np.array([p.velocity for p in polygons]),
        polygon_center=np.array([p.center for p in polygons]),
        polygon_radius=np.array([p.radius for p in polygons]),
        # Constant velocities: one-knot path tables (t 0, offset 0, rate v).
        circle_path_time=np.zeros((2, 1)),
        circle_path_offset=np.zeros((2, 1, 2)),
        circle_path_rate=np.array([c.velocity for c in circles])[:, None],
        polygon_path_time=np.zeros((3, 1)),
        polygon_path_offset=np.zeros((3, 1, 2)),
        polygon_path_rate=np.array([p.velocity for p in polygons])[:, None],
        size=5,
    )
    arm = PlanarArm((10.0, 7.0), 0.2)
    rng = np.random.default_rng(12)
    q, dt = rng.uniform(-np.pi, np.pi, (100, 2)), rng.uniform(0, 2, 100)
    kernel = ClearanceKernel(arm, packed)
    np.testing.assert_allclose(kernel.per_obstacle(q, dt), scene.clearance_per_obstacle(arm, q, dt))
    w = kernel.witnesses(q, dt, 2.0)
    ref = scene.kernel(arm).witnesses(q, dt, 2.0)
    for got, want in zip(w, ref, strict=True):
        np.testing.assert_allclose(got, want, atol=1e-12)
