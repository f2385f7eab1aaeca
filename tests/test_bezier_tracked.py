"""The Bezier planner for n links (bezier.tracked): the contract, rows on the curve, failures."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.curve import evaluate
from bezier.planner import BezierPlanner
from elastic import jit
from elastic.errors import InCollisionError, InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from tests.oracle import path_collides

ARMS = {"3link": PlanarArm((7.0, 6.0, 4.0)), "5link": PlanarArm((5.0, 4.0, 3.0, 3.0, 2.0))}


def blocked_queries(arm: PlanarArm, count: int, seed: int) -> list:
    """Seeded queries among 4 discs whose straight joint line collides."""
    rng = np.random.default_rng(seed)
    reach = float(arm.lengths.sum())
    out = []
    while len(out) < count:
        rad = rng.uniform(0.45 * reach, 0.95 * reach, 4)
        ang = rng.uniform(-np.pi, np.pi, 4)
        size = rng.uniform(0.03 * reach, 0.1 * reach, 4)
        scene = Scene(
            Circle((r * np.cos(a), r * np.sin(a)), s)
            for r, a, s in zip(rad, ang, size, strict=True)
        )
        q0, q1 = rng.uniform(-np.pi, np.pi, (2, arm.n))
        if not np.all(scene.clearance(arm, np.stack((q0, q1))) > 0):
            continue
        if certify_path(arm, scene, np.stack((q0, q1))).ok:
            continue
        out.append((q0, q1, scene))
    return out


@pytest.mark.parametrize("name", sorted(ARMS))
def test_n_link_plans_are_collision_free_by_the_dense_oracle(name: str) -> None:
    arm = ARMS[name]
    planner = BezierPlanner(arm, 5.0)
    solved = 0
    for q0, q1, scene in blocked_queries(arm, 6, seed=11):
        try:
            plan = planner.plan_detailed(q0, q1, scene)
        except PlanningError:
            continue
        solved += 1
        q = plan.trajectory.configs
        np.testing.assert_array_equal(q[0], q0)
        np.testing.assert_array_equal(q[-1], q1)  # the goal as given
        assert plan.trajectory.max_step <= planner.resolution + 1e-12
        assert not path_collides(arm, scene, q)  # rows and between them, independently
        if plan.space == "workspace":
            tips = arm.end_effector(q[:-1])
            on = evaluate(plan.control, plan.t[:-1])
            assert np.max(np.hypot(*(tips - on).T)) <= planner.ik.tolerance * 1.0001
    assert solved >= 3


@pytest.mark.parametrize("name", sorted(ARMS))
def test_free_straight_line_gives_the_chord(name: str) -> None:
    """No obstacle: the end effector follows the straight chord A -> B."""
    arm = ARMS[name]
    q0 = np.linspace(0.2, 0.6, arm.n)
    q1 = np.linspace(1.0, -0.4, arm.n)
    plan = BezierPlanner(arm, 5.0).plan_detailed(q0, q1, Scene([]))
    assert plan.stage == "chord" and plan.space == "workspace"
    a, b = arm.end_effector(np.stack((q0, q1)))
    tips = arm.end_effector(plan.trajectory.configs)
    u = (b - a) / np.linalg.norm(b - a)
    off_line = (tips - a) @ np.array([-u[1], u[0]])
    assert np.max(np.abs(off_line)) <= 1e-4


def test_null_space_avoids_an_obstacle_the_straight_joint_line_hits() -> None:
    """The end effector keeps its straight chord while the links bend around the obstacle."""
    arm = ARMS["3link"]
    q0, q1 = np.array([0.2, 1.4, 1.2]), np.array([1.4, 1.0, 1.4])
    mid = arm.fk(0.5 * (q0 + q1))[2]  # the second joint halfway along the straight joint line
    scene = Scene([Circle(mid, 1.2)])
    assert not certify_path(arm, scene, np.stack((q0, q1))).ok
    plan = BezierPlanner(arm, 5.0).plan_detailed(q0, q1, scene)
    assert plan.stage == "chord"
    assert not path_collides(arm, scene, plan.trajectory.configs)


def test_blocked_and_bad_queries_raise_typed_errors() -> None:
    arm = ARMS["3link"]
    planner = BezierPlanner(arm, 5.0)
    q0, q1 = np.array([0.2, -0.5, -0.3]), np.array([1.3, 0.5, 0.3])
    with pytest.raises(InCollisionError):
        planner.plan(q0, q1, Scene([Circle(arm.end_effector(q0), 0.5)]))
    with pytest.raises(InputError):
        planner.plan(q0[:2], q1, Scene([]))
    # A wall of discs along the ray at 0.75 rad from the base: link 0 turns from 0.2 to 1.3 rad,
    # so every continuous path crosses it (the goal as given, no turn around).
    wall = Scene(Circle(r * np.array([np.cos(0.75), np.sin(0.75)]), 0.4) for r in np.arange(1, 18))
    assert np.all(wall.clearance(arm, np.stack((q0, q1))) > 0)
    with pytest.raises(PlanningError):
        planner.plan(q0, q1, wall)


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
def test_compiled_and_numpy_paths_give_the_same_plan() -> None:
    arm = ARMS["3link"]
    planner = BezierPlanner(arm, 5.0)
    for q0, q1, scene in blocked_queries(arm, 3, seed=4):
        try:
            fast = planner.plan_detailed(q0, q1, scene)
        except PlanningError:
            fast = None
        with jit.reference_only():
            try:
                ref = planner.plan_detailed(q0, q1, scene)
            except PlanningError:
                ref = None
        assert (fast is None) == (ref is None)
        if fast is not None and ref is not None:
            assert fast.stage == ref.stage
            np.testing.assert_allclose(fast.trajectory.configs, ref.trajectory.configs, atol=1e-8)


class LimitedArmDouble(PlanarArm):
    """A test double: a PlanarArm with the joint-limit accessors of issue 12's shared API
    (``lower``, ``upper``, ``limited``) before the arm model has them."""

    def __init__(self, lengths, lower, upper) -> None:
        super().__init__(lengths)
        self._lo, self._hi = np.asarray(lower, float), np.asarray(upper, float)

    @property
    def lower(self) -> np.ndarray:
        return self._lo

    @property
    def upper(self) -> np.ndarray:
        return self._hi

    @property
    def limited(self) -> np.ndarray:
        return np.isfinite(self._lo) | np.isfinite(self._hi)


def test_plans_respect_joint_limits() -> None:
    """Every row within the limits (so every straight segment between rows too), where the
    unlimited plan leaves them."""
    lo, hi = np.array([-np.inf, 0.9, 1.1]), np.array([np.inf, 1.5, 1.45])
    arm = LimitedArmDouble((7.0, 6.0, 4.0), lo, hi)
    q0, q1 = np.array([0.2, 1.4, 1.2]), np.array([1.4, 1.0, 1.4])
    scene = Scene([Circle(arm.fk(0.5 * (q0 + q1))[2], 1.2)])
    free = BezierPlanner(ARMS["3link"], 5.0).plan(q0, q1, scene).configs
    assert not np.all((free >= lo) & (free <= hi))  # without limits the plan leaves them
    plan = BezierPlanner(arm, 5.0).plan_detailed(q0, q1, scene)
    q = plan.trajectory.configs
    assert np.all((q >= lo) & (q <= hi))
    assert not path_collides(arm, scene, q)


def test_one_link_arm_plans_its_free_straight_line_and_fails_typed_when_blocked() -> None:
    arm = PlanarArm((5.0,))
    planner = BezierPlanner(arm, 5.0)
    traj = planner.plan([0.1], [1.2], Scene([Circle((0.0, -4.0), 1.0)]))
    assert traj.configs[0, 0] == 0.1 and traj.configs[-1, 0] == 1.2
    assert traj.max_step <= planner.resolution + 1e-12
    with pytest.raises(PlanningError):  # a disc on the only way round
        planner.plan([0.1], [1.2], Scene([Circle((5 * np.cos(0.6), 5 * np.sin(0.6)), 0.5)]))
