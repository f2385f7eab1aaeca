"""Tests of elastic.planners.ompl_planner: the planner contract, checked against the dense
oracle."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("ompl")

from bezier.paper import ARM, GOAL, PARK
from elastic.errors import InCollisionError, InputError, PlanningError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import certify_path
from elastic.planners.ompl_planner import (
    DISCRETE_ONLY,
    PLANNERS,
    OmplPlanner,
    OmplUnavailableError,
)
from tests.oracle import path_collides
from tests.test_cspace import _readme_fallback_query

# Blocks the straight joint-space path from PARK to GOAL (its midpoint's links pass near here).
BLOCKING = Scene([Circle((-9.0, 9.5), 1.0), Circle((-13.0, 13.0), 1.0)])


def _check_contract(traj, start, goal, scene, res_deg, arm=ARM):
    q = traj.configs
    np.testing.assert_array_equal(q[0], start)
    np.testing.assert_array_equal(q[-1], goal)  # the goal as given, not goal + 2 pi k
    assert np.max(np.abs(np.diff(q, axis=0))) <= math.radians(res_deg) * (1 + 1e-9)
    assert certify_path(arm, scene, q).ok
    assert not path_collides(arm, scene, q)


@pytest.mark.parametrize("motion_check", ["discrete", "certified"])
def test_plan_satisfies_contract_around_obstacles(motion_check):
    # The straight path collides, so the planner must really go around.
    straight = np.linspace(PARK, GOAL, 200)
    assert path_collides(ARM, BLOCKING, straight)
    planner = OmplPlanner(ARM, 2.0, time_limit=2.0, seed=7, motion_check=motion_check)
    traj = planner.plan(PARK, GOAL, BLOCKING)
    _check_contract(traj, PARK, GOAL, BLOCKING, 2.0)


@pytest.mark.parametrize("motion_check", ["discrete", "certified"])
def test_plan_among_polygons_with_thick_links(motion_check):
    arm = PlanarArm((10.0, 7.0), link_radius=0.4)
    wedge = Polygon([(-11.0, 8.0), (-7.5, 9.0), (-9.5, 11.5)])  # across the straight path
    scene = Scene([wedge, Polygon([(-14, 12), (-12, 12), (-13, 14.5)]), Circle((2.0, 14.0), 1.0)])
    assert path_collides(arm, scene, np.linspace(PARK, GOAL, 200))
    planner = OmplPlanner(arm, 2.0, time_limit=2.0, seed=5, motion_check=motion_check)
    _check_contract(planner.plan(PARK, GOAL, scene), PARK, GOAL, scene, 2.0, arm)


@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_satisfies_the_contract(name):
    check = "discrete" if name in DISCRETE_ONLY else "certified"
    planner = OmplPlanner(ARM, 3.0, planner=name, time_limit=5.0, seed=1, motion_check=check)
    _check_contract(planner.plan(PARK, GOAL, BLOCKING), PARK, GOAL, BLOCKING, 3.0)


@pytest.mark.parametrize("motion_check", ["discrete", "certified"])
def test_states_are_checked_in_closed_form_not_by_the_batched_kernel(monkeypatch, motion_check):
    # The batched kernel costs ~15 us a call whatever its size; OMPL checks one state at a time.
    # Only the planner's own start/goal check and the final certify_path may call it.
    calls = []
    real = ClearanceKernel.clearance

    def counting(self, q, *args, **kwargs):
        calls.append(np.shape(q))
        return real(self, q, *args, **kwargs)

    monkeypatch.setattr(ClearanceKernel, "clearance", counting)
    OmplPlanner(ARM, 2.0, seed=7, motion_check=motion_check).plan(PARK, GOAL, BLOCKING)
    single = [shape for shape in calls if shape == (ARM.n,)]
    assert single == []  # before: one call per state OMPL checked (hundreds)
    assert len(calls) < 15  # start and goal, the certificate's rows and bisection levels


def test_unwrapped_start_and_goal_kept_as_given():
    start = PARK + np.array([2 * math.pi, -2 * math.pi])
    goal = GOAL + np.array([-2 * math.pi, 0.0])
    traj = OmplPlanner(ARM, 5.0, seed=1).plan(start, goal, Scene([Circle((-13.0, 13.0), 1.0)]))
    _check_contract(traj, start, goal, Scene([Circle((-13.0, 13.0), 1.0)]), 5.0)


def test_seed_makes_plans_deterministic():
    a = OmplPlanner(ARM, 5.0, seed=3, motion_check="certified").plan(PARK, GOAL, BLOCKING)
    b = OmplPlanner(ARM, 5.0, seed=3, motion_check="certified").plan(PARK, GOAL, BLOCKING)
    np.testing.assert_array_equal(a.configs, b.configs)


def test_enclosed_goal_raises_planning_error():
    # Discs flanking both links of the straight-out arm (q = 0) confine it to a small free cell:
    # rotating joint 1 hits the discs at (8, +-1), rotating joint 2 those at (14, +-1).
    cage = Scene([Circle((x, y), 0.5) for x in (8.0, 14.0) for y in (-1.0, 1.0)])
    goal = np.zeros(2)
    assert cage.clearance(ARM, goal) > 0 and cage.clearance(ARM, PARK) > 0
    for dq in ([0.1, 0.0], [-0.1, 0.0], [0.0, 0.3], [0.0, -0.3], [0.1, -0.1], [-0.1, 0.1]):
        assert path_collides(ARM, cage, np.array([goal, goal + np.array(dq)]))
    planner = OmplPlanner(ARM, 5.0, time_limit=0.1, seed=2)
    with pytest.raises(PlanningError, match="no exact solution"):
        planner.plan(PARK, goal, cage)


def test_start_in_collision_raises():
    scene = Scene([Circle((0.0, 5.0), 1.0)])
    with pytest.raises(InCollisionError):
        OmplPlanner(ARM, 5.0).plan(PARK, GOAL, scene)


def test_nan_obstacle_counts_as_collision():
    unknown = Circle.trusted(np.array([np.nan, np.nan]), 1.0, np.zeros(2))
    scene = Scene([unknown, Circle(ARM.fk(PARK)[1], 1.0)])
    with pytest.raises(InCollisionError):
        OmplPlanner(ARM, 5.0, seed=0).plan(PARK, GOAL, scene)


def test_the_readme_fallback_ends_at_the_goal_as_given():
    start, scene = _readme_fallback_query()
    traj = OmplPlanner(ARM, 5.0, seed=4, motion_check="certified").plan(start, GOAL, scene)
    _check_contract(traj, start, GOAL, scene, 5.0)


def test_bad_arguments_raise_typed_errors():
    with pytest.raises(UnknownOptionError, match="RRTConnect"):
        OmplPlanner(ARM, planner="Nope")
    with pytest.raises(UnknownOptionError, match="certified"):
        OmplPlanner(ARM, motion_check="exact")
    for name in DISCRETE_ONLY:
        with pytest.raises(InputError, match="motion_check='discrete'"):
            OmplPlanner(ARM, planner=name)
    bad_res = [{"resolution_deg": r} for r in (0.0, 1e-9, 0.49, 90.5, 200.0)]
    for kwargs in (*bad_res, {"time_limit": -1.0}):
        with pytest.raises(InputError):
            OmplPlanner(ARM, **kwargs)
    with pytest.raises(InputError, match="seed"):
        OmplPlanner(ARM, seed=-1)
    with pytest.raises(InputError, match="shape"):
        OmplPlanner(ARM).plan([0.0], GOAL, Scene())
    for huge in ([1e17, 0.5], [1e16, 0.5]):  # before: paths that missed the goal
        with pytest.raises(InputError, match="joint angles"):
            OmplPlanner(ARM).plan(huge, GOAL, Scene())


def test_missing_ompl_raises_import_error_naming_the_extra(monkeypatch):
    for name in ("ompl", "ompl.base", "ompl.geometric", "ompl.util"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ImportError, match=r"pip install \.\[bench\]") as info:
        OmplPlanner(ARM)
    assert isinstance(info.value, OmplUnavailableError)


def test_n_links_with_limits_stay_in_the_interval() -> None:
    from tests.limited_arm import limited_arm

    limits = [(-1.0, 1.5), None, (-2.0, 0.5), None, (0.0, 2.0)]
    arm = limited_arm((5.0, 4.0, 4.0, 3.0, 2.0), limits, link_radius=0.3)
    scene = Scene([Circle((9.0, 6.0), 2.0), Circle((-4.0, 10.0), 2.0)])
    start = np.array([-0.9, 0.5, -1.9, 0.2, 0.1])
    goal = np.array([1.4, -0.5, 0.4, -0.2, 1.9])
    q = OmplPlanner(arm, 5.0, seed=2, time_limit=5.0).plan(start, goal, scene).configs
    np.testing.assert_array_equal(q[[0, -1]], [start, goal])
    for k, lim in enumerate(limits):
        if lim is not None:
            assert np.all(q[:, k] >= lim[0]) and np.all(q[:, k] <= lim[1])
    assert not path_collides(arm, scene, q)
    with pytest.raises(InputError, match="limits"):
        OmplPlanner(arm, 5.0).plan(np.array([2.0, 0, 0, 0, 0.5]), goal, scene)
