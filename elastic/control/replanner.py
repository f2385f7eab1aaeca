"""The real-time replanning loop: follow an elastic strip, fall back to a global planner, stay safe.

One :meth:`Replanner.step` is one control tick. It keeps the strip attached to the measured
configuration, replans with the fallback when the strip breaks, and returns a :class:`Command`: the
configuration to be at ``dt`` seconds later. Every commanded motion is certified collision-free
over the tick against *any* obstacle motion whose speed stays below the scene's fastest obstacle
(not only the constant-velocity prediction) by :func:`~elastic.planners.certify.certify_motion`;
when no motion can be certified the arm holds still. The tunables are one
:class:`~elastic.params.ReplannerParams`.

Per tick, in order:

1. Goal: when ``max_k |q_now,k - goal_k| < goal_tolerance`` the candidate motion is the
   (clamped) last step onto the goal; ``goal_reached`` is emitted once per arrival and ``done``
   becomes True. The strip is not updated while the arm rests at the goal.
2. Strip: otherwise the strip is updated, or replanned when it breaks, or the fallback retried
   in safe mode (:mod:`elastic.control.plan_handling`: blocked ahead, a strip broken only by an
   occupied goal, and the plans made beside the loop are there).
3. Follow: the candidate is the farthest point along the strip's piecewise-linear path inside the
   max-norm ball ``|q - q_now|_inf <= s`` around ``q_now`` (the goal if it is inside): where the
   path leaves the ball for the last time, so wiggles of the strip smaller than a step are cut. With
   ``s = max_joint_speed dt clip(c / slow_distance, min_speed_fraction, 1)`` and ``c`` the smallest
   strip clearance among the nodes reached.
4. Evasion: when obstacles close in on ``q_now`` (holding still is predicted to lose clearance
   below ``evade_distance``), the candidate is not simply certified: the candidates of
   :mod:`elastic.control.evasion` (the strip's step, the repulsive direction, joint motions,
   holding, the
   last dodge) are ranked by their predicted clearance, and the first that certifies is taken.
   The mode is ``evade`` when the motion taken is not the strip's step or holding. Right after
   an evading tick the strip's step is taken outright only if, kept for ``evade_horizon``, it is
   predicted to stay above ``evade_distance`` or above the clearance at ``q_now``
   (:func:`elastic.control.evasion.losing`): a step back toward the disc just dodged is ranked with
   the
   other candidates instead (no follow/evade alternation).
5. Certification (:mod:`elastic.control.motion`): the chosen motion ``q_now -> q`` must pass
   :func:`~elastic.planners.certify.certify_motion`; if not it is halved (``max_halvings`` times),
   then
   the other candidates are tried. If none passes, the same candidates are tried against the
   constant-velocity prediction only (``certify_path(arm, scene, [q_now, q], [0, dt])``,
   certificate "predicted": the robust test refuses every motion that cannot outrun a worst-case
   approach, even one away from a fast obstacle); then the arm holds (``hold``, certificate
   "none"). The common case costs no geometry call: with ``D = sum_k R_k |q_k - q_now,k|`` the
   motion is certified outright when ``D + v_max dt + margin < rho_0``. A nan clearance anywhere
   counts as collision.

Joint limits: the goal must be inside them (``InputError``). Every certificate measures a
configuration outside them at clearance ``-inf``
(:meth:`elastic.geometry.clearance.ClearanceKernel.clearance`), and the candidates are projected
onto the
limits' box, so from a ``q_now`` inside the limits no command leaves them (the box is convex:
the motion between two configurations in it stays in it); from a ``q_now`` outside them nothing
certifies and the arm holds. With ``self_collision`` the self-distance is a term of the same
clearance, so every command is certified against it too.

Plans (the first, and each fallback) are requests (:mod:`elastic.control.planning`), made inside
the tick that asks (``fallback_mode="sync"``, the default, deterministic) or beside the loop
(``"process"``, a forked process, or ``"thread"``; :mod:`elastic.control.plan_worker`), when the
tick returns at once and meanwhile the arm holds or evades with certified motions as in safe mode
(``hold`` says "waiting for a plan"), as :mod:`elastic.control.plan_handling` says.
:meth:`Replanner.catch_up` keeps a loop that runs ahead of real time from seeing a plan late.
:meth:`Replanner.close` (or ``with Replanner(...) as r:``) stops the worker; nothing it started
outlives it.

The joint speed limit is one value, ``max_joint_speed``: the commanded motions and the strips'
time stamps (every strip, in the loop or in the worker, is built with it) use it alike. Under
rate limits every command is filtered and certified again (:mod:`elastic.control.limited_command`).

Lookahead (``lookahead=``, on by default with :class:`~elastic.spacetime.params.LookaheadParams`):
the motion chosen in step 5 is taken only with a certified continuation over ``horizon`` s from
it, clear of the prediction inflated by the margin δ(τ); otherwise the arm follows the
continuation it has, or an escape, or a space-time plan that may wait
(:mod:`elastic.control.lookahead`, :mod:`elastic.control.search`). ``lookahead=None`` is the
myopic controller of steps 1-5 alone, unchanged.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.control.command import Command
from elastic.control.events import Event
from elastic.control.limited_command import LimitedCommands
from elastic.control.lookahead import Lookahead
from elastic.control.motion import choose_motion, follow_step
from elastic.control.plan_handling import PlanHandler
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from elastic.planners.protocol import Planner
from elastic.planners.trajectory import Trajectory
from elastic.spacetime.params import LookaheadParams
from elastic.spacetime.timed import TimedMotion
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import StripStatus
from elastic.validate import as_config, positive


class Replanner:
    """Follows an elastic strip toward ``goal``, with a global fallback and a safe mode.

    Args:
        arm: the robot.
        goal: ``(n,)`` goal configuration (rad).
        planner: plans the first trajectory: ``.plan(start, goal, scene) -> Trajectory``, raising
            :class:`~elastic.errors.PlanningError`.
        fallback: the same contract; plans whenever the strip breaks (None: no fallback).
        params: the tunables (default :class:`~elastic.params.ReplannerParams`).
        lookahead: the lookahead's tunables (default ``LookaheadParams()``: on), or None for the
            myopic controller (every step certified for one tick only).
        **overrides: fields of :class:`~elastic.params.ReplannerParams` replacing those of
            ``params`` (e.g. ``max_joint_speed=1.0``, ``strip=StripParams(predict=False)``).

    Raises:
        UnknownOptionError: an unknown keyword (the message lists the valid ones).
        InputError: a bad value.

    Counters (read-only ints): ``plans``, ``breaks``, ``fallbacks``, ``fallback_failures``
    (failures reported by a ``fallback_failed`` event), ``goal_waits`` (``goal_occupied``
    events), ``evasions``, ``holds``, ``stale_plans`` (``plan_stale`` events, a plan made beside
    the loop), ``invariant_losses`` (``lookahead_lost`` events).

    With ``fallback_mode`` "process" or "thread" it owns a worker process (or thread): close it
    (:meth:`close`, or use it as a context manager); one that is garbage-collected unclosed stops
    its worker then.
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        planner: Planner,
        fallback: Planner | None,
        params: ReplannerParams | None = None,
        lookahead: LookaheadParams | None = LookaheadParams(),  # noqa: B008 (frozen)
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
        jit.warm_up()  # every compiled kernel before the first tick (and the planner process)

        self._time = 0.0
        self._done = False
        self._mode = "none"  # no command yet
        self._clearance = math.nan
        self._last_step = np.zeros(arm.n)  # q - q_now of the last command
        self.evasions = 0
        self.holds = 0
        self._closed = False
        self._plans = PlanHandler(arm, self.goal, planner, fallback, self.params)
        weakref.finalize(self, self._plans.close)  # a replanner never closed stops its worker
        self._lookahead: Lookahead | None = None
        if lookahead is not None:
            self._lookahead = Lookahead(arm, self.goal, lookahead, self.params, self._plans.factory)
            weakref.finalize(self, self._lookahead.close)
        self._limits = LimitedCommands(arm, self.goal, self.params) if arm.rate_limited else None

    # ------------------------------------------------------------------ recorder-facing state
    @property
    def max_joint_speed(self) -> float:
        """The speed limit of every joint (rad/s): ``params.max_joint_speed``."""
        return self.params.max_joint_speed

    @property
    def strip(self) -> ElasticStrip | None:
        """The current strip, or None (before the first plan, or in safe mode)."""
        return self._plans.strip

    @property
    def trajectory(self) -> Trajectory | None:
        """The trajectory the current strip was built on (the last successful plan)."""
        return self._plans.trajectory

    @property
    def status(self) -> StripStatus | None:
        """The strip's last status (None before any strip)."""
        return self._plans.status

    @property
    def plans(self) -> int:
        """Plans followed (the first and the fallbacks')."""
        return self._plans.plans

    @property
    def breaks(self) -> int:
        """Strip breaks (``strip_broken`` events)."""
        return self._plans.breaks

    @property
    def fallbacks(self) -> int:
        """Fallback plans followed (``fallback_planned`` events)."""
        return self._plans.fallbacks

    @property
    def fallback_failures(self) -> int:
        """Failures reported by a ``fallback_failed`` event."""
        return self._plans.fallback_failures

    @property
    def goal_waits(self) -> int:
        """Waits for an occupied goal (``goal_occupied`` events)."""
        return self._plans.goal_waits

    @property
    def stale_plans(self) -> int:
        """Plans made beside the loop and stale on arrival (``plan_stale`` events)."""
        return self._plans.stale_plans

    @property
    def lookahead(self) -> LookaheadParams | None:
        """The lookahead's tunables (None: the myopic controller)."""
        return None if self._lookahead is None else self._lookahead.params

    @property
    def continuation(self) -> TimedMotion | None:
        """The last command's certified continuation, times from that tick's snapshot (None
        with the lookahead off, or when the last tick lost the invariant)."""
        return None if self._lookahead is None else self._lookahead.continuation

    @property
    def invariant_losses(self) -> int:
        """Ticks that started a loss of the lookahead invariant (``lookahead_lost`` events)."""
        return 0 if self._lookahead is None else self._lookahead.losses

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
        """The last command's mode: "follow", "goal", "evade", "hold" or "continue" (the
        lookahead's stored continuation followed) ("none" before any)."""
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
        now = self._time  # the snapshot's time
        self._time += dt
        events: list[Event] = []
        self._plans.begin(q0, scene, dt, now, events)

        candidate, preferred, rho0 = self._preferred(q0, scene, dt, events)
        if rho0 is None:
            rho0 = float(scene.clearance(self.arm, q0))
        self._clearance = rho0
        keep = self._last_step if self._mode == "evade" else None
        q, mode, certificate = choose_motion(
            self.arm, scene, q0, dt, rho0, self.params, candidate, preferred, keep
        )
        if self._lookahead is not None:
            status = self.status
            troubled = not self._done and (self.strip is None or status is None or not status.ok)
            q, mode, certificate = self._lookahead.step(
                q0, scene, dt, now, rho0, (q, mode, certificate), self.strip, troubled, events
            )
        if self._limits is not None:
            q, mode, certificate = self._limits.apply(scene, q0, dt, rho0, (q, mode, certificate))
        self._report(mode, certificate, preferred, rho0, events)
        self._mode = mode
        self._last_step = q - q0
        return Command(q, (q - q0) / dt, self.status, tuple(events), mode, certificate, rho0)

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
        self._plans.advance(q0, scene, events)
        strip = self._plans.strip
        if strip is None:
            return q0.copy(), "hold", None
        k = max(strip.certified_nodes, 1)  # all nodes when ok; the certified prefix when blocked
        candidate = follow_step(strip.configs[:k], strip.clearance[:k], q0, limit, self.params)
        rho0 = float(strip.clearance[0])
        far = rho0 >= strip.params.influence_distance
        rho: float | None = rho0
        if far and scene.has_polygons:
            rho = None  # far from polygons the strip keeps lower bounds: measure q_now
        blocked = self.status is not None and not self.status.ok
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
            elif preferred == "hold" and self.strip is None:
                why = "waiting for a plan" if self._plans.asked else "no strip (safe mode)"
            elif preferred == "hold":
                why = f"strip {self.status.reason if self.status else 'not ready'}"
            else:
                why = "holding still is predicted safest"
            events.append(Event("hold", self._time, f"holding: {why}", reason=why, clearance=rho0))

    def measure_rates(self, velocity: ArrayLike, acceleration: ArrayLike) -> None:
        """The arm's measured velocity and acceleration, for the rate limits' filter
        (:class:`~elastic.control.limited_command.LimitedCommands`; ignored without limits)."""
        if self._limits is not None:
            self._limits.measure(velocity, acceleration)

    def retarget(self, q_now: ArrayLike, dt: float, latest: bool) -> NDArray:
        """A command taken again from ``q_now`` under rate limits, when it arrives late
        (:meth:`~elastic.control.limited_command.LimitedCommands.retarget`); ``q_now`` without."""
        q0 = as_config(q_now, self.arm.n, "q_now")
        return q0.copy() if self._limits is None else self._limits.retarget(q0, dt, latest)

    # ------------------------------------------------------------------ background planning
    def catch_up(self) -> float:
        """Between ticks, in a loop that runs faster than real time: wait on the wall clock until
        the outstanding asynchronous plan is done, or until the wall time since its request has
        caught up with the replanner's clock since it, whichever comes first; returns the
        seconds waited (0 in sync mode or with no plan outstanding). The plan then becomes
        usable its own wall-clock duration after its request in simulated time, not later
        (:mod:`elastic.control.planning`)."""
        waited = self._plans.planning.catch_up(self._time)
        search = None if self._lookahead is None else self._lookahead.search
        return waited + (0.0 if search is None else search.catch_up(self._time))

    @property
    def planning(self) -> bool:
        """A plan has been asked for and is not yet used (always False in sync mode between
        ticks)."""
        return self._plans.asked

    def close(self) -> None:
        """Stop the planner's worker ("process" or "thread" mode; idempotent). Nothing it
        started keeps running (a thread finishes its plan first, a process is terminated at
        once); :meth:`step` raises after this."""
        self._closed = True
        self._plans.close()
        if self._lookahead is not None:
            self._lookahead.close()

    def __enter__(self) -> Replanner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
