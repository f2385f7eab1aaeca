"""The Replanner's global fallback for n links: a GlobalPlanner for 3 links (grid) and 5 links
(sampling) takes the arm around a disc on the straight line; every executed motion is checked by
the independent oracle."""

from __future__ import annotations

import numpy as np
import pytest

from elastic.control.replanner import Replanner
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.global_planner import GlobalPlanner
from tests.oracle import path_collides


class FailingPlannerDouble:
    """Test double: an initial planner that always fails, so the fallback makes the plan."""

    def plan(self, start, goal, scene):
        raise PlanningError("always fails")


@pytest.mark.parametrize(
    "lengths", [(8.0, 6.0, 4.0), (5.0, 4.0, 4.0, 3.0, 2.0)], ids=["3link", "5link"]
)
def test_the_fallback_plans_for_n_links_and_the_arm_arrives(lengths: tuple) -> None:
    arm = PlanarArm(lengths, link_radius=0.2)
    start = np.full(arm.n, 0.3)
    start[0] = 0.0
    goal = start.copy()
    goal[0] = 2.0
    mid = arm.fk(0.5 * (start + goal))
    scene = Scene([Circle(0.5 * (mid[1] + mid[2]), 1.5)])  # on link 1 halfway along the line
    assert path_collides(arm, scene, [start, goal])
    fallback = GlobalPlanner(arm, 5.0)
    rp = Replanner(arm, goal, FailingPlannerDouble(), fallback, max_joint_speed=2.0)
    q, kinds, dt = start.copy(), [], 0.04
    for _ in range(400):
        cmd = rp.step(q, scene, dt)
        assert not path_collides(arm, scene, [q, cmd.q])
        kinds += [e.kind for e in cmd.events]
        q = cmd.q
        if rp.done:
            break
    assert "fallback_planned" in kinds and rp.fallbacks >= 1
    assert rp.done
    np.testing.assert_allclose(q, goal, atol=1e-6)
