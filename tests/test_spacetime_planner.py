"""The space-time planner (elastic.spacetime.planner): waiting for a gate, waiting for a disc to
pass, infeasible worlds, the speed limit, joint limits and wrapping; every returned motion is
checked by the independent dense check of tests.spacetime_dense (1 ms samples)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic import Circle, InputError, PlanarArm, Scene
from elastic.spacetime import Margin, SpaceTimePlanner, TimedMotion, certify_continuation
from tests.nan_scene import NaNClearanceSceneDouble
from tests.spacetime_dense import dense_margin

ARM = PlanarArm((10.0, 7.0), link_radius=0.2)


def _verified(result, arm, scene, v, margin=None):
    """The result's motion passes the independent dense check and the speed limit."""
    margin = margin or Margin()
    motion = result.motion
    assert motion is not None, result.reason
    worst, when = dense_margin(arm, scene, motion.times, motion.configs, margin.epsilon,
                               margin.accel, margin.factor_v)  # fmt: skip
    assert worst > 0, f"the dense check finds margin {worst:.4g} at {when:.3f} s"
    steps = np.abs(np.diff(motion.configs, axis=0)).max(axis=1)
    assert np.all(steps <= v * np.diff(motion.times) + 1e-12)
    return motion


def test_the_arm_waits_for_a_gate_and_arrives_soon_after_it_opens() -> None:
    goal, start = np.array([0.8, 0.6]), np.array([0.2, 0.6])
    joints = ARM.fk(goal)
    tip = joints[-1]
    away = (tip - joints[-2]) / np.hypot(*(tip - joints[-2]))  # along link 2, off its end
    u, radius = 5.0, 1.0  # parked on the goal's tip until t = 1 s, then leaving at u
    gate = Circle(tip, radius, path=([1.0, 3.0], [tip, tip + 2.0 * u * away]))
    scene = Scene([gate])
    planner = SpaceTimePlanner(ARM, 1.0, resolution_deg=3.0, horizon=2.0)
    result = planner.search(start, goal, scene)
    assert result.reached_goal and result.reason == "goal"
    motion = _verified(result, ARM, scene, 1.0)
    np.testing.assert_array_equal(motion.end, goal)
    # analytic: link 2's distance to the centre is u (t - 1) (the centre leaves along the link's
    # line), clear of the disc and the margin eps (a known path) after t*
    t_star = 1.0 + (radius + ARM.link_radius + Margin().epsilon) / u
    # the sweep's lattice costs at most a step, and each move needs room for its bubble bound,
    # D_max = sum_k R_k h, which the receding disc opens at speed u
    slack = 2 * planner.dt + float(np.sum(ARM.reach)) * planner.h / u
    assert t_star <= result.arrival_time <= t_star + slack
    assert np.all(motion.at(np.linspace(result.arrival_time, motion.duration, 20)) == goal)
    waited = np.all(np.diff(motion.configs, axis=0) == 0, axis=1)
    assert waited[: int(t_star / planner.dt) - 1].any()  # it held still before the gate opened


def test_a_crossing_disc_is_waited_for() -> None:
    start, goal = np.array([0.0, 0.3]), np.array([1.0, 0.3])
    a = 0.5  # the disc runs parallel to the ray at 0.5 rad, 3 to its left, at 20 units/s
    along, side = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    scene = Scene([Circle(3 * side - 10 * along, 1.5, 20 * along)])
    straight = TimedMotion(np.array([0.0, 1.0]), np.stack((start, goal))).extended(2.0)
    assert dense_margin(ARM, scene, straight.times, straight.configs)[0] < 0  # rushing collides
    planner = SpaceTimePlanner(ARM, 1.0, resolution_deg=3.0, horizon=2.0)
    result = planner.search(start, goal, scene)
    assert result.reached_goal
    _verified(result, ARM, scene, 1.0)
    assert result.arrival_time > 1.0 + planner.dt  # later than the straight line's 1 s


