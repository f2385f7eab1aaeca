"""The paper's workspace frame and obstacle reduction (bezier.reduction), checked by the oracle."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from bezier.reduction import frame, reduce_obstacles, straight_path
from elastic.errors import InputError
from elastic.geometry.scene import Circle, Polygon, Scene
from tests.oracle import path_collides


def test_v_points_to_the_origin_side() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = rng.uniform(-17, 17, (2, 2))
        u, v = frame(a, b)
        np.testing.assert_allclose([u @ u, v @ v, u @ v], [1, 1, 0], atol=1e-12)
        np.testing.assert_allclose(u, (b - a) / np.linalg.norm(b - a))
        # v . (O - A) >= 0 and v . (O - B) >= 0: the origin is on v's side of the line AB.
        assert v @ (-a) >= -1e-9 and v @ (-b) >= -1e-9
        np.testing.assert_allclose(v @ a, v @ b, atol=1e-9)
    # A line through the origin: the +90 degree rotation of u, deterministically.
    u, v = frame([-5.0, 0.0], [5.0, 0.0])
    np.testing.assert_allclose(v, [0.0, 1.0])
    with pytest.raises(InputError):
        frame([1.0, 2.0], [1.0, 2.0])


def test_obstacle_reduction_keeps_at_most_four_ordered_along_u() -> None:
    path = straight_path(ARM, PARK, GOAL)
    tips = ARM.fk(path)[:, 1:, :].reshape(-1, 2)  # elbow and tip positions along the path
    on_path = [Circle(tips[i], 0.4) for i in np.linspace(0, len(tips) - 1, 7).astype(int)]
    far = [Circle((15.0, -5.0), 1.0), Polygon([(0, -12), (2, -12), (1, -10)])]
    scene = Scene([*far[:1], *on_path, *far[1:]])
    u, _ = frame(ARM.end_effector(PARK), ARM.end_effector(GOAL))
    kept = reduce_obstacles(ARM, scene, PARK, GOAL, u)
    assert 1 <= len(kept) <= 4
    proj = [scene.obstacles[i].center @ u for i in kept]
    assert proj == sorted(proj)
    everything = reduce_obstacles(ARM, scene, PARK, GOAL, u, limit=None)
    assert set(kept) <= set(everything)
    for i, o in enumerate(scene.obstacles):
        assert (i in everything) == path_collides(ARM, Scene([o]), path)
