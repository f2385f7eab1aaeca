"""The n-link Bezier planner on the arm presets (joint limits, per-link radii, self-collision):
certified, within the limits, clear of the obstacles and of the arm itself when densely sampled,
and the compiled tracking giving the numpy reference's plan."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bezier.planner import BezierPlanner
from elastic import jit
from elastic.errors import PlanningError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.self_collision import self_clearance
from elastic.planners.certify import certify_path
from tests.test_bezier_tracked import blocked_queries as _blocked

NAMES = ("3link", "5link", "7link")


def blocked_queries(arm: object, count: int, seed: int) -> list:
    """:func:`tests.test_bezier_tracked.blocked_queries` with both ends within the joint limits."""
    out = [
        (q0, q1, scene)
        for q0, q1, scene in _blocked(arm, 4 * count, seed)
        if np.all((np.stack((q0, q1)) >= arm.lower) & (np.stack((q0, q1)) <= arm.upper))
    ]
    return out[:count]


def _dense(q: np.ndarray, step: float) -> np.ndarray:
    """The piecewise-linear path through the rows ``q (N, n)`` sampled every ``step`` rad."""
    out = [q[:1]]
    for a, b in itertools.pairwise(q):
        m = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        out.append(a + np.linspace(0.0, 1.0, m + 1)[1:, None] * (b - a))
    return np.vstack(out)


@pytest.mark.parametrize("name", NAMES)
def test_preset_plans_are_certified_limited_and_self_clear(name: str) -> None:
    arm = PRESETS[name]
    planner = BezierPlanner(arm, 5.0)
    solved = 0
    for q0, q1, scene in blocked_queries(arm, 6, seed=5):
        try:
            plan = planner.plan_detailed(q0, q1, scene)
        except PlanningError:
            continue
        solved += 1
        q = plan.trajectory.configs
        np.testing.assert_array_equal(q[0], q0)
        np.testing.assert_array_equal(q[-1], q1)
        assert plan.trajectory.max_step <= planner.resolution + 1e-12
        assert certify_path(arm, scene, q).ok
        assert np.all((q >= arm.lower) & (q <= arm.upper))  # rows, hence the segments too
        # Between the rows, sampled densely: the obstacles (per-link radii; tests.oracle takes
        # the thickest link's for all, stricter than the arm) and the arm itself.
        fine = _dense(q, np.radians(0.25))
        assert np.all(scene.clearance(arm, fine) > 0)
        assert np.all(self_clearance(arm, fine) > 0)
    assert solved >= 3


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("name", ("3link", "5link"))
def test_compiled_tracking_gives_the_reference_plan_on_presets(name: str) -> None:
    """The presets' lengths, radii and limits without self-collision: the compiled tracking has
    no self-terms in its push (the reference's repulsion has), so with them on the two differ."""
    p = PRESETS[name]
    arm = PlanarArm(
        tuple(p.lengths), link_radius=tuple(p.link_radii),
        joint_limits=tuple(zip(p.lower, p.upper, strict=True)),
    )  # fmt: skip
    planner = BezierPlanner(arm, 5.0)
    compared = 0
    for q0, q1, scene in blocked_queries(arm, 2, seed=5):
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
            compared += 1
            assert fast.stage == ref.stage
            np.testing.assert_allclose(fast.trajectory.configs, ref.trajectory.configs, atol=1e-8)
    assert compared
