"""ClearanceKernel.witnesses against Scene.distances (the general, per-pair geometry)."""

from __future__ import annotations

import numpy as np
import pytest

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.geometry.witnesses import external_torques_witnesses
from elastic.strip.forces import external_torques


def crowded_scene(rng: np.random.Generator) -> Scene:
    """Circles and polygons scattered over the arm's reach, moving, some crossing the links."""
    obstacles: list[Circle | Polygon] = []
    for _ in range(4):
        c = rng.uniform(-14, 14, 2)
        obstacles.append(Circle(c, rng.uniform(0.5, 2.5), rng.uniform(-2, 2, 2)))
    for k in (3, 4, 6):
        c = rng.uniform(-14, 14, 2)
        angles = np.sort(rng.uniform(0, 2 * np.pi, k))
        radius = rng.uniform(1.0, 3.0)
        vertices = c + radius * np.stack((np.cos(angles), np.sin(angles)), -1)
        obstacles.append(Polygon(vertices, rng.uniform(-2, 2, 2)))
    return Scene(obstacles)


def complex_of(xy: np.ndarray) -> np.ndarray:
    return xy[..., 0] + 1j * xy[..., 1]


@pytest.mark.parametrize("link_radius", [0.0, 0.3])
@pytest.mark.parametrize("predict", [False, True])
def test_witnesses_match_scene_distances(link_radius: float, predict: bool) -> None:
    within = 3.0
    arm = PlanarArm((10.0, 7.0), link_radius=link_radius)
    rng = np.random.default_rng(5)
    checked_near = checked_inside = 0
    for _ in range(8):
        scene = crowded_scene(rng)
        q = rng.uniform(-np.pi, np.pi, (60, 2))
        dt = rng.uniform(0.0, 1.0, 60) if predict else None
        ref = scene.distances(arm, q, dt)
        w = scene.kernel(arm).witnesses(q, dt, within)
        # Exact for circles and wherever a pair is within reach; beyond it a lower bound.
        exact = ref.distance < within
        exact[..., list(scene.packed.circle_index)] = True
        np.testing.assert_allclose(w.distance[exact], ref.distance[exact], atol=1e-9)
        assert np.all(w.distance[~exact] <= ref.distance[~exact] + 1e-9)
        assert np.all(w.distance[~exact] >= within - 1e-9)
        np.testing.assert_allclose(w.origin, complex_of(arm.fk(q)[:, :-1]), atol=1e-9)
        near = ref.distance < within
        np.testing.assert_allclose(w.point[near], complex_of(ref.point_link)[near], atol=1e-9)
        np.testing.assert_allclose(w.normal[near], complex_of(ref.normal)[near], atol=1e-9)
        checked_near += int(near.sum())
        checked_inside += int((ref.distance < -link_radius).sum())
        torques = external_torques_witnesses(w, within, 0.7)
        expected = external_torques(arm, q, ref, within, 0.7)
        np.testing.assert_allclose(
            np.zeros_like(expected) if torques is None else torques, expected, atol=1e-9
        )
    assert checked_near > 100 and checked_inside > 10  # both witness paths exercised


def test_far_pairs_exert_no_force_and_carry_zero_normal() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Polygon([(30, 30), (32, 30), (31, 32)]), Circle((-30.0, 0.0), 1.0)])
    w = scene.kernel(arm).witnesses(np.zeros((3, 2)), None, 2.0)
    assert np.all(w.distance > 2.0)
    assert np.all(w.normal[..., 0] == 0)  # the polygon: no witness computed
    assert external_torques_witnesses(w, 2.0, 1.0) is None
