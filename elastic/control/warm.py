"""Warm a plan service's planners before it serves: the first request as fast as the others.

A planner's first call in a process pays for what its later calls find ready: lazy imports, the
compiled kernels' specialisations it meets first (loaded from numba's disk cache, or compiled when
the cache is empty), the scene's packed arrays. In a worker process forked after the replanner's
:func:`elastic.jit.warm_up` the first Bezier plan took 49 ms where the next took 1.3-1.7 ms, and
the first request's round trip 82 ms where the others took 2.8-7.8 ms; the demo's arm stood still
for 0.21 s of simulated time (measured latency), 2.7 s with an empty kernel cache.

:func:`warm_planners` runs each planner that opts in (a class attribute ``warm_start = True``:
``BezierPlanner``, ``GlobalPlanner``, ``OmplPlanner``, the lookahead's ``ContinuationPlanner``)
once on a small problem of its own (:func:`warm_problem`), with the strip of the plan built and
updated as a worker does, in the calling process, once per process for each planner type and arm
geometry. The plan services call it before they start (:func:`elastic.control.plan_service.
make_planning`, for the plan handler and the lookahead's search alike): a worker process is
forked after it and inherits everything compiled. The fork's first plan was slow even so (the
pages it touches are copied on its first write, and the dispatchers it calls fill their own
caches), so the worker process warms again itself before it serves, and its constructor waits
until it has (outside the control loop). Planners without the attribute (a test's double that
counts its calls) are never called.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic.control.planning import PlanRequest, StripFactory, run_plan
from elastic.geometry.arm import PlanarArm
from elastic.geometry.obstacles import Circle, Polygon
from elastic.geometry.scene import Scene

__all__ = ["warm_planners", "warm_problem"]

_DONE: set[tuple[Any, ...]] = set()
_LOCK = threading.Lock()
_TURN = np.array([0.8, 0.4])  # rad, the warm-up goal's offset on the first two joints


def warm_problem(arm: PlanarArm) -> tuple[NDArray, NDArray, Scene]:
    """``(start (n,), goal (n,), scene)``: a plan the planners must bend for.

    The start is the arm stretched out (all joints 0, clipped to the limits), the goal the start
    turned by 0.8 rad at the base and 0.4 at the second joint (clipped); the scene has a moving
    disc of radius 1 on the end effector's position half-way along the straight joint path, and a
    moving triangle beyond the reach, so the clearance kernels meet both kinds of obstacle with
    velocities (the predictions)."""
    n = arm.n
    start = arm.clip(np.zeros(n))
    turn = np.zeros(n)
    turn[: min(n, 2)] = _TURN[: min(n, 2)]
    goal = arm.clip(start + turn)
    mid = arm.end_effector(0.5 * (start + goal))
    far = float(arm.lengths.sum()) + 4.0
    tri = [(far, 0.0), (far + 2.0, 0.0), (far + 1.0, 2.0)]
    scene = Scene([Circle(tuple(mid), 1.0, (0.3, 0.0)), Polygon(tri, (-0.2, 0.1))])
    return start, goal, scene


def warm_planners(
    planners: Mapping[str, Any],
    arm: PlanarArm,
    strip: StripFactory | None = None,
    once: bool = True,
) -> None:
    """Run each opted-in planner of ``planners`` on :func:`warm_problem` (and, with ``strip``,
    build and update the strip on its plan as a worker's check does); with ``once``, once per
    process per planner type and arm (a forked worker passes False: what it inherited from its
    parent is not yet its own, every page it touches first is copied). Failures are ignored:
    only what the call loads matters."""
    start, goal, scene = warm_problem(arm)
    for planner in planners.values():
        if not getattr(type(planner), "warm_start", False):
            continue
        key = (type(planner), arm.cache_key, strip is not None)
        with _LOCK:
            if once and key in _DONE:
                continue
            _DONE.add(key)
        request = PlanRequest(0, "planner", start, goal, scene, 0.0, 0.0, strip is not None)
        run_plan(planner, request, arm, strip)
