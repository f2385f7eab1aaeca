"""The compiled A* grid search on the paper's 2-link arm against the numpy reference
(chain_clearance + the label-correcting search) and the closed-form grid of cspace_grid.

Both paths run in every test run that has numba (the ``fast`` extra, which ``test`` includes):
the reference by :func:`elastic.jit.reference_only`. The A* path must search the same graph:
the same vertex clearances and edge verdicts, and a grid path of the same length (the shortest,
checked against scipy's Dijkstra on the brute-force graph in tests/test_grid_nd.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from bezier.paper import SCENARIOS as PAPER_SCENES
from elastic import jit
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners import grid_astar
from elastic.planners.cspace_chain import chain_clearance
from elastic.planners.cspace_grid import cspace_grid
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.grid_search import reference_search
from elastic.planners.segments import SegmentChecker, segments_free, shortcut
from tests.oracle import path_collides

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _length(rows: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(rows, axis=0), axis=1).sum())


def _random_scene(seed: int, count: int, polygons: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    obstacles: list[Circle | Polygon] = []
    while len(obstacles) < count + polygons:
        c = rng.uniform(-16, 16, 2)
        if not 3.0 < np.hypot(*c) < 17.0:
            continue
        if len(obstacles) < count:
            obstacles.append(Circle(c, float(rng.uniform(0.5, 2.0))))
        else:
            angles = np.sort(rng.uniform(0, 2 * np.pi, 3)) + np.array([0.0, 0.5, 1.0])
            r = rng.uniform(0.8, 2.0)
            obstacles.append(Polygon(c + r * np.stack((np.cos(angles), np.sin(angles)), -1)))
    return Scene(obstacles)


def _cases() -> list[tuple[str, Scene, float, float, np.ndarray, np.ndarray]]:
    cases = [("1b", PAPER_SCENES["1b"], res, 0.0, PARK, GOAL) for res in (1.0, 2.0, 5.0)]
    arm = ARM
    for seed in range(16):
        scene = _random_scene(seed, 1 + seed % 5, polygons=(seed % 4) // 2 * (1 + seed % 3))
        rng = np.random.default_rng(100 + seed)
        ends = []
        while len(ends) < 2:
            q = rng.uniform(-np.pi, np.pi, 2)
            if scene.clearance(arm, q) > 0.3:
                ends.append(q)
        cases.append((f"seed{seed}", scene, (3.0, 4.0, 5.0)[seed % 3], 0.1 * (seed % 2), *ends))
    return cases


CASES = _cases()


@pytest.mark.parametrize(("name", "scene", "res", "margin", "start", "goal"), CASES)
def test_astar_finds_a_path_as_short_as_the_reference(name, scene, res, margin, start, goal):
    """Same graph: both fail, or both find grid paths of the same length (ties may differ)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    try:
        with jit.reference_only():
            ref, _ = reference_search(ARM, scene, start, [goal], margin, res)
    except PlanningError:
        with pytest.raises(PlanningError):
            grid_astar.astar_search(ARM, scene, start, [goal], margin, res)
        return
    rows, g = grid_astar.astar_search(ARM, scene, start, [goal], margin, res)
    assert g == 0
    assert np.array_equal(rows[0], start) and np.array_equal(rows[-1], goal)
    assert _length(rows) == pytest.approx(_length(ref), rel=1e-9, abs=1e-12)
    assert not path_collides(ARM, scene, rows)


@pytest.mark.parametrize("polygons", [0, 3])
def test_astar_vertex_clearance_is_the_grids(polygons):
    """The kernel's lazily computed cell clearance equals cspace_grid's closed form, cell for
    cell, to rounding, and the reference's chain grid exactly for discs (the same operations;
    polygons: the same distance by separating axes, to rounding)."""
    from elastic.planners import grid_astar_kernels as k

    scene = _random_scene(3, 4, polygons)
    assert scene.has_polygons == bool(polygons)
    geo = SegmentChecker(ARM, scene, 0.0).geo
    for res, margin in ((1.0, 0.0), (5.0, 0.25)):
        cs = cspace_grid(ARM, scene, res, margin=margin, with_clearance=True)
        n = len(cs.angles)
        u = np.stack((np.cos(cs.angles), np.sin(cs.angles)), axis=-1)
        rho = k.cells_rho(np.arange(n * n), 2, u, geo, margin)
        np.testing.assert_allclose(rho, (cs.clearance - margin).ravel(), rtol=0, atol=1e-12)
        chain = (chain_clearance(ARM, scene, n) - margin).ravel()
        if polygons:
            np.testing.assert_allclose(rho, chain, rtol=0, atol=1e-12)
        else:
            np.testing.assert_array_equal(rho, chain)


@pytest.mark.parametrize("polygons", [0, 3])
def test_astar_segments_free_agrees_with_the_reference(polygons):
    """Same verdict as segments.segments_free on random segments, near obstacles too."""
    scene = _random_scene(5, 5, polygons)
    rng = np.random.default_rng(7)
    qa = rng.uniform(-np.pi, np.pi, (400, 2))
    qb = qa + rng.normal(0.0, 0.15, (400, 2))
    kernel = scene.kernel(ARM)
    for margin in (0.0, 0.2):
        check = SegmentChecker(ARM, scene, margin)
        assert check.geo is not None
        ra, rb = kernel.clearance(qa) - margin, kernel.clearance(qb) - margin
        np.testing.assert_array_equal(check.rho(qa), ra)  # ClearanceKernel's arithmetic
        ref = segments_free(kernel.clearance, ARM.reach, qa, qb, ra, rb, margin, 6)
        fast = check.free(qa, qb, ra, rb, 6)
        assert np.array_equal(ref, fast)
        assert 0 < ref.sum() < len(ref)  # both verdicts occur


