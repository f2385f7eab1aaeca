"""The real-time replanning loop: follow an elastic strip, fall back to a global planner, stay safe.

One :meth:`Replanner.step` is one control tick. It keeps the strip attached to the measured
configuration, replans with the fallback when the strip breaks, and returns a :class:`Command`: the
configuration to be at ``dt`` seconds later. Every commanded motion is certified collision-free
over the tick against *any* obstacle motion whose speed stays below the scene's fastest obstacle
(not only the constant-velocity prediction) by :func:`~elastic.certify.certify_motion`; when no
motion can be certified the arm holds still. The tunables are one
:class:`~elastic.params.ReplannerParams`.

Per tick, in order:

1. Goal: when ``max_k |q_now,k - goal_k| < goal_tolerance`` the candidate motion is the
   (clamped) last step onto the goal; ``goal_reached`` is emitted once per arrival and ``done``
   becomes True. The strip is not updated while the arm rests at the goal.
2. Strip: otherwise ``strip.update(scene, q_now, dt)``. When it is blocked ahead (a node in
   collision with the predicted obstacles only, :data:`elastic.status.BLOCKED_AHEAD`) it is kept
   and only its certified prefix is followed (or the arm holds). When it breaks, the fallback plans
   from ``q_now`` on the current scene and a new strip is built (``strip_broken``, then
   ``fallback_planned`` or ``fallback_failed``). After a failure the arm is in safe mode (no strip)
   and the fallback is retried every ``retry_interval`` seconds.
   Goal occupied: when the fallback fails while the goal is in collision (the strip broke with
   :data:`elastic.status.BROKEN_GOAL`, an obstacle on or about to reach the goal, or the goal
   configuration is in collision now or was in the scene the plan was made on, which for a plan
   made beside the loop is older), no planner can reach it: the replanner waits, and says so
   once (``goal_occupied``, instead of ``fallback_failed``); its retries emit nothing while the
   goal stays occupied. A strip broken only by the occupied goal is kept, updated every tick and
   followed as far as it is certified (as when blocked ahead), so the arm waits near the goal
   instead of where the goal was covered, and is followed in full again once the goal clears.
3. Follow: the candidate is the farthest point along the strip's piecewise-linear path inside the
   max-norm ball ``|q - q_now|_inf <= s`` around ``q_now`` (the goal if it is inside): where the
   path leaves the ball for the last time, so wiggles of the strip smaller than a step are cut. With
   ``s = max_joint_speed dt clip(c / slow_distance, min_speed_fraction, 1)`` and ``c`` the smallest
   strip clearance among the nodes reached.
4. Evasion: when obstacles close in on ``q_now`` (holding still is predicted to lose clearance
   below ``evade_distance``), the candidate is not simply certified: the candidates of
   :mod:`elastic.evasion` (the strip's step, the repulsive direction, joint motions, holding, the
   last dodge) are ranked by their predicted clearance, and the first that certifies is taken.
   The mode is ``evade`` when the motion taken is not the strip's step or holding. Right after
   an evading tick the strip's step is taken outright only if, kept for ``evade_horizon``, it is
   predicted to stay above ``evade_distance`` or above the clearance at ``q_now``
   (:func:`elastic.evasion.losing`): a step back toward the disc just dodged is ranked with the
   other candidates instead (no follow/evade alternation).
5. Certification (:mod:`elastic.motion`): the chosen motion ``q_now -> q`` must pass
   :func:`~elastic.certify.certify_motion`; if not it is halved (``max_halvings`` times), then
   the other candidates are tried. If none passes, the same candidates are tried against the
   constant-velocity prediction only (``certify_path(arm, scene, [q_now, q], [0, dt])``,
   certificate "predicted": the robust test refuses every motion that cannot outrun a worst-case
   approach, even one away from a fast obstacle); then the arm holds (``hold``, certificate
   "none"). The common case costs no geometry call: with ``D = sum_k R_k |q_k - q_now,k|`` the
   motion is certified outright when ``D + v_max dt + margin < rho_0``. A nan clearance anywhere
   counts as collision.

Joint limits: the goal must be inside them (``InputError``). Every certificate measures a
configuration outside them at clearance ``-inf``
(:meth:`elastic.clearance.ClearanceKernel.clearance`), and the candidates are projected onto the
limits' box, so from a ``q_now`` inside the limits no command leaves them (the box is convex:
the motion between two configurations in it stays in it); from a ``q_now`` outside them nothing
certifies and the arm holds. With ``self_collision`` the self-distance is a term of the same
clearance, so every command is certified against it too.

Plans (the first, and each fallback) are requests (:mod:`elastic.planning`). With
``fallback_mode="sync"`` (the default) the tick that asks makes the plan and waits for it. With
``"async"`` a worker beside the loop makes it (:mod:`elastic.plan_worker`; a forked process by
default) and the tick returns at once: meanwhile there is no strip (a strip broken only by the
occupied goal is kept), so the arm holds or evades with certified motions as in safe mode
(``hold`` says "waiting for a plan"), and every tick looks for the outcome without waiting. A
plan is usable from the first tick whose snapshot is at least its wall-clock latency after the
request's (:meth:`Replanner.catch_up` keeps a loop that runs ahead of real time from seeing it
late). It is then re-certified: the strip the worker built on it where it was made (a plan
broken there already is a failure, as in sync mode) is attached at the current ``q_now``, the
gap to the plan's start bridged, and updated against the current scene with its predicted
obstacles. If that breaks, the plan is stale: it is discarded (``plan_stale``) and asked for
again from ``q_now``. A newer request cancels an outdated one. :meth:`Replanner.close` (or
``with Replanner(...) as r:``) stops the worker; nothing it started outlives it.
"""

