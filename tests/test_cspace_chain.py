"""The chain-vectorised C-space grid (elastic.planners.cspace_chain) against Scene.clearance,
per cell."""

from __future__ import annotations

import numpy as np
import pytest

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.cspace_chain import chain_clearance


def _scene(rng: np.random.Generator, polygons: bool) -> Scene:
    obs: list = [Circle(rng.uniform(-12, 12, 2), rng.uniform(0.5, 2.0)) for _ in range(3)]
    if polygons:
        for _ in range(2):
            c = rng.uniform(-12, 12, 2)
            r = rng.uniform(0.8, 2.0)
            ang = np.sort(rng.uniform(0, 2 * np.pi, 5))
            obs.append(Polygon(c + r * np.stack((np.cos(ang), np.sin(ang)), axis=-1)))
    return Scene(obs)


@pytest.mark.parametrize("lengths", [(9.0,), (8.0, 6.0), (8.0, 6.0, 4.0)])
@pytest.mark.parametrize("seed", range(3))
def test_every_cell_is_the_scene_clearance(lengths: tuple, seed: int) -> None:
    rng = np.random.default_rng(seed)
    arm = PlanarArm(lengths, link_radius=[0.0, 0.3, 0.1][seed])
    scene = _scene(rng, polygons=seed != 1)
    n_cells = 16
    grid = chain_clearance(arm, scene, n_cells)
    assert grid.shape == (n_cells,) * arm.n
    angles = np.arange(n_cells) * (2 * np.pi / n_cells)
    q = np.stack(np.meshgrid(*([angles] * arm.n), indexing="ij"), axis=-1)
    np.testing.assert_allclose(grid, scene.clearance(arm, q), rtol=0, atol=1e-9)


def test_an_unknown_obstacle_makes_every_cell_nan() -> None:
    unknown = Circle.trusted(np.array([np.nan, 1.0]), 1.0, np.zeros(2))
    grid = chain_clearance(PlanarArm((8.0, 6.0, 4.0)), Scene([unknown]), 8)
    assert np.isnan(grid).all()


def test_an_empty_scene_is_clear_everywhere() -> None:
    assert np.all(chain_clearance(PlanarArm((8.0, 6.0, 4.0)), Scene(), 8) == np.inf)


def test_the_compiled_cell_clearance_agrees_with_the_chain_grid() -> None:
    """The kernels' clearance of a configuration (ClearanceKernel's arithmetic) and of a torus
    cell (the chain grid's, evaluated lazily by the grid search) against the chain grid."""
    pytest.importorskip("numba")
    from elastic.planners import grid_astar_kernels, segment_kernels
    from elastic.planners.segments import kernel_geometry

    rng = np.random.default_rng(7)
    arm = PlanarArm((8.0, 6.0, 4.0), link_radius=(0.25, 0.1, 0.3), base=(1.0, -0.5))
    scene = _scene(rng, polygons=True)
    n_cells = 12
    angles = np.arange(n_cells) * (2 * np.pi / n_cells)
    q = np.stack(np.meshgrid(*([angles] * 3), indexing="ij"), axis=-1).reshape(-1, 3)
    geo = kernel_geometry(arm, scene)
    if geo is None:
        pytest.skip("the compiled kernels are switched off")
    grid = chain_clearance(arm, scene, n_cells).ravel()
    np.testing.assert_allclose(segment_kernels.configs_rho(q, geo, 0.0), grid, atol=1e-9)
    u = np.stack((np.cos(angles), np.sin(angles)), axis=-1)
    cells = grid_astar_kernels.cells_rho(np.arange(n_cells**3), 3, u, geo, 0.25)
    np.testing.assert_allclose(cells, grid - 0.25, atol=1e-12)
    discs = Scene([o for o in scene.obstacles if isinstance(o, Circle)])
    exact = grid_astar_kernels.cells_rho(
        np.arange(n_cells**3), 3, u, kernel_geometry(arm, discs), 0.0
    )
    np.testing.assert_array_equal(exact, chain_clearance(arm, discs, n_cells).ravel())