def test_when_nothing_is_feasible_there_is_no_motion() -> None:
    planner = SpaceTimePlanner(ARM, 1.0, resolution_deg=4.0, horizon=1.5)
    # a disc larger than the workspace arriving within the horizon: every state is lost (an ICS)
    flood = Scene([Circle((60.0, 0.0), 30.0, (-40.0, 0.0))])
    result = planner.search([0.0, 0.5], [1.0, 0.5], flood)
    assert result.motion is None and "horizon" in result.reason
    assert planner.plan([0.0, 0.5], [1.0, 0.5], flood) is None
    # a start inside an obstacle
    inside = Scene([Circle(ARM.end_effector([0.0, 0.5]), 1.0)])
    result = planner.search([0.0, 0.5], [1.0, 0.5], inside)
    assert result.motion is None and "start" in result.reason


def test_nan_never_yields_a_motion() -> None:
    planner = SpaceTimePlanner(ARM, 1.0, resolution_deg=6.0, horizon=0.6)
    nan_scene = NaNClearanceSceneDouble([Circle((30.0, 0.0), 1.0)])
    assert planner.plan([0.0, 0.5], [0.3, 0.5], nan_scene) is None
    bad = Circle.trusted(np.array([np.nan, 3.0]), 1.0, np.zeros(2))
    assert planner.plan([0.0, 0.5], [0.3, 0.5], Scene([bad])) is None


def test_unreachable_goal_gives_the_closest_holdable_configuration() -> None:
    planner = SpaceTimePlanner(ARM, 1.0, resolution_deg=4.0, horizon=1.0)
    scene = Scene([Circle((-14.0, 3.0), 1.0, (0.5, 0.0))])
    start, goal = np.array([0.0, 0.0]), np.array([2.5, 0.0])  # 2.5 rad away, 1 s horizon
    result = planner.search(start, goal, scene)
    assert not result.reached_goal and result.reason == "closest"
    motion = _verified(result, ARM, scene, 1.0)
    assert motion.end[0] == pytest.approx(planner.steps * planner.h)  # as far as it could go
    assert certify_continuation(ARM, scene, motion).ok


def test_limits_are_respected_and_unlimited_joints_go_the_short_way_round() -> None:
    limited = PlanarArm((10.0, 7.0), link_radius=0.2, joint_limits=(None, (-0.4, 0.4)))
    planner = SpaceTimePlanner(limited, 1.0, resolution_deg=4.0, horizon=1.0)
    scene = Scene([Circle((0.0, -15.0), 1.0)])
    start, goal = np.array([3.0, 0.3]), np.array([-3.0, -0.3])  # joint 0: 0.28 rad through pi
    result = planner.search(start, goal, scene)
    motion = _verified(result, limited, scene, 1.0)
    assert np.all(limited.within_limits(motion.configs))
    assert motion.end[0] == pytest.approx(3.0 + (2 * math.pi - 6.0)) and motion.end[1] == -0.3
    with pytest.raises(InputError):
        planner.search(start, [0.0, 0.6], scene)  # a goal outside the limits


def test_more_than_three_joints_take_the_line_or_hold() -> None:
    arm = PlanarArm((5.0, 4.0, 3.5, 2.5), link_radius=0.1)
    planner = SpaceTimePlanner(arm, 1.0, resolution_deg=4.0, horizon=1.0)
    start, goal = np.zeros(4), np.array([0.5, 0.2, -0.1, 0.0])
    free = planner.search(start, goal, Scene([]))
    assert free.reason == "goal" and np.allclose(free.motion.end, goal)
    assert free.arrival_time == pytest.approx(0.5)
    _verified(free, arm, Scene([]), 1.0)
    blocked = Scene([Circle(arm.end_effector(goal), 1.0)])
    hold = planner.search(start, goal, blocked)
    assert hold.reason == "hold" and np.all(hold.motion.configs == start)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_joint_speed": 0.0},
        {"max_joint_speed": 1.0, "horizon": -1.0},
        {"max_joint_speed": 1.0, "resolution_deg": 0.1},
        {"max_joint_speed": 1.0, "dt": 0.001},  # less than one cell per step
    ],
)
def test_invalid_planners_raise(kwargs) -> None:
    with pytest.raises(InputError):
        SpaceTimePlanner(ARM, **kwargs)
