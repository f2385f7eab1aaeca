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
   configuration is in collision now), no planner can reach it: the replanner waits, and says so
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
   The mode is ``evade`` when the motion taken is not the strip's step or holding.
5. Certification (:mod:`elastic.motion`): the chosen motion ``q_now -> q`` must pass
   :func:`~elastic.certify.certify_motion`; if not it is halved (``max_halvings`` times), then
   the other candidates are tried. If none passes, the same candidates are tried against the
   constant-velocity prediction only (``certify_path(arm, scene, [q_now, q], [0, dt])``,
   certificate "predicted": the robust test refuses every motion that cannot outrun a worst-case
   approach, even one away from a fast obstacle); then the arm holds (``hold``, certificate
   "none"). The common case costs no geometry call: with ``D = sum_k R_k |q_k - q_now,k|`` the
   motion is certified outright when ``D + v_max dt + margin < rho_0``. A nan clearance anywhere
   counts as collision.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic._validate import as_config, positive
from elastic.arm import PlanarArm
from elastic.errors import InputError, PlanningError
from elastic.events import Event
from elastic.motion import choose_motion, follow_step
from elastic.params import ReplannerParams
from elastic.scene import Scene
from elastic.status import BROKEN_GOAL, StripStatus
from elastic.strip import ElasticStrip
from elastic.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class Command:
    """What the replanner asks for this tick.

    Attributes:
        q: ``(n,)`` configuration to be at after ``dt`` (rad); ``|q - q_now|_inf <= v dt``.
        qdot: ``(n,)`` joint velocity ``(q - q_now) / dt`` (rad/s).
        status: the strip's status this tick, or None before any strip exists.
        events: the :class:`~elastic.events.Event` records of this tick, in order.
        mode: "follow" (along the strip), "goal" (at the goal), "evade" or "hold".
        certificate: how the motion ``q_now -> q`` was certified, one of
            :data:`elastic.motion.CERTIFICATES`:
            "robust" (:func:`~elastic.certify.certify_motion`: free for any obstacle motion at
            speed <= v_max), "predicted" (``certify_path`` with times ``[0, dt]``: free if the
            obstacles keep their velocities; used only when no robust motion exists) or "none"
            (a forced hold).
        clearance: clearance at ``q_now`` (length units).
    """

    q: NDArray
    qdot: NDArray
    status: StripStatus | None
    events: tuple[Event, ...]
    mode: str
    certificate: str
    clearance: float

    @property
    def certified(self) -> bool:
        """The motion passed a certificate ("robust" or "predicted")."""
        return self.certificate != "none"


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
    events), ``evasions``, ``holds``.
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
        self.goal = as_config(goal, arm.n, "goal").copy()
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
        q0 = as_config(q_now, self.arm.n, "q_now")
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        dt = positive(dt, "dt")
        self._time += dt
        events: list[Event] = []
        if not self._started:
            self._started = True
            self._initial_plan(q0, scene, events)
        else:
            self._pending += dt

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
                why = "no strip (safe mode)"
            elif preferred == "hold":
                why = f"strip {self._status.reason if self._status else 'not ready'}"
            else:
                why = "holding still is predicted safest"
            events.append(Event("hold", self._time, f"holding: {why}", reason=why, clearance=rho0))

    # ------------------------------------------------------------------ planning
    def _build(self, traj: Trajectory, q0: NDArray, scene: Scene) -> str | None:
        """Build a strip on ``traj`` and attach it; returns the break reason, or None if ok."""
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

    def _plan_with(self, planner: Any, q0: NDArray, scene: Scene) -> tuple[Any, float, str | None]:
        """``(trajectory or None, seconds, failure reason or None)``."""
        t0 = time.perf_counter()
        try:
            traj = planner.plan(q0, self.goal, scene)
        except PlanningError as exc:
            return None, time.perf_counter() - t0, exc.reason
        seconds = time.perf_counter() - t0
        if not isinstance(traj, Trajectory):
            raise InputError(f"{type(planner).__name__}.plan returned {type(traj).__name__}")
        return traj, seconds, None

    def _initial_plan(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        name = type(self.planner).__name__
        traj, seconds, reason = self._plan_with(self.planner, q0, scene)
        if traj is not None:
            reason = self._build(traj, q0, scene)
            if reason is None:
                msg = f"{name} planned {len(traj)} rows in {seconds * 1e3:.1f} ms"
                events.append(Event("plan", self._time, msg, planner=name, seconds=seconds))
                return
        self._run_fallback(q0, scene, events, f"{name} failed: {reason}")

    def _run_fallback(self, q0: NDArray, scene: Scene, events: list[Event], why: str) -> None:
        """Plan with the fallback; on failure enter safe mode (or wait) and schedule a retry."""
        old = self._strip
        self._strip = None
        if self.fallback is None:
            reason: str | None = "no fallback planner"
            name, seconds = None, None
        else:
            name = type(self.fallback).__name__
            traj, seconds, reason = self._plan_with(self.fallback, q0, scene)
            if traj is not None:
                reason = self._build(traj, q0, scene)
                if reason is None:
                    self.fallbacks += 1
                    msg = f"{name} planned {len(traj)} rows in {seconds * 1e3:.1f} ms ({why})"
                    events.append(
                        Event(
                            "fallback_planned",
                            self._time,
                            msg,
                            reason=why,
                            planner=name,
                            seconds=seconds,
                        )
                    )
                    return
        self._retry_at = self._time + self.params.retry_interval
        self._failed(old, scene, events, why, reason, name, seconds)

    def _failed(
        self,
        old: ElasticStrip | None,
        scene: Scene,
        events: list[Event],
        why: str,
        reason: str | None,
        name: str | None,
        seconds: float | None,
    ) -> None:
        """After a failed fallback: wait for an occupied goal (``goal_occupied`` once per wait),
        else safe mode (``fallback_failed``). A strip broken only by the occupied goal is kept."""
        self._goal_wait = old is not None and old.status.reason == BROKEN_GOAL
        if self._goal_wait:
            self._strip = old
        interval = self.params.retry_interval
        if self._goal_wait or self._goal_in_collision(scene):
            if not self._waiting:
                self._waiting = True
                self.goal_waits += 1
                where = "following the strip's certified part" if self._goal_wait else "safe mode"
                msg = (
                    f"goal occupied, waiting ({where}, retry every {interval:g} s): "
                    f"fallback failed ({reason})"
                )
                events.append(
                    Event(
                        "goal_occupied",
                        self._time,
                        msg,
                        reason=reason,
                        planner=name,
                        seconds=seconds,
                    )
                )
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
            if self._goal_wait and status.reason == BROKEN_GOAL:
                if self._time >= self._retry_at:
                    self._run_fallback(q0, scene, events, "retry: the goal is occupied")
                return
            self._goal_wait = False
            self.breaks += 1
            events.append(
                Event(
                    "strip_broken",
                    self._time,
                    f"strip broken: {status.reason}",
                    reason=status.reason,
                    node=status.node,
                    clearance=status.min_clearance,
                )
            )
            self._run_fallback(q0, scene, events, f"strip broken: {status.reason}")
        elif self._started and self._time >= self._retry_at:
            self._run_fallback(q0, scene, events, "retry after a failed fallback")

    # ------------------------------------------------------------------ motion
