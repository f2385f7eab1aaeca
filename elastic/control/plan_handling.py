"""The replanner's plan handling: keep a strip, replan when it breaks, wait for an occupied goal.

The :class:`~elastic.control.replanner.Replanner` owns one :class:`PlanHandler`; each tick it
calls :meth:`PlanHandler.begin` (the first plan, or an outstanding plan collected) and, unless
the arm rests at the goal, :meth:`PlanHandler.advance`, then follows :attr:`PlanHandler.strip`.

Strip: ``strip.update(scene, q_now, dt)`` with ``dt`` the time since its last update. When it is
blocked ahead (a node in collision with the predicted obstacles only,
:data:`elastic.strip.status.BLOCKED_AHEAD`) it is kept and only its certified prefix is followed.
When it breaks, the fallback plans from ``q_now`` on the current scene and a new strip is built
(``strip_broken``, then ``fallback_planned`` or ``fallback_failed``). After a failure the arm is in
safe mode (no strip) and the fallback is retried every ``retry_interval`` seconds. Every strip is
built with the replanner's joint speed limit (:class:`~elastic.control.planning.StripFactory`).

Goal occupied: when the fallback fails while the goal is in collision (the strip broke with
:data:`elastic.strip.status.BROKEN_GOAL`, an obstacle on or about to reach the goal, or the goal
configuration is in collision now or was in the scene the plan was made on, which for a plan
made beside the loop is older), no planner can reach it: the replanner waits, and says so
once (``goal_occupied``, instead of ``fallback_failed``); its retries emit nothing while the goal
stays occupied. A strip broken only by the occupied goal is kept, updated every tick and followed
as far as it is certified (as when blocked ahead), so the arm waits near the goal instead of where
the goal was covered, and is followed in full again once the goal clears.

Plans (the first, and each fallback) are requests (:mod:`elastic.control.planning`). With
``fallback_mode="sync"`` (the default) the tick that asks makes the plan and waits for it. With
"process" or "thread" a worker beside the loop makes it (:mod:`elastic.control.plan_worker`) and
the tick returns at once: meanwhile there is no strip (a strip broken only by the occupied goal is
kept), so the arm holds or evades with certified motions as in safe mode. A plan is usable from
the first tick whose snapshot is at least its wall-clock latency after the request's. It is then
re-certified: the strip the worker built on it where it was made (a plan broken there already is
a failure, as in sync mode) is attached at the current ``q_now``, the gap to the plan's start
bridged, and updated against the current scene with its predicted obstacles. If that breaks, the
plan is stale: it is discarded (``plan_stale``) and asked for again from ``q_now``. A newer
request cancels an outdated one.
"""

from __future__ import annotations

import time

from numpy.typing import NDArray

from elastic.control.events import Event
from elastic.control.plan_service import make_planning
from elastic.control.planning import PlanOutcome, PlanRequest, StripFactory
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from elastic.planners.protocol import Planner
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import BROKEN_GOAL, StripStatus


