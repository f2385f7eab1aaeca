"""Tests of the global planner (elastic.cspace, elastic.grid_search), checked by the oracle."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from bezier.paper import SCENARIOS as PAPER_SCENES
from elastic.arm import PlanarArm
from elastic.certify import certify_path
from elastic.cspace import METHODS, GlobalPlanner, _straight_candidates
from elastic.errors import (
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
    UnreachableError,
)
from elastic.scene import Circle, Polygon, Scene
from elastic.trajectory import Trajectory
from tests.oracle import path_collides


def _nan_scene(blocking: Circle) -> Scene:
    """``blocking`` and an obstacle with a NaN centre (made unchecked, like a broken sensor)."""
    unknown = Circle.trusted(np.array([np.nan, np.nan]), 1.0, np.zeros(2))
    return Scene([unknown, blocking])


def _check_contract(
    planner: GlobalPlanner, scene: Scene, traj: Trajectory, start: np.ndarray, goal: np.ndarray
) -> None:
    q = traj.configs
    assert q.shape[1] == planner.arm.n and len(q) >= 2
    np.testing.assert_array_equal(q[0], start)
    turns = (q[-1] - goal) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    assert np.all(np.abs(np.diff(q, axis=0)) <= np.radians(planner.resolution_deg) + 1e-9)
    assert certify_path(planner.arm, scene, q, margin=planner.margin).ok
    assert not path_collides(planner.arm, scene, q)


@pytest.mark.parametrize("name", sorted(PAPER_SCENES))
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("res", [1.0, 5.0, 20.0])
def test_paper_scenes_every_method(name: str, method: str, res: float) -> None:
    scene = PAPER_SCENES[name]
    planner = GlobalPlanner(ARM, res, method)
    traj = planner.plan(PARK, GOAL, scene)
    _check_contract(planner, scene, traj, PARK, GOAL)


def test_straight_candidates_are_the_four_ways() -> None:
    cand = _straight_candidates(PARK, [GOAL])
    dq = GOAL - PARK
    expected = {(a, b) for a in (dq[0], dq[0] - 2 * np.pi) for b in (dq[1], dq[1] - 2 * np.pi)}
    assert {tuple(np.round(c, 12)) for c in cand} == {tuple(np.round(e, 12)) for e in expected}
    assert np.all(np.diff(np.linalg.norm(cand, axis=1)) >= 0)  # shortest first
    # Every candidate ends at the goal modulo 2 pi.
    end = np.mod(PARK + cand - GOAL + np.pi, 2 * np.pi) - np.pi
    np.testing.assert_allclose(end, 0, atol=1e-12)


def _blocked_scene(seed: int) -> Scene:
    """Discs on the end effector halfway along each of the four straight lines PARK -> GOAL."""
    rng = np.random.default_rng(seed)
    cand = _straight_candidates(PARK, [GOAL])
    frac = rng.uniform(0.4, 0.6, len(cand))
    points = ARM.end_effector(PARK + frac[:, None] * cand)
    return Scene(
        [Circle(p, r) for p, r in zip(points, rng.uniform(0.6, 1.0, len(cand)), strict=True)]
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_finds_path_where_straight_fails(seed: int) -> None:
    scene = _blocked_scene(seed)
    for method in ("straight", "paper"):
        with pytest.raises(PlanningError):
            GlobalPlanner(ARM, 5.0, method).plan(PARK, GOAL, scene)
    for method in ("grid", "auto"):
        planner = GlobalPlanner(ARM, 5.0, method)
        _check_contract(planner, scene, planner.plan(PARK, GOAL, scene), PARK, GOAL)


def test_grid_with_margin_and_link_radius() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.3)
    scene = _blocked_scene(2)
    planner = GlobalPlanner(arm, 5.0, "grid", margin=0.2)
    traj = planner.plan(PARK, GOAL, scene)
    _check_contract(planner, scene, traj, PARK, GOAL)
    assert certify_path(arm, scene, traj.configs).min_clearance > 0.2


@pytest.mark.parametrize("res", [1.0, 20.0])
def test_grid_raises_when_goal_enclosed(res: float) -> None:
    # Two discs straddle link 1 at the goal: link 1 cannot rotate past them, so every free
    # configuration reachable from GOAL has q1 within 0.15 rad of GOAL[0], and PARK is not.
    g1 = GOAL[0]
    scene = Scene(
        [Circle(5 * np.array([np.cos(g1 + s), np.sin(g1 + s)]), 0.5) for s in (-0.15, 0.15)]
    )
    for s in (-0.15, 0.15):  # independent check: link 1 at those angles hits a disc
        assert path_collides(ARM, scene, [[g1 + s, 0.0]])
    for method in ("grid", "auto"):
        with pytest.raises(PlanningError, match="no path at resolution"):
            GlobalPlanner(ARM, res, method).plan(PARK, GOAL, scene)


@pytest.mark.parametrize("method", ["straight", "paper", "grid"])
def test_plan_to_point(method: str) -> None:
    xy = np.array([-9.0, 8.0])
    scene = PAPER_SCENES["2b"]
    planner = GlobalPlanner(ARM, 5.0, method)
    traj = planner.plan_to_point(PARK, xy, scene)
    np.testing.assert_allclose(ARM.end_effector(traj.configs[-1]), xy, atol=1e-9)
    goals = [ARM.ik(xy, e) for e in ("up", "down")]
    assert any(np.allclose(np.cos(traj.configs[-1] - g), 1, atol=1e-12) for g in goals)
    _check_contract(planner, scene, traj, PARK, traj.configs[-1])


def test_plan_to_point_skips_colliding_elbow() -> None:
    xy = np.array([-9.0, 8.0])
    down = ARM.ik(xy, "down")
    elbow = ARM.fk(down)[1]
    scene = Scene([Circle(elbow, 0.5)])  # blocks only the elbow-down solution
    traj = GlobalPlanner(ARM, 5.0, "grid").plan_to_point(PARK, xy, scene)
    assert ARM.elbow_of(traj.configs[-1]) == "up"
    np.testing.assert_allclose(ARM.end_effector(traj.configs[-1]), xy, atol=1e-9)


def test_straight_any_number_of_joints() -> None:
    arm = PlanarArm((5.0, 4.0, 3.0))
    scene = Scene([Circle((0, -10), 1)])
    start, goal = np.array([0.1, 0.2, 0.3]), np.array([1.0, -0.5, 2.0])
    planner = GlobalPlanner(arm, 5.0, "straight")
    _check_contract(planner, scene, planner.plan(start, goal, scene), start, goal)
    with pytest.raises(InputError):
        GlobalPlanner(arm, 5.0, "grid")


def test_start_equal_goal() -> None:
    planner = GlobalPlanner(ARM, 5.0, "grid")
    traj = planner.plan(PARK, PARK + 2 * np.pi, PAPER_SCENES["1a"])
    _check_contract(planner, PAPER_SCENES["1a"], traj, PARK, PARK)


def test_bad_inputs() -> None:
    scene = PAPER_SCENES["2b"]
    planner = GlobalPlanner(ARM)
    for bad in ([0.0], [0.0, np.nan], [[0.0, 1.0]], "ab"):
        with pytest.raises(InputError):
            planner.plan(bad, GOAL, scene)
        with pytest.raises(InputError):
            planner.plan(PARK, bad, scene)
    with pytest.raises(InputError):
        planner.plan(PARK, GOAL, [Circle((0, 0), 1)])  # type: ignore[arg-type]
    with pytest.raises(UnknownOptionError, match="straight"):
        GlobalPlanner(ARM, method="astar")
    for res in (0.0, -5.0, 90.5, np.inf):
        with pytest.raises(InputError):
            GlobalPlanner(ARM, resolution_deg=res)
    GlobalPlanner(ARM, resolution_deg=90.0)
    with pytest.raises(InputError):
        GlobalPlanner(ARM, margin=-1.0)
    with pytest.raises(UnreachableError):
        planner.plan_to_point(PARK, (30.0, 0.0), scene)
    blocker = Scene([Circle(ARM.end_effector(GOAL), 0.5)])
    with pytest.raises(InCollisionError, match=r"goal .* clearance"):
        planner.plan(PARK, GOAL, blocker)
    with pytest.raises(InCollisionError, match=r"start .* clearance"):
        planner.plan(GOAL, PARK, blocker)
    with pytest.raises(InCollisionError):
        planner.plan_to_point(PARK, ARM.end_effector(GOAL), blocker)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("res", [3.0, 90.0])
def test_polygon_scene_every_method(method: str, res: float) -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.2)
    scene = Scene([Polygon([[-12, 9], [-9, 9], [-9, 12], [-12, 12]]), Circle((12, 12), 2)])
    planner = GlobalPlanner(arm, res, method)
    _check_contract(planner, scene, planner.plan(PARK, GOAL, scene), PARK, GOAL)


@pytest.mark.parametrize("method", METHODS)
def test_nan_obstacle_counts_as_collision(method: str) -> None:
    # The case: a NaN obstacle made every clearance NaN and the planner returned a path
    # starting inside a real obstacle (here a disc on the elbow at PARK).
    scene = _nan_scene(Circle(ARM.fk(PARK)[1], 1.0))
    assert path_collides(ARM, Scene([scene.obstacles[1]]), [PARK])
    with pytest.raises(InCollisionError):
        GlobalPlanner(ARM, 5.0, method).plan(PARK, GOAL, scene)
    with pytest.raises(InCollisionError):
        GlobalPlanner(ARM, 5.0, method).plan_to_point(PARK, ARM.end_effector(GOAL), scene)
