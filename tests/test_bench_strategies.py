"""The campaign's baseline controllers and their registry (:mod:`sim.bench.strategies`)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic.errors import UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from sim.bench.strategies import (
    STRATEGIES,
    OpenLoop,
    ReplanFromScratch,
    make_factory,
    step_along,
)
from sim.episode import EpisodeConfig


def test_step_along_is_the_farthest_path_point_in_the_ball() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        # Monotone in every joint, so the path leaves the ball around its start only once.
        path = np.cumsum(rng.uniform(0.0, 0.2, (12, 2)) * rng.choice([-1, 1], 2), axis=0)
        q0 = path[0].copy()
        limit = float(rng.uniform(0.01, 0.5))
        q = step_along(path, q0, limit)
        assert np.max(np.abs(q - q0)) <= limit + 1e-12
        # Brute force: dense samples of the path; the last one inside the ball.
        t = np.linspace(0, 1, 2001)[:, None]
        dense = np.vstack([a + t * (b - a) for a, b in itertools.pairwise(path)])
        inside = np.flatnonzero(np.max(np.abs(dense - q0), axis=1) <= limit)
        if inside.size:
            far = dense[inside[-1]]
            assert np.max(np.abs(q - far)) < 2e-3
            # q lies on the path.
            assert np.min(np.max(np.abs(dense - q), axis=1)) < 2e-3


def test_step_along_makes_progress_from_a_point_just_past_the_first_row() -> None:
    """The plan was made a tick ago: the arm is one full step along its first segment, so the
    first row is at exactly ``limit`` (or a rounding error beyond). The step goes on along the
    path, never back to the first row (the replanning baselines used to oscillate there)."""
    path = np.array([[0.0, 0.0], [0.085, -0.054], [0.3, -0.2]])
    limit = 0.01
    q = np.zeros(2)
    for _ in range(20):
        nxt = step_along(path, q, limit)
        assert np.max(np.abs(nxt - q)) <= limit + 1e-12
        assert nxt[0] > q[0] + 0.5 * limit  # forward along the path (joint 0 increases)
        q = nxt


def test_open_loop_follows_its_timed_plan_to_the_goal() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)
    planner = make_factory("open-loop")(arm, np.array(GOAL), EpisodeConfig()).planner
    ctrl = OpenLoop(arm, GOAL, planner, max_joint_speed=1.0)
    q, dt, scene = np.array(PARK), 0.01, Scene([])
    steps = 0
    while not ctrl.done and steps < 500:
        cmd = ctrl.step(q, scene, dt)
        assert np.max(np.abs(cmd.q - q)) <= dt * 1.0 + 1e-12
        q, steps = cmd.q, steps + 1
    assert ctrl.done
    # The plan is timed at 1 rad/s in its fastest joint: it ends after its last time stamp.
    times = ctrl.trajectory.times
    assert times is not None
    assert steps == pytest.approx(math.ceil(times[-1] / dt) + 1, abs=2)
    assert np.allclose(q, GOAL, atol=1e-3)


def test_replan_from_scratch_plans_on_its_schedule_and_holds_without_plan() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)

    class Failing:
        def plan(self, start, goal, scene):
            from elastic.errors import PlanningError

            raise PlanningError("no path")

    ctrl = ReplanFromScratch(arm, GOAL, Failing(), 1.0, replan_interval=0.05)
    q = np.array(PARK)
    for _ in range(20):
        cmd = ctrl.step(q, Scene([]), 0.01)
        assert cmd.mode == "hold" and np.array_equal(cmd.q, q)
    assert ctrl.plans == 4 and ctrl.plan_failures == 4 and ctrl.holds == 1
    assert len(ctrl.plan_ms) == 4


def test_unknown_strategy_is_refused() -> None:
    with pytest.raises(UnknownOptionError, match="replan-global"):
        make_factory("nope")
    assert set(STRATEGIES) >= {"elastic", "open-loop", "replan-ompl"}
