"""GlobalPlanner "auto": the grid at COARSE_DEG before a finer resolution, the fine grid when the
coarse one finds no path; the rows keep the resolution's spacing and are certified."""

from __future__ import annotations

from contextlib import nullcontext

import numpy as np
import pytest

from bezier import paper
from elastic import jit
from elastic.errors import PlanningError
from elastic.geometry.arm import PRESETS
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners import global_planner
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import COARSE_DEG, GlobalPlanner
from elastic.planners.segments import SegmentChecker
from tests.oracle import path_collides

SCENE = paper.SCENARIOS["1b"]  # its straight line is blocked: the grid runs


def _spy(monkeypatch: pytest.MonkeyPatch, fail_coarse: bool) -> list[float]:
    calls: list[float] = []
    real = global_planner.GlobalPlanner._grid

    def grid(self, query, scene, res, check):
        calls.append(res)
        if fail_coarse and res == COARSE_DEG:
            raise PlanningError("no path (test double: the coarse grid made to fail)")
        return real(self, query, scene, res, check)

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


@pytest.mark.parametrize("kernels", ["compiled", "numpy"])
@pytest.mark.parametrize("arm_name", ["paper", "3link"])
def test_the_final_certificate_gives_certify_paths_verdict(kernels: str, arm_name: str) -> None:
    """The planner's own certificate of its result (``_certified``, compiled where it can) and
    ``certify_path`` agree on seeded random paths, free and colliding, in a mixed scene."""
    arm = PRESETS[arm_name]
    scene = Scene([Circle((-9.0, 8.0), 1.2), Circle((6.0, 11.0), 0.8),
                   Polygon([(-4, -12), (-1, -12), (-2, -9)])])  # fmt: skip
    rng = np.random.default_rng(3)
    verdicts = []
    with jit.reference_only() if kernels == "numpy" else nullcontext():
        for _ in range(60):
            start = rng.uniform(arm.lower, arm.upper) if arm.has_limits else rng.uniform(-3, 3, 2)
            rows = start + np.cumsum(rng.normal(0.0, 0.15, (8, arm.n)), axis=0)
            rows = arm.clip(rows)
            for margin in (0.0, 0.3):
                check = SegmentChecker(arm, scene, margin)
                want = certify_path(arm, scene, rows, margin=margin).ok
                assert global_planner._certified(check, rows) == want
                verdicts.append(want)
    assert any(verdicts) and not all(verdicts)  # both verdicts were met
