"""The baseline controllers of the campaign: the paper's plan followed open loop, and replanning
from scratch on a schedule.

- :class:`OpenLoop`: the Bezier plan of the first tick, timed at ``max_joint_speed``
  (:meth:`Trajectory.timed`) and followed blindly, ``q(t + dt)`` every tick; it never looks at
  the obstacles again (the paper alone). If the first plan fails it holds and retries every
  :data:`RETRY_INTERVAL` s.
- :class:`ReplanFromScratch`: every ``replan_interval`` s a planner (the GlobalPlanner, or OMPL
  RRT-Connect) plans from scratch from ``q_now`` on the current scene; every tick the arm steps at
  ``max_joint_speed`` along the newest plan (:func:`step_along`). A failed plan holds the arm
  until the next replan.

They plan at a lower rate than the 100 Hz control loop because a plan from scratch costs 1-10 ms
(GlobalPlanner) or 1-5 ms (OMPL, 0.1 s if it fails): between plans the arm keeps stepping along the
last plan. The planning delay is charged by the episode's latency model (:mod:`sim.latency`):
under measured latency a planning tick's wall time passes in simulated time, the arm holding
meanwhile; under ``latency="none"`` it is free, which favours them. Their cost per tick is what a
planning tick takes: ``plan_ms`` holds the wall time (ms) of every :meth:`~_Baseline.step` that
planned.

Both are :class:`~sim.bench.strategies.base.StrategyController` s (the goal test, the checks of
their inputs, the counters and the command are the base class's).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.events import Event
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.protocol import Planner
from elastic.planners.trajectory import Trajectory
from elastic.validate import positive
from sim.bench.strategies.base import StrategyCommand, StrategyController

RETRY_INTERVAL = 0.5  # s between first-plan attempts of open-loop
REPLAN_INTERVAL = 0.05  # s between plans of ReplanFromScratch by default (20 Hz)


def step_along(path: NDArray, q0: NDArray, limit: float) -> NDArray:
    """The farthest point of the piecewise-linear ``path`` inside ``|q - q0|_inf <= limit``.

    The path is first cut at its point nearest to ``q0`` (Euclidean, over all segments): the arm
    is usually a step past the plan's first row, since the plan was made a few ticks ago. From
    there, as the Replanner's follow step: with ``j`` the last node inside the ball, the point
    where segment ``j -> j + 1`` leaves it (the last node when it is inside). When the nearest
    point is outside the ball, a step of ``limit`` (per joint, clipped) toward it.

    Args:
        path: ``(N, n)`` configurations (rad), unwrapped.
        q0: ``(n,)`` the current configuration.
        limit: the ball's radius (rad, ``max_joint_speed * dt``).
    """
    if len(path) > 1:
        seg = path[1:] - path[:-1]
        length2 = np.einsum("ij,ij->i", seg, seg)
        s = np.einsum("ij,ij->i", q0 - path[:-1], seg) / np.maximum(length2, 1e-300)
        foot = path[:-1] + np.clip(s, 0.0, 1.0)[:, None] * seg
        i = int(np.argmin(np.einsum("ij,ij->i", foot - q0, foot - q0)))
        path = np.vstack((foot[i], path[i + 1 :]))
    dist = np.abs(path - q0).max(axis=1)
    inside = dist <= limit
    if not inside.any():
        return q0 + np.clip(path[0] - q0, -limit, limit)
    j = len(path) - 1 - int(inside[::-1].argmax())
    if j == len(path) - 1:
        return path[-1].copy()
    a = path[j] - q0
    b = path[j + 1] - path[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_k = np.where(b > 0, (limit - a) / b, np.where(b < 0, (limit + a) / -b, np.inf))
    lam = float(np.clip(lam_k.min(), 0.0, 1.0))
    return q0 + np.clip(a + lam * b, -limit, limit)


class _Baseline(StrategyController):
    """The plan bookkeeping shared by the baseline controllers (the rest: the base class)."""

    def __init__(self, arm: PlanarArm, goal: ArrayLike, max_joint_speed: float) -> None:
        super().__init__(arm, goal, max_joint_speed)
        self.trajectory: Trajectory | None = None
        self.plans = 0
        self.plan_failures = 0
        self.plan_ms: list[float] = []
        self._tick_start = 0.0  # controller clock at the start of the current tick

    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> StrategyCommand:
        """One control tick: the configuration to be at ``dt`` seconds after ``q_now``."""
        t_start = time.perf_counter()
        tick_start = self.time
        q0, dt = self._begin(q_now, scene, dt)
        self._tick_start = tick_start
        limit = self.max_joint_speed * dt
        events: list[Event] = []
        planned = False
        at_goal = self._at_goal(q0)
        self._reached(at_goal, events)
        if at_goal:
            q, mode = self._toward_goal(q0, limit), "goal"
        else:
            planned = self._plan_if_due(q0, scene, events)
            target = self._target(q0, dt, limit)
            if target is None:
                q, mode = q0.copy(), "hold"
            else:
                q, mode = target, "follow"
        if mode == "hold" and self._mode != "hold":
            self._hold(events, "no plan")
        if planned:
            self.plan_ms.append(1e3 * (time.perf_counter() - t_start))
        return self._command(q, q0, dt, events, mode)

    def _plan(self, planner: Planner, q0: NDArray, scene: Scene) -> Trajectory | None:
        """``planner.plan(q0, goal, scene)``, or None when it fails (counted)."""
        self.plans += 1
        try:
            return planner.plan(q0, self.goal, scene)
        except PlanningError:  # includes InCollisionError
            self.plan_failures += 1
            return None

    def _plan_if_due(self, q0: NDArray, scene: Scene, events: list[Event]) -> bool:
        raise NotImplementedError

    def _target(self, q0: NDArray, dt: float, limit: float) -> NDArray | None:
        raise NotImplementedError


class OpenLoop(_Baseline):
    """The paper alone: one Bezier plan, timed at ``max_joint_speed``, followed blindly.

    Args:
        arm, goal, max_joint_speed: as for the Replanner.
        planner: the planner of the one plan (a :class:`~bezier.planner.BezierPlanner`).
    """

    def __init__(
        self, arm: PlanarArm, goal: ArrayLike, planner: Planner, max_joint_speed: float = 1.0
    ) -> None:
        super().__init__(arm, goal, max_joint_speed)
        self.planner = planner
        self._retry_at = 0.0
        self._t_plan = 0.0  # replanner clock when the plan's time 0 was

    def _plan_if_due(self, q0: NDArray, scene: Scene, events: list[Event]) -> bool:
        if self.trajectory is not None or self.time < self._retry_at:
            return False
        traj = self._plan(self.planner, q0, scene)
        if traj is None:
            self._retry_at = self.time + RETRY_INTERVAL
            return True
        self.trajectory = traj.timed(self.max_joint_speed)
        self._t_plan = self._tick_start  # this tick's dt is the first step along the plan
        name = type(self.planner).__name__
        events.append(Event("plan", self.time, f"{name} planned {len(traj)} rows", planner=name))
        return True

    def _target(self, q0: NDArray, dt: float, limit: float) -> NDArray | None:
        traj = self.trajectory
        if traj is None:
            return None
        assert traj.times is not None
        t = self.time - self._t_plan  # the time after this tick, on the plan's clock
        q = np.array([np.interp(t, traj.times, traj.configs[:, k]) for k in range(self.arm.n)])
        return q0 + np.clip(q - q0, -limit, limit)


class ReplanFromScratch(_Baseline):
    """Plans from scratch every ``replan_interval`` s from ``q_now``; steps along the newest plan.

    Args:
        arm, goal, max_joint_speed: as for the Replanner.
        planner: ``.plan(start, goal, scene) -> Trajectory`` (GlobalPlanner, OmplPlanner).
        replan_interval: s between plans (the first tick always plans).
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        planner: Planner,
        max_joint_speed: float = 1.0,
        replan_interval: float = REPLAN_INTERVAL,
    ) -> None:
        super().__init__(arm, goal, max_joint_speed)
        self.planner = planner
        self.replan_interval = positive(replan_interval, "replan_interval")
        self._next = 0.0

    def _plan_if_due(self, q0: NDArray, scene: Scene, events: list[Event]) -> bool:
        now = self._tick_start  # plans at 0, interval, 2 interval, ... on the controller clock
        if now < self._next - 1e-9:
            return False
        while self._next <= now + 1e-9:
            self._next += self.replan_interval
        self.trajectory = self._plan(self.planner, q0, scene)
        return True

    def _target(self, q0: NDArray, dt: float, limit: float) -> NDArray | None:
        if self.trajectory is None:
            return None
        return step_along(self.trajectory.configs, q0, limit)
