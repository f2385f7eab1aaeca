"""Plan requests of the replanning loop, served at once or beside it (:class:`SyncPlanning`,
:class:`AsyncPlanning`).

The :class:`~elastic.control.replanner.Replanner` asks for a plan (the initial planner's, or the
fallback's) with a :class:`PlanRequest` and collects its :class:`PlanOutcome` with ``poll``.
The planners are pure functions of arm, endpoints and scene, so they can run anywhere.

- :class:`SyncPlanning` plans inside ``submit``: the tick that asks waits for the plan, and
  ``poll`` hands it over in that tick (deterministic; the loop's ``fallback_mode="sync"``).
- :class:`AsyncPlanning` hands the request to a worker of :mod:`elastic.control.plan_worker`
  beside the loop (``fallback_mode`` "process" or "thread") and returns at once. Release rule:
  a plan requested at simulated time ``t_r`` (the snapshot's time) and wall time ``w_r`` that
  finished at wall time ``w_f`` is usable from the first tick whose snapshot time is at least
  ``t_r + (w_f - w_r)``: the world sees the plan's real latency (queueing and transport
  included), rounded up to a tick, never less. It is not usable earlier even when the loop runs
  slower than real time. When the loop runs faster, :meth:`AsyncPlanning.catch_up` (called
  between ticks) waits on the wall clock until the plan is done or the wall time since the
  request has caught up with the simulated time since it, so the plan is not used later than
  its latency either (``sim.episode`` does this under measured latency). One request is
  outstanding at a time: a newer request cancels an outdated one (not started: dropped;
  running: its outcome is discarded).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from numpy.typing import NDArray

from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import StripParams
from elastic.planners.protocol import Planner
from elastic.planners.trajectory import Trajectory
from elastic.spacetime.timed import TimedMotion
from elastic.strip.elastic_strip import ElasticStrip

ROLES: tuple[str, ...] = ("planner", "fallback", "spacetime")
"""Which of the replanner's planners a request is for: the first plan, the fallback (both
:class:`~elastic.planners.protocol.Planner`), or the lookahead's space-time search (a
:class:`MotionPlanner`, :mod:`elastic.control.search`)."""


class MotionPlanner(Protocol):
    """A planner of timed motions: ``plan(start, goal, scene) -> TimedMotion`` (times from the
    scene's snapshot), raising :class:`~elastic.errors.PlanningError` when it finds none."""

    def plan(self, start: Any, goal: Any, scene: Scene) -> TimedMotion:
        """A certified timed motion from ``start`` toward ``goal`` (rad)."""
        ...


AnyPlanner = Planner | MotionPlanner
"""What serves a role: a path planner or a timed-motion planner."""


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """A plan asked for by the replanning loop.

    Attributes:
        id: increasing per replanner; an outcome answers the request with its id.
        role: one of :data:`ROLES`.
        start: ``(n,)`` the configuration the plan starts from (rad): ``q_now`` at the request.
        goal: ``(n,)`` the goal (rad).
        scene: the obstacles at the request.
        sim_time: the replanner's clock at the request's snapshot (s).
        wall_time: ``time.perf_counter()`` at the request (s).
        check: build a strip on the plan against ``scene`` where the plan is made (the worker
            does, beside the loop), so that a plan broken already there is told apart from one
            the world has since made stale, and the loop only updates the strip.
    """

    id: int
    role: str
    start: NDArray
    goal: NDArray
    scene: Scene
    sim_time: float
    wall_time: float
    check: bool = False


@dataclass(frozen=True, eq=False)
class PlanOutcome:
    """What became of a :class:`PlanRequest`.

    Attributes:
        id: the request's id.
        trajectory: the plan, or None when the planner failed.
        reason: why there is no usable plan (``PlanningError.reason``, or the break reason of
            the strip built on the plan where it was made), else None.
        strip: with ``check``, the strip built on the plan against the request's scene.
        seconds: the planner's own wall time (s).
        finished: ``time.perf_counter()`` when the outcome was ready (s; CLOCK_MONOTONIC, the
            same clock in every process of the machine).
        error: an unexpected exception of the planner (a bug, bad input), raised again by the
            replanner; None normally.
        motion: the timed motion of a :class:`MotionPlanner` (role "spacetime"), else None.
    """

    id: int
    trajectory: Trajectory | None
    reason: str | None
    seconds: float
    finished: float
    strip: ElasticStrip | None = None
    error: BaseException | None = None
    motion: TimedMotion | None = None


@dataclass(frozen=True)
class StripFactory:
    """How a replanner builds its strips, in its loop and in a worker: one joint speed limit.

    Attributes:
        params: the strip's tunables.
        max_joint_speed: rad/s, the replanner's joint speed limit (the strips' time stamps).
    """

    params: StripParams
    max_joint_speed: float

    def build(self, arm: PlanarArm, traj: Trajectory) -> ElasticStrip:
        """``ElasticStrip(arm, traj, params, max_joint_speed=...)`` (its errors pass through)."""
        return ElasticStrip(arm, traj, self.params, max_joint_speed=self.max_joint_speed)


def run_plan(
    planner: AnyPlanner, request: PlanRequest, arm: PlanarArm, strip: StripFactory | None
) -> PlanOutcome:
    """Plan ``request`` with ``planner`` and time it; with ``request.check`` (and ``strip``) a
    strip is built on the plan against the request's scene (a broken one is a failure).

    Never raises: a ``PlanningError`` is a failure (``reason``), anything else is ``error``.
    """
    t0 = time.perf_counter()
    try:
        traj = planner.plan(request.start, request.goal, request.scene)
        seconds = time.perf_counter() - t0
        if isinstance(traj, TimedMotion):  # a space-time search: no strip to build
            return PlanOutcome(request.id, None, None, seconds, time.perf_counter(), motion=traj)
        if not isinstance(traj, Trajectory):
            raise InputError(f"{type(planner).__name__}.plan returned {type(traj).__name__}")
        built, reason = None, None
        if request.check and strip is not None:
            built, reason = _strip_where_made(arm, traj, request, strip)
        plan = None if reason is not None else traj
        return PlanOutcome(request.id, plan, reason, seconds, time.perf_counter(), built)
    except PlanningError as exc:
        seconds = time.perf_counter() - t0
        return PlanOutcome(request.id, None, exc.reason, seconds, time.perf_counter())
    except Exception as exc:  # handed to the replanner, which raises it in its own thread
        seconds = time.perf_counter() - t0
        return PlanOutcome(request.id, None, None, seconds, time.perf_counter(), error=exc)


def _strip_where_made(
    arm: PlanarArm, traj: Trajectory, request: PlanRequest, factory: StripFactory
) -> tuple[ElasticStrip | None, str | None]:
    """``(strip, None)``: a strip built on ``traj`` from the request's start against its scene;
    ``(None, reason)`` when it is unusable there."""
    try:
        strip = factory.build(arm, traj)
    except InputError as exc:
        return None, f"the strip cannot take the new plan: {exc}"
    status = strip.update(request.scene, request.start, 0.0)
    if status.broken:
        return None, f"the strip built on the new plan is broken: {status.reason}"
    return strip, None


class Planning(Protocol):
    """How the replanner's plan requests are served."""

    @property
    def pending(self) -> PlanRequest | None:
        """The outstanding request, or None."""
        ...

    def submit(self, request: PlanRequest) -> None:
        """Ask for ``request`` (cancelling an outstanding one)."""
        ...

    def poll(self, now: float) -> tuple[PlanRequest, PlanOutcome] | None:
        """The outstanding request and its outcome once usable at snapshot time ``now`` (s)."""
        ...

    def catch_up(self, now: float) -> float:
        """Wait (wall clock) until the outstanding plan could be usable at ``now``; seconds."""
        ...

    def close(self) -> None:
        """Stop every thread or process this serves with (idempotent)."""
        ...


class SyncPlanning:
    """Plans inside :meth:`submit`, in the caller's tick; nothing runs beside the loop.

    Args:
        planners: ``role -> planner`` (:data:`ROLES`; a missing role cannot be requested).
        arm: the robot.
    """

    def __init__(self, planners: Mapping[str, AnyPlanner], arm: PlanarArm) -> None:
        self._planners, self._arm = planners, arm
        self._done: tuple[PlanRequest, PlanOutcome] | None = None

    @property
    def pending(self) -> PlanRequest | None:
        return None if self._done is None else self._done[0]

    def submit(self, request: PlanRequest) -> None:
        self._done = (request, run_plan(self._planners[request.role], request, self._arm, None))

    def poll(self, now: float) -> tuple[PlanRequest, PlanOutcome] | None:
        done, self._done = self._done, None
        return done

    def catch_up(self, now: float) -> float:
        return 0.0

    def close(self) -> None:
        self._done = None


class AsyncPlanning:
    """Serves requests on a worker beside the loop (:mod:`elastic.control.plan_worker`), with the
    release rule of the module docstring.

    Args:
        worker: where the plans run (it owns the planners).
        clock: the wall clock of :meth:`catch_up` (s): the one of the requests' ``wall_time``
            and the outcomes' ``finished``, ``time.perf_counter``; a test passes a fake one.
    """

    def __init__(self, worker: Any, clock: Callable[[], float] = time.perf_counter) -> None:
        self._worker, self._clock = worker, clock
        self._pending: PlanRequest | None = None

    @property
    def pending(self) -> PlanRequest | None:
        return self._pending

    def submit(self, request: PlanRequest) -> None:
        self._pending = request
        self._worker.submit(request)

    def poll(self, now: float) -> tuple[PlanRequest, PlanOutcome] | None:
        request = self._pending
        if request is None:
            return None
        outcome = self._worker.outcome(request.id)
        if outcome is None or now < request.sim_time + (outcome.finished - request.wall_time):
            return None
        self._pending = None
        return request, outcome

    def catch_up(self, now: float) -> float:
        request = self._pending
        if request is None:
            return 0.0
        t0 = self._clock()
        deadline = request.wall_time + (now - request.sim_time)
        if deadline > t0:
            self._worker.wait(request.id, deadline - t0)
        else:
            self._worker.outcome(request.id)  # receive it here, between ticks, not in the next
        return self._clock() - t0

    def close(self) -> None:
        self._pending = None
        self._worker.close()
