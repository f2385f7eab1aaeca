"""GlobalPlanner "auto": the grid at COARSE_DEG before a finer resolution, the fine grid when the
coarse one finds no path; the rows keep the resolution's spacing and are certified."""

from __future__ import annotations

import numpy as np
import pytest

from bezier import paper
from elastic.errors import PlanningError
from elastic.planners import global_planner
from elastic.planners.global_planner import COARSE_DEG, GlobalPlanner
from tests.oracle import path_collides

SCENE = paper.SCENARIOS["1b"]  # its straight line is blocked: the grid runs


def _spy(monkeypatch: pytest.MonkeyPatch, fail_coarse: bool) -> list[float]:
    calls: list[float] = []
    real = global_planner.GlobalPlanner._grid

    def grid(self, start, goals, scene, res):
        calls.append(res)
        if fail_coarse and res == COARSE_DEG:
            raise PlanningError("no path (test double: the coarse grid made to fail)")
        return real(self, start, goals, scene, res)

    monkeypatch.setattr(global_planner.GlobalPlanner, "_grid", grid)
    return calls


@pytest.mark.parametrize("fail_coarse", [False, True])
def test_auto_tries_the_coarse_grid_first_and_keeps_the_resolution(monkeypatch, fail_coarse):
    calls = _spy(monkeypatch, fail_coarse)
    traj = GlobalPlanner(paper.ARM, 1.0).plan(paper.PARK, paper.GOAL, SCENE)
    assert calls == ([COARSE_DEG, 1.0] if fail_coarse else [COARSE_DEG])
    q = traj.configs
    np.testing.assert_array_equal(q[0], paper.PARK)
    np.testing.assert_array_equal(q[-1], paper.GOAL)
    assert np.abs(np.diff(q, axis=0)).max() <= np.radians(1.0) + 1e-12
    assert not path_collides(paper.ARM, SCENE, q)


def test_the_grid_method_and_coarse_resolutions_search_once(monkeypatch):
    calls = _spy(monkeypatch, False)
    GlobalPlanner(paper.ARM, 1.0, "grid").plan(paper.PARK, paper.GOAL, SCENE)
    GlobalPlanner(paper.ARM, 5.0).plan(paper.PARK, paper.GOAL, SCENE)
    assert calls == [1.0, 5.0]
