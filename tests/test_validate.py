"""The shared input checks: one resolution range and one joint-angle bound for every planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bezier import BezierPlanner
from bezier.paper import ARM, GOAL, PARK, SCENARIOS
from elastic import (
    MAX_JOINT_ANGLE,
    MAX_JOINT_TRAVEL,
    RESOLUTION_DEG_RANGE,
    GlobalPlanner,
    InputError,
    Scene,
)
from elastic.planners import cspace_grid
from elastic.validate import check_resolution_deg, planner_endpoints

LO, HI = RESOLUTION_DEG_RANGE
PLANNERS = [
    lambda res: GlobalPlanner(ARM, res),
    lambda res: GlobalPlanner(ARM, res, "straight"),
    lambda res: BezierPlanner(ARM, res),
    lambda res: cspace_grid(ARM, Scene(), res),
]


@pytest.mark.parametrize("make", PLANNERS, ids=["global", "straight", "bezier", "grid"])
def test_every_planner_takes_the_one_resolution_range(make) -> None:
    # The case: 1e-9 deg was accepted and allocated (or hung) at the first plan.
    for bad in (1e-9, LO * 0.99, HI * 1.01, 0.0, -1.0, math.nan, math.inf, "fine"):
        with pytest.raises(InputError, match="resolution_deg"):
            make(bad)
    for good in (LO, HI, 5):
        make(good)


def test_the_range_is_what_the_planners_could_honour() -> None:
    assert RESOLUTION_DEG_RANGE == (0.5, 90.0)
    assert round(360 / HI) >= 4  # the grid keeps four cells per joint
    assert check_resolution_deg(np.float32(5.0)) == 5.0 and type(check_resolution_deg(5)) is float


@pytest.mark.parametrize(
    "start",
    [[1e17, 0.5], [1e16, 0.5], [0.5, -2 * MAX_JOINT_ANGLE]],
    ids=["1e17", "1e16", "negative"],
)
def test_huge_joint_angles_raise_instead_of_hanging(start: list[float]) -> None:
    # The cases: BezierPlanner hung with growing memory from 1e17 rad, GlobalPlanner
    # returned paths that missed the goal from 1e16 rad.
    for planner in (BezierPlanner(ARM), GlobalPlanner(ARM), GlobalPlanner(ARM, 5, "grid")):
        with pytest.raises(InputError, match="joint angles"):
            planner.plan(start, GOAL, SCENARIOS["1b"])
        with pytest.raises(InputError, match="joint angles"):
            planner.plan(PARK, start, SCENARIOS["1b"])
    with pytest.raises(InputError, match="joint angles"):
        GlobalPlanner(ARM).plan_to_point(start, ARM.end_effector(GOAL), SCENARIOS["1b"])


def test_joint_travel_is_bounded() -> None:
    near = PARK + np.array([MAX_JOINT_TRAVEL - 0.1, 0.0])
    far = PARK + np.array([MAX_JOINT_TRAVEL + 0.1, 0.0])
    for planner in (GlobalPlanner(ARM, 5, "straight"), GlobalPlanner(ARM, 5, "grid")):
        traj = planner.plan(PARK, near, Scene())
        np.testing.assert_array_equal(traj.configs[[0, -1]], [PARK, near])
        with pytest.raises(InputError, match="turn"):
            planner.plan(PARK, far, Scene())
    with pytest.raises(InputError, match="turn"):
        BezierPlanner(ARM).plan(PARK, far, Scene())


def test_planner_endpoints_known_answers() -> None:
    q0, q1 = planner_endpoints([0.1, 0.2], (0.3, 0.4), 2)
    assert q0.dtype == q1.dtype == np.float64
    np.testing.assert_array_equal(np.stack((q0, q1)), [[0.1, 0.2], [0.3, 0.4]])
    big = MAX_JOINT_ANGLE - 1.0
    planner_endpoints([big, 0.0], [big - MAX_JOINT_TRAVEL, 0.0], 2)  # at the bounds: accepted
    for bad in ([0.0], [0.0, math.nan], [[0.0, 1.0]], "ab"):
        with pytest.raises(InputError):
            planner_endpoints(bad, [0.0, 0.0], 2)