class PlanHandler:
    """The strip of a replanner and the plans that make it (module docstring).

    Args:
        arm: the robot.
        goal: ``(n,)`` the goal (rad).
        planner: plans the first trajectory.
        fallback: plans whenever the strip breaks (None: no fallback).
        params: the replanner's tunables.

    Counters (ints): ``plans``, ``breaks``, ``fallbacks``, ``fallback_failures``, ``goal_waits``,
    ``stale_plans`` (see :class:`~elastic.control.replanner.Replanner`).
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: NDArray,
        planner: Planner,
        fallback: Planner | None,
        params: ReplannerParams,
    ) -> None:
        self.arm, self.goal, self.planner, self.fallback, self.params = (
            arm, goal, planner, fallback, params,
        )  # fmt: skip
        self.factory = StripFactory(params.strip, params.max_joint_speed)
        self.strip: ElasticStrip | None = None
        self.trajectory: Trajectory | None = None
        self.status: StripStatus | None = None
        self.plans = self.breaks = self.fallbacks = 0
        self.fallback_failures = self.goal_waits = self.stale_plans = 0
        self._pending = 0.0  # s since the strip was last updated
        self._started = False
        self._retry_at = 0.0
        self._goal_wait = False  # following a strip broken only by an occupied goal
        self._waiting = False  # the goal is occupied and goal_occupied was emitted
        self._now = 0.0  # the replanner's clock at the current tick's snapshot (s)
        self._time = 0.0  # the replanner's clock at the end of the current tick (s)
        self._requests = 0  # plan requests made (their ids)
        self._asked: tuple[str, ElasticStrip | None] | None = None  # (why, old strip) of it
        planners = {"planner": planner}
        if fallback is not None:
            planners["fallback"] = fallback
        self.planning = make_planning(planners, arm, params.fallback_mode, self.factory)

    @property
    def asked(self) -> bool:
        """A plan has been asked for and is not yet used."""
        return self._asked is not None

    # ------------------------------------------------------------------ per tick
    def begin(self, q0: NDArray, scene: Scene, dt: float, now: float, events: list[Event]) -> None:
        """Start a tick of ``dt`` s whose snapshot is at ``now`` (s, the replanner's clock): the
        first plan is asked for, or an outstanding plan is used once usable."""
        self._now, self._time = now, now + dt
        if not self._started:
            self._started = True
            self._request("planner", q0, scene, events, "the first plan")
        else:
            self._pending += dt
            self._collect(q0, scene, events)

    def advance(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        """Update the strip (or retry the fallback in safe mode); replan when it breaks."""
        if self.strip is not None:
            if self._pending > 0.0:
                self.status = self.strip.update(scene, q0, self._pending)
                self._pending = 0.0
            status = self.status
            assert status is not None
            if not status.broken:  # ok, or blocked ahead by prediction: follow what is certified
                self._goal_wait = self._waiting = False
                return
            if status.reason == BROKEN_GOAL and (self._goal_wait or self._asked is not None):
                if self._asked is None and self._time >= self._retry_at:
                    old = self.strip
                    self._request("fallback", q0, scene, events, "retry: the goal is occupied", old)
                return
            self._goal_wait = False
            self.breaks += 1
            why = f"strip broken: {status.reason}"
            events.append(Event("strip_broken", self._time, why, reason=status.reason,
                                node=status.node, clearance=status.min_clearance))  # fmt: skip
            self._request("fallback", q0, scene, events, why, self.strip)
        elif self._started and self._asked is None and self._time >= self._retry_at:
            self._request("fallback", q0, scene, events, "retry after a failed fallback")

    def close(self) -> None:
        """Forget the outstanding request and stop the plan service (idempotent)."""
        self._asked = None
        self.planning.close()

    # ------------------------------------------------------------------ requests
    def _request(
        self, role: str, q0: NDArray, scene: Scene, events: list[Event], why: str,
        old: ElasticStrip | None = None,
    ) -> None:  # fmt: skip
        """Ask for a plan from ``q0`` on ``scene`` (``old``: the strip it replaces, kept and
        followed as far as certified meanwhile only when broken by the occupied goal); a sync
        plan is collected at once."""
        self.strip = old if old is not None and old.status.reason == BROKEN_GOAL else None
        if role == "fallback" and self.fallback is None:
            self._retry_at = self._time + self.params.retry_interval
            self._failed(old, scene, events, why, "no fallback planner", None, None)
            return
        self._requests += 1
        self._asked = (why, old)
        check = self.params.fallback_mode != "sync"
        self.planning.submit(
            PlanRequest(self._requests, role, q0, self.goal, scene, self._now,
                        time.perf_counter(), check)
        )  # fmt: skip
        self._collect(q0, scene, events)

    def _collect(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        """Use the outstanding plan once it is usable (:mod:`elastic.control.planning`): build a
        strip on it from ``q0`` against ``scene``; a stale plan is asked for again, a failed one
        falls back (the first plan) or leads to safe mode or a wait (:meth:`_failed`)."""
        got = self.planning.poll(self._now)
        if got is None:
            return
        request, outcome = got
        assert self._asked is not None
        (why, old), self._asked = self._asked, None
        if outcome.error is not None:
            raise outcome.error
        name = type(self.planner if request.role == "planner" else self.fallback).__name__
        reason = outcome.reason
        if outcome.trajectory is not None:
            reason = self._build(outcome.trajectory, q0, scene, outcome.strip)
            if reason is None:
                self._planned(request, outcome, name, why, events)
                return
            if request.check:  # certified where it was made: the world has moved onto it
                self.stale_plans += 1
                msg = f"{name}'s plan is stale, planning again: {reason}"
                events.append(
                    Event("plan_stale", self._time, msg, reason=reason, planner=name,
                          seconds=outcome.seconds)
                )  # fmt: skip
                self._request(request.role, q0, scene, events, why, old)
                return
        if request.role == "planner":
            self._request("fallback", q0, scene, events, f"{name} failed: {reason}")
            return
        self._retry_at = self._time + self.params.retry_interval
        self._failed(old, scene, events, why, reason, name, outcome.seconds, request.scene)

    def _planned(
        self, request: PlanRequest, outcome: PlanOutcome, name: str, why: str,
        events: list[Event],
    ) -> None:  # fmt: skip
        """The event of a plan that is now followed (with its delay in simulated time when it
        was made beside the loop)."""
        assert outcome.trajectory is not None
        msg = f"{name} planned {len(outcome.trajectory)} rows in {outcome.seconds * 1e3:.1f} ms"
        if request.check:
            msg += f", used {self._now - request.sim_time:.2f} s after the request"
        if request.role == "planner":
            events.append(Event("plan", self._time, msg, planner=name, seconds=outcome.seconds))
            return
        self.fallbacks += 1
        events.append(
            Event("fallback_planned", self._time, f"{msg} ({why})", reason=why, planner=name,
                  seconds=outcome.seconds)
        )  # fmt: skip

    def _build(
        self, traj: Trajectory, q0: NDArray, scene: Scene, strip: ElasticStrip | None = None
    ) -> str | None:
        """Build a strip on ``traj`` (or take ``strip``, built on it where it was planned) and
        attach it at ``q0`` against ``scene`` (the gap to the plan's start bridged or the strip
        broken, :meth:`ElasticStrip.update`); returns the break reason, or None if ok."""
        if strip is None:
            try:
                strip = self.factory.build(self.arm, traj)
            except InputError as exc:  # e.g. more rows than max_nodes: the plan is unusable
                return f"the strip cannot take the new plan: {exc}"
        status = strip.update(scene, q0, 0.0)
        self._pending = 0.0
        if status.broken:
            return f"the strip built on the new plan is broken: {status.reason}"
        self.strip, self.trajectory, self.status = strip, traj, status
        self.plans += 1
        self._waiting = False
        return None

    def _failed(
        self,
        old: ElasticStrip | None,
        scene: Scene,
        events: list[Event],
        why: str,
        reason: str | None,
        name: str | None,
        seconds: float | None,
        planned_on: Scene | None = None,
    ) -> None:
        """After a failed fallback: wait for an occupied goal (``goal_occupied`` once per wait),
        else safe mode (``fallback_failed``). A strip broken only by the occupied goal is kept.
        The goal is occupied when in collision now or in ``planned_on``, the scene the failed
        plan was made on (a plan beside the loop fails on the scene of its request)."""
        self._goal_wait = old is not None and old.status.reason == BROKEN_GOAL
        self.strip = old if self._goal_wait else None
        interval = self.params.retry_interval
        occupied = self._goal_in_collision(scene) or (
            planned_on is not None and self._goal_in_collision(planned_on)
        )
        if self._goal_wait or occupied:
            if not self._waiting:
                self._waiting = True
                self.goal_waits += 1
                where = "following the strip's certified part" if self._goal_wait else "safe mode"
                msg = (
                    f"goal occupied, waiting ({where}, retry every {interval:g} s): "
                    f"fallback failed ({reason})"
                )
                events.append(Event("goal_occupied", self._time, msg, reason=reason,
                                    planner=name, seconds=seconds))  # fmt: skip
            return
        self._waiting = False
        self.fallback_failures += 1
        msg = f"fallback failed ({reason}) after: {why}; safe mode, retry in {interval:g} s"
        events.append(
            Event("fallback_failed", self._time, msg, reason=reason, planner=name, seconds=seconds)
        )

    def _goal_in_collision(self, scene: Scene) -> bool:
        """The goal configuration is in collision with the current snapshot (nan counts)."""
        return len(scene) > 0 and not float(scene.clearance(self.arm, self.goal)) > 0.0
