"""Tests of the sampled C-space grid (elastic.planners.cspace_grid) against brute-force
clearances."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM
from bezier.paper import SCENARIOS as PAPER_SCENES
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.cspace_grid import cspace_grid


def _brute_grid(arm: PlanarArm, scene: Scene, n: int) -> np.ndarray:
    angles = 2 * np.pi * np.arange(n) / n
    q = np.stack(np.meshgrid(angles, angles, indexing="ij"), axis=-1)
    return scene.clearance(arm, q)


def _random_scene(rng: np.random.Generator, polygon: bool) -> Scene:
    obs: list[Circle | Polygon] = [
        Circle(rng.uniform(-16, 16, 2), rng.uniform(0.3, 3.0)) for _ in range(4)
    ]
    if polygon:
        c = rng.uniform(-12, 12, 2)
        obs.append(Polygon(c + np.array([[0, 0], [2.5, 0], [3, 1.5], [0.5, 2.2]])))
    return Scene(obs)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("res", [4.0, 7.0])
def test_grid_equals_brute_force(seed: int, res: float) -> None:
    rng = np.random.default_rng(seed)
    arm = PlanarArm((10.0, 7.0), link_radius=[0.0, 0.4][seed % 2])
    scene = _random_scene(rng, polygon=seed >= 3)
    margin = [0.0, 0.25, 0.0][seed % 3]
    cs = cspace_grid(arm, scene, res, margin=margin, with_clearance=True)
    n = round(360 / res)
    assert cs.occupied.shape == (n, n) and cs.angles.shape == (n,)
    assert np.isclose(cs.step, 2 * np.pi / n)
    brute = _brute_grid(arm, scene, n)
    assert cs.clearance is not None
    np.testing.assert_allclose(cs.clearance, brute, atol=1e-9)
    differ = cs.occupied != (brute <= margin)
    assert np.all(np.abs(brute[differ] - margin) < 1e-9)  # only exact ties may differ
    assert 0 < cs.occupied.mean() < 1  # the scenes are neither empty nor full
    plain = cspace_grid(arm, scene, res, margin=margin)
    assert plain.clearance is None
    np.testing.assert_array_equal(plain.occupied, cs.occupied)


def test_grid_one_degree_paper_scene() -> None:
    scene = PAPER_SCENES["2b"]
    cs = cspace_grid(ARM, scene, 1.0)
    assert cs.occupied.shape == (360, 360)
    np.testing.assert_array_equal(cs.occupied, _brute_grid(ARM, scene, 360) <= 0)


def test_grid_empty_scene_and_bad_arm() -> None:
    cs = cspace_grid(ARM, Scene(), 10.0, with_clearance=True)
    assert cs.clearance is not None
    assert not cs.occupied.any() and np.all(np.isinf(cs.clearance))
    with pytest.raises(InputError):
        cspace_grid(PlanarArm((3.0, 2.0, 1.0)), Scene(), 10.0)
    for bad in (0.0, -1.0, 91.0, np.nan):
        with pytest.raises(InputError):
            cspace_grid(ARM, Scene(), bad)


def test_nan_obstacle_occupies_the_whole_grid() -> None:
    unknown = Circle.trusted(np.array([np.nan, np.nan]), 1.0, np.zeros(2))
    scene = Scene([unknown, Circle((30.0, 30.0), 1.0)])
    for with_clearance in (False, True):
        cs = cspace_grid(ARM, scene, 10.0, with_clearance=with_clearance)
        assert cs.occupied.all()
        assert cs.clearance is None or np.isnan(cs.clearance).all()
