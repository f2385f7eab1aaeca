"""The Bezier planner: contract, the paper geometry, failures, the improved variant."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.curve import evaluate
from bezier.paper import ARM, GOAL, PARK, SCENARIOS
from bezier.planner import VARIANTS, BezierPlanner
from bezier.reduction import frame, reduce_obstacles
from elastic.errors import InCollisionError, InputError, PlanningError, UnknownOptionError
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from sim.bench.success import random_query
from tests.oracle import path_collides

TWO_PI = 2 * np.pi


def assert_contract(planner: BezierPlanner, traj: Trajectory, start, goal, scene: Scene) -> None:
    q = traj.configs
    np.testing.assert_array_equal(q[0], start)
    np.testing.assert_array_equal(q[-1], goal)  # the goal as given, not goal + 2 pi k
    assert traj.max_step <= planner.resolution + 1e-12
    assert certify_path(planner.arm, scene, q, margin=planner.margin).ok
    assert not path_collides(planner.arm, scene, q)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("res", [1, 5, 20])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_paper_scenes_satisfy_the_contract(name: str, res: int, variant: str) -> None:
    planner = BezierPlanner(ARM, res, variant)
    plan = planner.plan_detailed(PARK, GOAL, SCENARIOS[name])
    assert plan.space == "workspace" and plan.stage == "paper"
    assert_contract(planner, plan.trajectory, PARK, GOAL, SCENARIOS[name])


@pytest.mark.parametrize("res", [1, 5, 20])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_paper_rows_lie_on_the_bezier_curve(name: str, res: int) -> None:
    plan = BezierPlanner(ARM, res, "paper").plan_detailed(PARK, GOAL, SCENARIOS[name])
    tips = plan.trajectory.end_effector(ARM)
    np.testing.assert_allclose(tips[0], ARM.end_effector(PARK), atol=1e-12)
    np.testing.assert_allclose(tips[-1], ARM.end_effector(GOAL), atol=1e-12)
    np.testing.assert_allclose(tips, evaluate(plan.control, plan.t), atol=1e-9)
    dense = evaluate(plan.control, np.linspace(0, 1, 20001))
    gap = np.linalg.norm(tips[1:-1, None, :] - dense[None], axis=-1).min(axis=1)
    assert gap.max() < 1e-2
    assert np.all(np.diff(plan.t) > 0)


def test_blocked_straight_line_gives_a_bending_curve() -> None:
    scene = SCENARIOS["1b"]
    a, b = ARM.end_effector(PARK), ARM.end_effector(GOAL)
    u, v = frame(a, b)
    assert reduce_obstacles(ARM, scene, PARK, GOAL, u) == (0,)
    plan = BezierPlanner(ARM, 5, "paper").plan_detailed(PARK, GOAL, scene)
    assert plan.obstacles == (0,) and plan.control.shape == (3, 2) and plan.k[0] > 0
    np.testing.assert_allclose(plan.control[1], [-8, 8] + plan.k[0] * (u + v))
    offset = (plan.trajectory.end_effector(ARM) - a) @ v  # toward the origin is positive
    assert offset.max() > 1.0


def test_start_or_goal_in_collision() -> None:
    scene = Scene([Circle(ARM.end_effector(GOAL), 0.5)])
    for variant in VARIANTS:
        with pytest.raises(InCollisionError):
            BezierPlanner(ARM, 5, variant).plan(PARK, GOAL, scene)
        with pytest.raises(InCollisionError):
            BezierPlanner(ARM, 5, variant).plan(GOAL, PARK, scene)


@pytest.mark.parametrize("variant", VARIANTS)
def test_nan_obstacle_counts_as_collision(variant: str) -> None:
    # A NaN obstacle (made unchecked) beside a disc on PARK's elbow: the start is in collision.
    unknown = Circle.trusted(np.array([np.nan, 0.0]), 1.0, np.zeros(2))
    scene = Scene([unknown, Circle(ARM.fk(PARK)[1], 1.0)])
    with pytest.raises(InCollisionError):
        BezierPlanner(ARM, 5, variant).plan(PARK, GOAL, scene)
    with pytest.raises(InCollisionError):
        BezierPlanner(ARM, 5, variant).plan(GOAL, PARK, scene)


def test_bad_input() -> None:
    p = BezierPlanner(ARM)
    with pytest.raises(InputError):
        p.plan([np.nan, 0.0], GOAL, Scene())
    with pytest.raises(InputError):
        p.plan(PARK, [1.0, 2.0, 3.0], Scene())
    with pytest.raises(InputError):
        p.plan(PARK, GOAL, [Circle((0, 0), 1)])  # type: ignore[arg-type]
    with pytest.raises(UnknownOptionError, match="paper, improved"):
        BezierPlanner(ARM, variant="fancy")
    for bad in (0.0, -1.0, 180.0, np.nan):
        with pytest.raises(InputError):
            BezierPlanner(ARM, resolution_deg=bad)
    with pytest.raises(InputError):
        BezierPlanner(ARM, margin=-0.1)
    with pytest.raises(InputError):
        BezierPlanner((10.0, 7.0))  # type: ignore[arg-type]


def test_curve_leaving_the_workspace_is_a_planning_error() -> None:
    # The chord from (0.5, 10) to (0.5, -10) crosses the unreachable disc r < 3 at the base.
    start = ARM.ik([0.5, 10.0], "up")
    goal = ARM.ik([0.5, -10.0], "up")
    with pytest.raises(PlanningError, match="annulus"):
        BezierPlanner(ARM, 5, "paper").plan(start, goal, Scene())
    planner = BezierPlanner(ARM, 5, "improved")
    assert_contract(planner, planner.plan(start, goal, Scene()), start, goal, Scene())


def test_different_elbow_branches() -> None:
    start = np.array([0.3, -0.8])  # elbow down
    with pytest.raises(PlanningError, match="elbow"):
        BezierPlanner(ARM, 5, "paper").plan(start, GOAL, SCENARIOS["2b"])
    planner = BezierPlanner(ARM, 5, "improved")
    plan = planner.plan_detailed(start, GOAL, SCENARIOS["2b"])
    assert plan.space == "joint"
    assert_contract(planner, plan.trajectory, start, GOAL, SCENARIOS["2b"])


def test_goal_a_turn_away_is_reached_as_given_with_margin() -> None:
    # Before: the plan ended at GOAL, a turn of the elbow short of the goal asked for.
    planner = BezierPlanner(ARM, 4, "improved", margin=0.2)
    goal = GOAL + TWO_PI * np.array([0.0, -1.0])
    plan = planner.plan_detailed(PARK, goal, SCENARIOS["1b"])
    assert plan.space == "joint"  # no end-effector curve turns the elbow a full turn
    assert_contract(planner, plan.trajectory, PARK, goal, SCENARIOS["1b"])
    assert certify_path(ARM, SCENARIOS["1b"], plan.trajectory.configs, margin=0.2).ok


def test_workspace_curves_end_at_the_goal_not_a_turn_past_it() -> None:
    # GOAL's first joint a turn back: the workspace curve from PARK reaches GOAL's end effector
    # with joint 1 at GOAL[0], a turn away from the goal as given, so the joint fallback serves.
    goal = GOAL - np.array([TWO_PI, 0.0])
    planner = BezierPlanner(ARM, 5, "improved")
    plan = planner.plan_detailed(PARK, goal, SCENARIOS["2a"])
    assert plan.space == "joint"
    assert_contract(planner, plan.trajectory, PARK, goal, SCENARIOS["2a"])
    with pytest.raises(PlanningError, match="turn"):
        BezierPlanner(ARM, 5, "paper").plan(PARK, goal, SCENARIOS["2a"])


def test_start_equal_to_goal() -> None:
    traj = BezierPlanner(ARM).plan(PARK, PARK, Scene())
    np.testing.assert_array_equal(traj.configs, [PARK])
    # A full turn of both joints is a motion, not a standstill.
    planner = BezierPlanner(ARM)
    traj = planner.plan(PARK, PARK + TWO_PI, Scene())
    assert_contract(planner, traj, PARK, PARK + TWO_PI, Scene())


def test_improved_succeeds_at_least_as_often_as_paper() -> None:
    rng = np.random.default_rng(11)
    paper, improved = BezierPlanner(ARM, 5, "paper"), BezierPlanner(ARM, 5, "improved")
    wins = {"paper": 0, "improved": 0}
    for i in range(40):
        start, goal, scene = random_query(rng, ARM, paper_pair=i % 2 == 0)
        ok = {}
        for name, planner in (("paper", paper), ("improved", improved)):
            try:
                traj = planner.plan(start, goal, scene)
            except PlanningError:
                ok[name] = False
                continue
            ok[name] = True
            assert_contract(planner, traj, start, goal, scene)
        assert ok["improved"] or not ok["paper"]  # a superset, scene by scene
        wins["paper"] += ok["paper"]
        wins["improved"] += ok["improved"]
    assert wins["improved"] > wins["paper"]


def test_fast_clearance_matches_scene_distances() -> None:
    from sim.bench.success import random_obstacle

    rng = np.random.default_rng(5)
    for arm in (ARM, type(ARM)((10.0, 7.0), 0.3)):
        for _ in range(10):
            scene = Scene(random_obstacle(rng, arm) for _ in range(5))
            q = rng.uniform(-4, 4, (300, 2))
            ref = scene.distances(arm, q).distance.min(axis=-2)  # (300, M)
            np.testing.assert_allclose(scene.kernel(arm).per_obstacle(q), ref, atol=1e-9)
            pruned = scene.kernel(arm).per_obstacle(q, exact_below=0.5)
            close = ref <= 0.5
            np.testing.assert_allclose(pruned[close], ref[close], atol=1e-9)
            assert np.all(pruned[~close] > 0.5) and np.all(pruned <= ref + 1e-9)