from __future__ import annotations

import math
import time
import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import _jit
from elastic._validate import as_config, positive
from elastic.arm import PlanarArm
from elastic.command import Command
from elastic.errors import InputError
from elastic.events import Event
from elastic.motion import choose_motion, follow_step
from elastic.params import ReplannerParams
from elastic.plan_worker import ProcessWorker, ThreadWorker
from elastic.planning import AsyncPlanning, Planning, PlanOutcome, PlanRequest, SyncPlanning
from elastic.scene import Scene
from elastic.status import BROKEN_GOAL, StripStatus
from elastic.strip import ElasticStrip
from elastic.trajectory import Trajectory


class Replanner:
    """Follows an elastic strip toward ``goal``, with a global fallback and a safe mode.

    Args:
        arm: the robot.
        goal: ``(n,)`` goal configuration (rad).
        planner: plans the first trajectory: ``.plan(start, goal, scene) -> Trajectory``, raising
            :class:`~elastic.errors.PlanningError`.
        fallback: the same contract; plans whenever the strip breaks (None: no fallback).
        params: the tunables (default :class:`~elastic.params.ReplannerParams`).
        **overrides: fields of :class:`~elastic.params.ReplannerParams` replacing those of
            ``params`` (e.g. ``max_joint_speed=1.0``, ``strip=StripParams(predict=False)``).

    Raises:
        UnknownOptionError: an unknown keyword (the message lists the valid ones).
        InputError: a bad value.

    Counters (read-only ints): ``plans``, ``breaks``, ``fallbacks``, ``fallback_failures``
    (failures reported by a ``fallback_failed`` event), ``goal_waits`` (``goal_occupied``
    events), ``evasions``, ``holds``, ``stale_plans`` (``plan_stale`` events, async mode).

    In async mode it owns a worker process (or thread): close it (:meth:`close`, or use it as a
    context manager); one that is garbage-collected unclosed stops its worker then.
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        planner: Any,
        fallback: Any,
        params: ReplannerParams | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        self.arm = arm
        self.goal = arm.check_within_limits(goal, "goal").copy()
        self.goal.setflags(write=False)
        for name, p in (("planner", planner), ("fallback", fallback)):
            if p is None and name == "fallback":
                continue
            if not callable(getattr(p, "plan", None)):
                raise InputError(f"{name} must have a .plan(start, goal, scene) method, got {p!r}")
        self.planner = planner
        self.fallback = fallback
        base = ReplannerParams() if params is None else params
        if not isinstance(base, ReplannerParams):
            raise InputError(f"params must be a ReplannerParams, got {type(base).__name__}")
        self.params = base.replace(**overrides)
        _jit.warm_up()  # every compiled kernel before the first tick (and the planner process)

        self._strip: ElasticStrip | None = None
        self._trajectory: Trajectory | None = None
        self._status: StripStatus | None = None
        self._time = 0.0
        self._pending = 0.0  # s since the strip was last updated
        self._started = False
        self._retry_at = 0.0
        self._goal_wait = False  # following a strip broken only by an occupied goal
        self._waiting = False  # the goal is occupied and goal_occupied was emitted
        self._done = False
        self._mode = "none"  # no command yet
        self._clearance = math.nan
        self._last_step = np.zeros(arm.n)  # q - q_now of the last command
        self.plans = 0
        self.breaks = 0
        self.fallbacks = 0
        self.fallback_failures = 0
        self.goal_waits = 0
        self.evasions = 0
        self.holds = 0
        self.stale_plans = 0
        self._now = 0.0  # the replanner's clock at the current tick's snapshot (s)
        self._requests = 0  # plan requests made (their ids)
        self._asked: tuple[str, ElasticStrip | None] | None = None  # (why, old strip) of it
        self._closed = False
        self._planning = self._make_planning()
        weakref.finalize(self, self._planning.close)  # a replanner never closed stops its worker

    def _make_planning(self) -> Planning:
        planners = {"planner": self.planner}
        if self.fallback is not None:
            planners["fallback"] = self.fallback
        if self.params.fallback_mode == "sync":
            return SyncPlanning(planners, self.arm)
        worker = ProcessWorker if self.params.fallback_worker == "process" else ThreadWorker
        return AsyncPlanning(worker(planners, self.arm, self.params.strip))

    # ------------------------------------------------------------------ recorder-facing state
    @property
    def max_joint_speed(self) -> float:
        """The speed limit of every joint (rad/s): ``params.max_joint_speed``."""
        return self.params.max_joint_speed

    @property
    def strip(self) -> ElasticStrip | None:
        """The current strip, or None (before the first plan, or in safe mode)."""
        return self._strip

    @property
    def trajectory(self) -> Trajectory | None:
        """The trajectory the current strip was built on (the last successful plan)."""
        return self._trajectory

    @property
    def status(self) -> StripStatus | None:
        """The strip's last status (None before any strip)."""
        return self._status

    @property
    def done(self) -> bool:
        """True while the arm is at the goal (within ``goal_tolerance``)."""
        return self._done

    @property
    def time(self) -> float:
        """The replanner's clock (s): the sum of the ``dt`` given to :meth:`step`."""
        return self._time

    @property
    def mode(self) -> str:
        """The last command's mode: "follow", "goal", "evade" or "hold" ("none" before any)."""
        return self._mode

    @property
    def clearance(self) -> float:
        """Clearance at the last ``q_now`` (length units; nan before the first tick)."""
        return self._clearance

    # ------------------------------------------------------------------ the tick
    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> Command:
        """One control tick: the configuration to be at ``dt`` seconds after ``q_now``.

        Args:
            q_now: ``(n,)`` measured configuration (rad).
            scene: the obstacles as perceived now, with their velocities.
            dt: tick length (s, > 0).
        """
        if self._closed:
            raise InputError("this Replanner was closed: make a new one")
        q0 = as_config(q_now, self.arm.n, "q_now")
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        dt = positive(dt, "dt")
        self._now = self._time
        self._time += dt
        events: list[Event] = []
        if not self._started:
            self._started = True
            self._request("planner", q0, scene, events, "the first plan")
        else:
            self._pending += dt
            self._collect(q0, scene, events)

        candidate, preferred, rho0 = self._preferred(q0, scene, dt, events)
        if rho0 is None:
            rho0 = float(scene.clearance(self.arm, q0))
        self._clearance = rho0
        keep = self._last_step if self._mode == "evade" else None
        q, mode, certificate = choose_motion(
            self.arm, scene, q0, dt, rho0, self.params, candidate, preferred, keep
        )
        self._report(mode, certificate, preferred, rho0, events)
        self._mode = mode
        self._last_step = q - q0
        return Command(q, (q - q0) / dt, self._status, tuple(events), mode, certificate, rho0)

    def _preferred(
        self, q0: NDArray, scene: Scene, dt: float, events: list[Event]
    ) -> tuple[NDArray, str, float | None]:
        """``(target, mode, clearance at q0 or None)`` of the preferred motion (steps 1-3)."""
        limit = self.params.max_joint_speed * dt
        err = self.goal - q0  # joint values are real numbers: goal + 2 pi k is not the goal
        if np.max(np.abs(err)) < self.params.goal_tolerance:
            if not self._done:
                self._done = True
                events.append(Event("goal_reached", self._time, "arrived at the goal"))
            return q0 + np.clip(err, -limit, limit), "goal", None
        self._done = False
        self._advance_strip(q0, scene, events)
        if self._strip is None:
            return q0.copy(), "hold", None
        strip = self._strip
        k = max(strip.certified_nodes, 1)  # all nodes when ok; the certified prefix when blocked
        candidate = follow_step(strip.configs[:k], strip.clearance[:k], q0, limit, self.params)
        rho0 = float(strip.clearance[0])
        far = rho0 >= strip.params.influence_distance
        rho: float | None = rho0
        if far and scene.has_polygons:
            rho = None  # far from polygons the strip keeps lower bounds: measure q_now
        blocked = self._status is not None and not self._status.ok
        preferred = "hold" if blocked and np.array_equal(candidate, q0) else "follow"
        return candidate, preferred, rho

    def _report(
        self, mode: str, certificate: str, preferred: str, rho0: float, events: list[Event]
    ) -> None:
        """The ``evade`` event when evasion starts, the ``hold`` event when holding starts (every
        tick while nothing is certified)."""
        certified = certificate != "none"
        if mode == "evade" and self._mode != "evade":
            self.evasions += 1
            msg = f"evading: clearance {rho0:.3g} at q_now, obstacles approaching"
            events.append(Event("evade", self._time, msg, clearance=rho0))
        elif mode == "hold" and (self._mode != "hold" or not certified):
            self.holds += 1
            if not certified:
                why = "no certified motion"
            elif preferred == "hold" and self._strip is None:
                why = "waiting for a plan" if self._asked is not None else "no strip (safe mode)"
            elif preferred == "hold":
                why = f"strip {self._status.reason if self._status else 'not ready'}"
            else:
                why = "holding still is predicted safest"
            events.append(Event("hold", self._time, f"holding: {why}", reason=why, clearance=rho0))

    # ------------------------------------------------------------------ planning
    def _request(
        self, role: str, q0: NDArray, scene: Scene, events: list[Event], why: str,
        old: ElasticStrip | None = None,
    ) -> None:  # fmt: skip
        """Ask for a plan from ``q0`` on ``scene`` (``old``: the strip it replaces, kept and
        followed as far as certified meanwhile only when broken by the occupied goal); a sync
        plan is collected at once."""
        self._strip = old if old is not None and old.status.reason == BROKEN_GOAL else None
        if role == "fallback" and self.fallback is None:
            self._retry_at = self._time + self.params.retry_interval
            self._failed(old, scene, events, why, "no fallback planner", None, None)
            return
        self._requests += 1
        self._asked = (why, old)
        check = self.params.fallback_mode == "async"
        self._planning.submit(
            PlanRequest(self._requests, role, q0, self.goal, scene, self._now,
                        time.perf_counter(), check)
        )  # fmt: skip
        self._collect(q0, scene, events)

    def _collect(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        """Use the outstanding plan once it is usable (:mod:`elastic.planning`): build a strip on
        it from ``q0`` against ``scene``; a stale plan is asked for again, a failed one falls
        back (the first plan) or leads to safe mode or a wait (:meth:`_failed`)."""
        got = self._planning.poll(self._now)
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
                strip = ElasticStrip(self.arm, traj, self.params.strip)
            except InputError as exc:  # e.g. more rows than max_nodes: the plan is unusable
                return f"the strip cannot take the new plan: {exc}"
        status = strip.update(scene, q0, 0.0)
        self._pending = 0.0
        if status.broken:
            return f"the strip built on the new plan is broken: {status.reason}"
        self._strip, self._trajectory, self._status = strip, traj, status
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
        self._strip = old if self._goal_wait else None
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

    def _advance_strip(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        """Update the strip (or retry the fallback in safe mode); replan when it breaks."""
        if self._strip is not None:
            if self._pending > 0.0:
                self._status = self._strip.update(scene, q0, self._pending)
                self._pending = 0.0
            status = self._status
            assert status is not None
            if not status.broken:  # ok, or blocked ahead by prediction: follow what is certified
                self._goal_wait = self._waiting = False
                return
            if status.reason == BROKEN_GOAL and (self._goal_wait or self._asked is not None):
                if self._asked is None and self._time >= self._retry_at:
                    old = self._strip
                    self._request("fallback", q0, scene, events, "retry: the goal is occupied", old)
                return
            self._goal_wait = False
            self.breaks += 1
            why = f"strip broken: {status.reason}"
            events.append(Event("strip_broken", self._time, why, reason=status.reason,
                                node=status.node, clearance=status.min_clearance))  # fmt: skip
            self._request("fallback", q0, scene, events, why, self._strip)
        elif self._started and self._asked is None and self._time >= self._retry_at:
            self._request("fallback", q0, scene, events, "retry after a failed fallback")

    # ------------------------------------------------------------------ background planning
    def catch_up(self) -> float:
        """Between ticks, in a loop that runs faster than real time: wait on the wall clock until
        the outstanding asynchronous plan is done, or until the wall time since its request has
        caught up with the replanner's clock since it, whichever comes first; returns the
        seconds waited (0 in sync mode or with no plan outstanding). The plan then becomes
        usable its own wall-clock duration after its request in simulated time, not later
        (:mod:`elastic.planning`)."""
        return self._planning.catch_up(self._time)

    @property
    def planning(self) -> bool:
        """A plan has been asked for and is not yet used (always False in sync mode between
        ticks)."""
        return self._asked is not None

    def close(self) -> None:
        """Stop the planner's worker (async mode; idempotent). Nothing it started keeps running
        (a thread finishes its plan first, a process is terminated at once); :meth:`step`
        raises after this."""
        self._closed = True
        self._asked = None
        self._planning.close()

    def __enter__(self) -> Replanner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
