"""A plan service's first request is served like the others (elastic.control.warm,
elastic.control.plan_service): the planners that opt in are run once before it serves, in the
worker process too, and a scene that crossed the pipe meets the compiled kernels at the types
they were warmed at."""

from __future__ import annotations

import multiprocessing
import os
import pickle

import numba
import numpy as np
import pytest

from bezier.planner import BezierPlanner
from elastic import jit
from elastic.control.plan_service import make_planning
from elastic.control.plan_worker import ProcessWorker
from elastic.control.planning import StripFactory
from elastic.control.warm import warm_problem
from elastic.errors import PlanningError
from elastic.geometry import clearance_kernels, distance_kernels
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.params import StripParams
from elastic.planners import segment_kernels
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.trajectory import Trajectory

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])
STRIP = StripFactory(StripParams(), 1.0)


def _signatures() -> dict[str, int]:
    out = {}
    for module in (clearance_kernels, distance_kernels, segment_kernels):
        for name, f in vars(module).items():
            if isinstance(f, numba.core.registry.CPUDispatcher):
                out[f"{module.__name__}.{name}"] = len(f.signatures)
    return out


@pytest.mark.skipif(not jit.compiled(), reason="numba (the fast extra) is absent or switched off")
def test_a_scene_unpickled_in_a_worker_needs_no_new_kernel_specialisation() -> None:
    scene = Scene(
        [
            Circle((-10.8, 9.2), 1.0, (0.5, 0.0)),  # on the straight joint path's middle
            Circle((12.0, 3.0), 1.0),
            Polygon([(-12, -8), (-10, -8), (-11, -6)], (0.0, 0.3)),
        ]
    )
    planners = (BezierPlanner(ARM, resolution_deg=5.0), GlobalPlanner(ARM, resolution_deg=5.0))
    for planner in planners:
        planner.plan(PARK, GOAL, scene)
    before = _signatures()
    copy = pickle.loads(pickle.dumps(scene))  # what a worker process receives
    for planner in planners:
        traj = planner.plan(PARK, GOAL, copy)
        assert float(copy.clearance(ARM, traj.configs).min()) > 0.0
        assert len(traj) > 2  # bent around the disc: the planners' searching code ran
    assert _signatures() == before


class _Counting:
    """A test double: a planner that opts in to the warm-up and counts its calls per process in
    shared memory (``calls[0]`` in the process that built it, ``calls[1]`` elsewhere)."""

    warm_start = True

    def __init__(self) -> None:
        self.calls = multiprocessing.get_context("fork").Array("i", 2)
        self.home = os.getpid()

    def plan(self, start: np.ndarray, goal: np.ndarray, scene: Scene) -> Trajectory:
        with self.calls.get_lock():
            self.calls[0 if os.getpid() == self.home else 1] += 1
        raise PlanningError("a double plans nothing")


class _Silent(_Counting):
    """The same double without the opt-in."""

    warm_start = False


def test_the_worker_process_warms_its_planners_before_it_serves() -> None:
    planner = type("CountingForWorker", (_Counting,), {})()  # a type of its own: not yet warmed
    worker = ProcessWorker({"fallback": planner}, ARM, STRIP)
    try:
        assert list(planner.calls) == [0, 1]  # in the child, before the constructor returned
    finally:
        worker.close()


def test_a_planning_service_warms_opted_in_planners_once_per_process() -> None:
    warm = type("CountingForSync", (_Counting,), {})()
    silent = type("SilentForSync", (_Silent,), {})()
    for _ in range(2):
        make_planning({"planner": warm, "fallback": silent}, ARM, "sync", STRIP).close()
    assert list(warm.calls) == [1, 0]
    assert list(silent.calls) == [0, 0]


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_the_warm_problem_is_a_valid_query_for_every_preset(name: str) -> None:
    arm = PRESETS[name]
    start, goal, scene = warm_problem(arm)
    assert arm.within_limits(np.stack((start, goal))).all()
    assert not np.array_equal(start, goal)
    clear = scene.clearance(arm, np.stack((start, goal)))
    assert (clear > 0.0).all()
    # the disc sits on the straight joint path: a planner has to bend around it
    line = start + np.linspace(0.0, 1.0, 41)[:, None] * (goal - start)
    assert float(scene.clearance(arm, line).min()) < 0.0
