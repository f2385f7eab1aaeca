"""Tests of the global planner (elastic.planners.global_planner, elastic.planners.grid_search),
checked by the oracle."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from bezier.paper import SCENARIOS as PAPER_SCENES
from elastic.errors import (
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
    UnreachableError,
)
from elastic.geometry.angles import wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import METHODS, GlobalPlanner, four_ways
from elastic.planners.trajectory import Trajectory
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
    np.testing.assert_array_equal(q[-1], goal)  # the goal as given, not goal + 2 pi k
    assert np.all(np.abs(np.diff(q, axis=0)) <= np.radians(planner.resolution_deg) + 1e-9)
    assert certify_path(planner.arm, scene, q, margin=planner.margin).ok
    assert not path_collides(planner.arm, scene, q)


@pytest.mark.parametrize("name", sorted(PAPER_SCENES))
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("res", [1.0, 5.0, 20.0])
def test_paper_scenes_every_method(name: str, method: str, res: float) -> None:
    _plan_or_blocked(GlobalPlanner(ARM, res, method), PAPER_SCENES[name], PARK, GOAL)


def test_the_straight_methods_fail_on_1b() -> None:
    # Scene 1b's disc is on the straight line PARK -> GOAL; the paper's other ways around the
    # torus end at GOAL plus a turn, so only the grid search reaches GOAL as given.
    scene = PAPER_SCENES["1b"]
    assert path_collides(ARM, scene, [PARK, GOAL])
    for method in ("straight", "paper"):
        with pytest.raises(PlanningError, match="straight"):
            GlobalPlanner(ARM, 5.0, method).plan(PARK, GOAL, scene)


def _plan_or_blocked(planner: GlobalPlanner, scene: Scene, start: np.ndarray, goal: np.ndarray):
    """The planner's contract; the incomplete methods may fail only where the oracle finds the
    straight line from start to goal colliding (the paper's three other ways around the torus
    end a full turn away from the goal as given)."""
    straight_free = not path_collides(planner.arm, scene, [start, goal])
    if planner.method in ("straight", "paper") and not straight_free:
        with pytest.raises(PlanningError, match="straight"):
            planner.plan(start, goal, scene)
        return
    _check_contract(planner, scene, planner.plan(start, goal, scene), start, goal)


def _readme_fallback_query() -> tuple[np.ndarray, Scene]:
    """Where the README's example asked its fallback for a plan: the disc blocks the short way."""
    start = np.array([1.95779118, 2.35620431])
    return start, Scene([Circle((-8.0, 4.7), 1.0, (0.0, -1.0))])


@pytest.mark.parametrize("method", ["auto", "grid"])
def test_the_readme_fallback_ends_at_the_goal_as_given(method: str) -> None:
    # Before: the straight line the long way round the elbow, ending at GOAL + (0, 2 pi) after
    # turning the elbow 5.5 rad.
    start, scene = _readme_fallback_query()
    planner = GlobalPlanner(ARM, 5.0, method)
    traj = planner.plan(start, GOAL, scene)
    _check_contract(planner, scene, traj, start, GOAL)
    assert np.max(np.abs(np.diff(traj.configs[:, 1]))) > 0  # the elbow moves...
    assert np.ptp(traj.configs[:, 1]) < 2 * np.pi  # ...but never a full turn


def test_a_goal_a_turn_away_is_reached_as_given() -> None:
    goal = GOAL + np.array([2 * np.pi, 0.0])
    for method, scene in (("straight", Scene()), ("grid", PAPER_SCENES["2b"])):
        planner = GlobalPlanner(ARM, 5.0, method)
        traj = planner.plan(PARK, goal, scene)
        _check_contract(planner, scene, traj, PARK, goal)
        assert traj.configs[:, 0].max() - PARK[0] >= 2 * np.pi  # joint 1 turned a full turn


def test_four_ways_around_the_torus() -> None:
    cand = four_ways(PARK, GOAL) - PARK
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
    cand = four_ways(PARK, GOAL) - PARK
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


@pytest.mark.parametrize("method", ["straight", "grid"])
def test_plan_to_point_takes_the_shortest_way_where_free(method: str) -> None:
    # A point goal leaves the turn free: the nearest image of an elbow solution when its way is
    # free, another way round only when that one is blocked.
    xy = ARM.end_effector([-2.5, 0.3])
    traj = GlobalPlanner(ARM, 5.0, method).plan_to_point(PARK, xy, Scene())
    moved = traj.configs[-1] - PARK
    np.testing.assert_allclose(moved, wrap_angle(moved), atol=1e-12)  # at most half a turn
    scene = _blocked_scene(0)  # every straight way to GOAL blocked halfway
    traj = GlobalPlanner(ARM, 5.0, "grid").plan_to_point(PARK, ARM.end_effector(GOAL), scene)
    _check_contract(GlobalPlanner(ARM, 5.0, "grid"), scene, traj, PARK, traj.configs[-1])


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
    with pytest.raises(InputError, match="paper"):
        GlobalPlanner(arm, 5.0, "paper")
    with pytest.raises(InputError, match="up to 3 links"):
        GlobalPlanner(PlanarArm((5.0, 4.0, 3.0, 2.0)), 5.0, "grid")


def test_start_equal_goal() -> None:
    for method in METHODS:
        traj = GlobalPlanner(ARM, 5.0, method).plan(PARK, PARK, PAPER_SCENES["1a"])
        np.testing.assert_array_equal(traj.configs, [PARK, PARK])
    # The same configuration a full turn of each joint away is a full turn of motion.
    planner = GlobalPlanner(ARM, 5.0, "grid")
    traj = planner.plan(PARK, PARK + 2 * np.pi, PAPER_SCENES["1a"])
    _check_contract(planner, PAPER_SCENES["1a"], traj, PARK, PARK + 2 * np.pi)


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
    _plan_or_blocked(GlobalPlanner(arm, res, method), scene, PARK, GOAL)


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


def test_wrap_lets_the_paper_method_go_around_the_torus_on_1b():
    """Scene 1b blocks the straight line to the goal as given; on the torus (wrap=True) one of
    the four ways around is free, as in the paper, and the plan ends at the goal plus turns."""
    scene = PAPER_SCENES["1b"]
    with pytest.raises(PlanningError):
        GlobalPlanner(ARM, 1.0, method="paper").plan(PARK, GOAL, scene)
    traj = GlobalPlanner(ARM, 1.0, method="paper", wrap=True).plan(PARK, GOAL, scene)
    turns = (traj.end - GOAL) / (2 * np.pi)
    assert np.allclose(turns, np.round(turns)) and np.any(np.round(turns) != 0)
    assert np.array_equal(traj.start, PARK)
    assert not path_collides(ARM, scene, traj.configs)