def test_astar_shortcut_agrees_with_the_reference():
    scene = PAPER_SCENES["1b"]
    with jit.reference_only():
        rows, _ = reference_search(ARM, scene, np.array(PARK), [np.array(GOAL)], 0.0, 2.0)
        check = SegmentChecker(ARM, scene, 0.0)
        assert check.geo is None
        ref = shortcut(check, rows)
    fast = shortcut(SegmentChecker(ARM, scene, 0.0), rows)
    assert np.array_equal(ref, fast)
    assert len(fast) < len(rows)


@pytest.mark.parametrize("res", [1.0, 5.0])
def test_global_planner_on_1b_is_certified_on_both_paths(res):
    """The default planner's plan on 1b: certified by the oracle on the compiled and the numpy
    path, ends exactly at the goal, and neither is longer than the shortest grid path (of the
    same length on both paths; their shortcuts may differ with the tie they start from)."""
    scene = PAPER_SCENES["1b"]
    start, goal = np.array(PARK), np.array(GOAL)
    fast = GlobalPlanner(ARM, res).plan(PARK, GOAL, scene)
    grid = _length(grid_astar.astar_search(ARM, scene, start, [goal], 0.0, res)[0])
    with jit.reference_only():
        assert not jit.compiled()
        ref = GlobalPlanner(ARM, res).plan(PARK, GOAL, scene)
        ref_grid = _length(reference_search(ARM, scene, start, [goal], 0.0, res)[0])
    assert ref_grid == pytest.approx(grid, rel=1e-9)
    for traj in (fast, ref):
        assert np.array_equal(traj.end, GOAL)
        assert not path_collides(ARM, scene, traj.configs)
        assert _length(traj.configs) <= grid + 1e-9


def test_wrap_goals_reach_the_same_length():
    """Four goals around the torus (wrap=True): the nearest reachable one, as Dijkstra's."""
    scene = PAPER_SCENES["1b"]
    planner = GlobalPlanner(ARM, 5.0, method="grid", wrap=True)
    fast = planner.plan(PARK, GOAL, scene)
    with jit.reference_only():
        ref = planner.plan(PARK, GOAL, scene)
    assert np.allclose(fast.end, ref.end)
    assert not path_collides(ARM, scene, fast.configs)


@pytest.mark.parametrize("res", [1.0, 20.0])
def test_enclosed_goal_fails_on_both_paths(res):
    """Two discs straddle link 1 at the goal (as tests/test_cspace.py): no path on either path;
    the compiled search explores the whole reachable component before it says so."""
    g1 = GOAL[0]
    scene = Scene(
        [Circle(5 * np.array([np.cos(g1 + s), np.sin(g1 + s)]), 0.5) for s in (-0.15, 0.15)]
    )
    assert grid_astar.applies(ARM, scene)
    with pytest.raises(PlanningError, match="no path at resolution"):
        GlobalPlanner(ARM, res, "grid").plan(PARK, GOAL, scene)
    with jit.reference_only(), pytest.raises(PlanningError, match="no path at resolution"):
        GlobalPlanner(ARM, res, "grid").plan(PARK, GOAL, scene)


def test_non_finite_scenes_and_other_arms_take_the_reference_path():
    nan = Scene([Circle.trusted(np.array([np.nan, 8.0]), 1.0, np.zeros(2))])
    assert not grid_astar.applies(ARM, nan)
    assert not grid_astar.applies(PlanarArm((5.0, 4.0, 3.0, 2.0)), PAPER_SCENES["1b"])
    own = PlanarArm((5.0, 4.0, 3.0), self_collision=True)
    assert not grid_astar.applies(own, PAPER_SCENES["1b"])
    three = PlanarArm((5.0, 4.0, 3.0), link_radius=(0.1, 0.2, 0.3), base=(1.0, -1.0))
    assert grid_astar.applies(three, PAPER_SCENES["1b"]) == jit.compiled()
    polygon = Scene([Polygon([(-9, 7), (-7, 7), (-7, 9), (-9, 9)])])
    assert grid_astar.applies(ARM, polygon) == grid_astar.applies(ARM, PAPER_SCENES["1b"])
    assert grid_astar.applies(ARM, PAPER_SCENES["1b"]) == jit.compiled()


def test_reused_scratch_gives_the_same_paths_after_the_stamps_wrap():
    """The search arrays are reused between searches, stamped per search (uint8 stamps, cleared
    when they wrap after 126 searches): alternating queries keep their own paths."""
    start, goal = np.array(PARK), np.array(GOAL)
    queries = [(PAPER_SCENES[name], res) for name, res in (("1b", 10.0), ("2b", 4.0))]
    first = [grid_astar.astar_search(ARM, s, start, [goal], 0.0, r)[0] for s, r in queries]
    for _ in range(70):  # 140 more searches
        for (scene, res), rows in zip(queries, first, strict=True):
            np.testing.assert_array_equal(
                grid_astar.astar_search(ARM, scene, start, [goal], 0.0, res)[0], rows
            )
