"""The lookahead invariant: every command the replanner returns has a certified continuation.

A *continuation* of a command is a :class:`~elastic.spacetime.timed.TimedMotion` (times from the
tick's snapshot) that starts at ``q_now = q0``, is at the commanded configuration at ``dt``, and
covers at least ``dt + H`` s (``H = horizon``), certified clear of the obstacles as predicted,
each inflated by the margin δ(τ) (:func:`~elastic.spacetime.check.certify_continuation`, dense
between rows), and that ends at the goal or holds its end clear until then. The first step is
part of it, so the command itself is checked against the inflated prediction too. This is the
"safe backup trajectory" of receding-horizon planning (Schouwenaars et al., ACC 2004; Fraichard
& Asama, "Inevitable collision states", Advanced Robotics 18(10), 2004): a state without one may
be an inevitable collision state.

Per tick (:meth:`Lookahead.step`), given the step ``q0 -> q1`` that the strip or the evasion
proposes (:func:`~elastic.control.motion.choose_motion`), the candidates are checked in this
order, and the first one certified is taken and stored:

1. while the strip is missing or not ok (``troubled``): a space-time search's answer, when one
   has arrived (:mod:`elastic.control.search`), then the stored continuation re-timed from
   ``q0`` ("continue") if it came from a search: the arm follows the plan that may wait (also
   when the strip is ok, if that plan reaches the goal; never once at the goal, where the
   proposal is the exact step onto it);
2. the proposed step with a tail (:mod:`elastic.control.continuations`): the strip's remaining
   path at the speed limit then holding ("strip"), holding ``q1`` ("hold"), the previous
   continuation re-timed from ``q1`` ("previous"). The command is the proposal's;
3. a search's answer and the stored continuation ("continue"), where 1. did not try them: the
   arm follows the next row;
4. escapes from ``q0`` ("escape"): along the repulsive direction and the joint motions at the
   speed limit for ``escape_time`` s, then holding.

Candidates are planned ``H + slack`` ahead; a stored continuation is accepted while it covers
``dt + H`` (held at its end when shorter, and re-checked). When nothing certifies, a search is
made in the tick (``fallback_mode`` "sync") if one is due and tried; otherwise the invariant is
*lost*: the best effort is the first step of the candidate certified the longest (its
``first_bad_time``, at least the tick) when that is an escape or the stored continuation, else
the proposed step as the myopic controller takes it (its one-tick certificate); a
``lookahead_lost`` event is emitted once per loss and :attr:`Lookahead.losses` counted. A search
is asked for (at most every ``search_interval`` s) while the strip is troubled and while the
proposed step has no continuation.

Events: ``lookahead`` when the kind of candidate taken changes, with the margin in force
(δ at ``dt + H`` for the fastest obstacle), the horizon and the continuation's least margin;
``lookahead_search`` for every search answered; ``lookahead_lost``.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from elastic.control import evasion
from elastic.control.continuations import (
    escape_directions,
    escapes,
    hold_tail,
    path_tail,
    prefixed,
    remaining_path,
    starting_at,
    until,
)
from elastic.control.events import Event
from elastic.control.planning import StripFactory
from elastic.control.search import ContinuationSearch
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from elastic.planners.certify import certify_motion
from elastic.spacetime.check import ContinuationChecker
from elastic.spacetime.params import LookaheadParams
from elastic.spacetime.timed import TimedMotion
from elastic.strip.elastic_strip import ElasticStrip

PROPOSED = ("strip", "hold", "previous")
"""Candidates whose command is the proposed step."""


class Lookahead:
    """The invariant's state and per-tick decision (module docstring).

    Args:
        arm: the robot.
        goal: ``(n,)`` the goal (rad).
        params: the lookahead's tunables.
        replanner: the replanner's (speed limit, evasion directions, certificate settings,
            ``fallback_mode``: where the search runs).
        strip: the replanner's strip factory (given to a search worker).

    Raises:
        InputError: ``params`` is not a :class:`~elastic.spacetime.params.LookaheadParams`.

    Counters (ints): ``losses`` (``lookahead_lost`` events), ``lost_ticks``, ``checks``
    (continuations checked).
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: NDArray,
        params: LookaheadParams,
        replanner: ReplannerParams,
        strip: StripFactory,
    ) -> None:
        if not isinstance(params, LookaheadParams):
            raise InputError(f"lookahead must be a LookaheadParams or None, got {params!r}")
        self.arm, self.goal, self.params, self.rp = arm, goal, params, replanner
        self.search: ContinuationSearch | None = None
        if params.search:
            self.search = ContinuationSearch(arm, goal, replanner.max_joint_speed, params,
                                             replanner.fallback_mode, strip)  # fmt: skip
        self.speed = replanner.max_joint_speed
        self.continuation: TimedMotion | None = None  # times from start_time
        self.start_time = 0.0  # the replanner's clock at its t = 0 (s)
        self.kind = "none"  # the candidate that made it
        self._searched = False  # it came from a search
        self._to_goal = False  # ... and ends at the goal
        self._failing = False  # the last proposed step had no continuation
        self._lost = False
        self.losses = self.lost_ticks = self.checks = 0

    # ------------------------------------------------------------------ the tick
    def step(
        self,
        q0: NDArray,
        scene: Scene,
        dt: float,
        now: float,
        rho0: float,
        proposal: tuple[NDArray, str, str],
        strip: ElasticStrip | None,
        troubled: bool,
        events: list[Event],
    ) -> tuple[NDArray, str, str]:
        """``(q, mode, certificate)``: the command, with a certified continuation when one is
        found, else the proposal (module docstring). ``now`` is the snapshot's time on the
        replanner's clock, ``rho0`` the clearance at ``q0``, ``proposal`` the myopic choice."""
        p = self.params
        when = now + dt  # the replanner's clock at the end of the tick (the events')
        if self.search is not None and (troubled or self._failing) and self.search.due(now):
            self.search.submit(q0, scene, now)
        found = self._collect(q0, scene, dt, now, when, events)
        prefer = (self.continuation is not None and self._searched
                  and (troubled or self._to_goal) and proposal[1] != "goal")  # fmt: skip
        checker = ContinuationChecker(self.arm, scene, p.margin, p.max_depth)
        longest: tuple[float, str, TimedMotion | None] = (0.0, "none", None)
        for kind, motion in self._candidates(q0, scene, dt, now, proposal, strip, found, prefer,
                                             troubled):  # fmt: skip
            self.checks += 1
            check = checker.verdict(motion)  # min_margin is used only when ok (then exact)
            if check.first_bad_time > longest[0]:
                longest = (check.first_bad_time, kind, motion)
            if check.ok:
                self._failing = kind not in PROPOSED
                return self._adopt(kind, motion, q0, scene, dt, now, rho0, proposal,
                                   check.min_margin, when, events)  # fmt: skip
        self._failing = True
        if self.search is not None and self.search.mode == "sync" and self.search.due(now):
            self.search.submit(q0, scene, now)  # the last resort, in the tick
            found = self._collect(q0, scene, dt, now, when, events)
            if found is not None:
                self.checks += 1
                check = checker.check(found)
                if check.ok:
                    return self._adopt("search", found, q0, scene, dt, now, rho0, proposal,
                                       check.min_margin, when, events)  # fmt: skip
        return self._lose(q0, scene, dt, rho0, proposal, longest, when, events)

    def _candidates(
        self,
        q0: NDArray,
        scene: Scene,
        dt: float,
        now: float,
        proposal: tuple[NDArray, str, str],
        strip: ElasticStrip | None,
        found: TimedMotion | None,
        prefer: bool,
        troubled: bool,
    ) -> Iterator[tuple[str, TimedMotion]]:
        """The candidates ``(kind, motion)`` in the order of the module docstring, built
        lazily (the first certified ends the search)."""
        p, v = self.params, self.speed
        q1, mode, _ = proposal
        ahead, row = p.plan_horizon, p.row_dt
        need = dt + p.horizon
        if found is not None and troubled:
            yield "search", found
        if prefer:
            yield "continue", self._stored(q0, now, need)
        path: NDArray | None = None
        if mode == "goal":
            path = self.goal[None]
        elif strip is not None:
            k = max(strip.certified_nodes, 1)
            path = remaining_path(strip.configs[:k], q0, q1)
        if path is not None and len(path):
            yield "strip", prefixed(q0, dt, path_tail(q1, path, v, ahead, row))
        yield "hold", prefixed(q0, dt, hold_tail(q1, ahead, row))
        if self.continuation is not None:
            rest = self.continuation.retime_from(now - self.start_time + dt, q1, v)
            yield "previous", prefixed(q0, dt, until(rest, ahead, row))
        if found is not None and not troubled:
            yield "search", found
        if self.continuation is not None and not prefer:
            yield "continue", self._stored(q0, now, need)
        if p.escapes:
            g = evasion.repulsion(self.arm, scene, q0, dt, self.rp)
            dirs = evasion.directions(self.arm.n, self.rp.max_combined_joints)
            rows = escape_directions(g, dirs, p.escapes)
            for motion in escapes(self.arm, q0, rows, v, p.escape_time, dt + ahead, row):
                yield "escape", motion

    def _stored(self, q0: NDArray, now: float, need: float) -> TimedMotion:
        """The stored continuation from the snapshot ``now`` on, joined from ``q0`` when the
        arm is not on it, held at its end to cover ``need`` s."""
        assert self.continuation is not None
        rest = self.continuation.retime_from(now - self.start_time, q0, self.speed)
        return starting_at(rest.extended(need, self.params.row_dt), q0)

    def _collect(
        self, q0: NDArray, scene: Scene, dt: float, now: float, when: float, events: list[Event]
    ) -> TimedMotion | None:
        """A search's answer once usable: re-timed to the snapshot ``now`` from ``q0``, held to
        cover ``dt + H``; a ``lookahead_search`` event either way."""
        got = None if self.search is None else self.search.poll(now)
        if got is None:
            return None
        request, outcome = got
        if outcome.error is not None:
            raise outcome.error
        ms = 1e3 * outcome.seconds
        if outcome.motion is None:
            msg = f"space-time search found no continuation ({outcome.reason}), {ms:.1f} ms"
            events.append(Event("lookahead_search", when, msg, reason=outcome.reason,
                                planner="SpaceTimePlanner", seconds=outcome.seconds))  # fmt: skip
            return None
        motion = outcome.motion
        reached = bool(np.allclose(motion.end, self.goal, atol=self.rp.goal_tolerance))
        what = "reaches the goal" if reached else "waits closest to the goal"
        msg = f"space-time search: a continuation that {what}, {ms:.1f} ms"
        events.append(Event("lookahead_search", when, msg, reason="goal" if reached else "closest",
                            planner="SpaceTimePlanner", seconds=outcome.seconds))  # fmt: skip
        rest = motion.retime_from(now - request.sim_time, q0, self.speed)
        return starting_at(rest.extended(dt + self.params.horizon, self.params.row_dt), q0)

    # ------------------------------------------------------------------ outcomes
    def _adopt(
        self,
        kind: str,
        motion: TimedMotion,
        q0: NDArray,
        scene: Scene,
        dt: float,
        now: float,
        rho0: float,
        proposal: tuple[NDArray, str, str],
        least: float,
        when: float,
        events: list[Event],
    ) -> tuple[NDArray, str, str]:
        """Store ``motion`` (from ``now``) and return its command; the ``lookahead`` event when
        the kind of candidate changes."""
        if kind == "search":
            self._searched = True
            self._to_goal = bool(np.allclose(motion.end, self.goal, atol=self.rp.goal_tolerance))
        elif kind != "continue":
            self._searched = self._to_goal = False
        if kind != self.kind or self._lost:
            events.append(self._event(kind, scene, dt, least, when))
        self.continuation, self.start_time, self.kind, self._lost = motion, now, kind, False
        if kind in PROPOSED:
            return proposal
        return self._command(
            q0, scene, dt, rho0, motion, "evade" if kind == "escape" else "continue"
        )

    def _event(self, kind: str, scene: Scene, dt: float, least: float, when: float) -> Event:
        """The ``lookahead`` event: the candidate taken, the horizon and the margin in force."""
        m, p = self.params.margin, self.params
        speed = scene.max_speed if len(scene) else 0.0
        delta = float(m.delta(speed, dt + p.horizon))
        msg = (
            f"continuation: {kind}, certified {p.horizon:g} s ahead (+{p.slack:g} s planned), "
            f"margin δ(τ) = {m.epsilon:g} + min({m.factor_v:g} v τ, {m.accel:g} τ²/2) = "
            f"{delta:.3g} at {dt + p.horizon:.3g} s for v = {speed:.3g}; least margin {least:.3g}"
        )
        return Event("lookahead", when, msg, reason=kind, clearance=least)

    def _lose(
        self,
        q0: NDArray,
        scene: Scene,
        dt: float,
        rho0: float,
        proposal: tuple[NDArray, str, str],
        longest: tuple[float, str, TimedMotion | None],
        when: float,
        events: list[Event],
    ) -> tuple[NDArray, str, str]:
        """Nothing certified: the best effort, and the ``lookahead_lost`` event once. The best
        effort is the first step of the candidate certified the longest (``first_bad_time``,
        at least the tick) when that is not one of the proposal's, else the myopic proposal."""
        self.lost_ticks += 1
        t_bad, kind, motion = longest
        own = motion is None or kind in PROPOSED or t_bad < dt
        if not self._lost:
            self.losses += 1
            had = f"the stored continuation ({self.kind}) fails" if self.continuation else "none"
            effort = f"{proposal[1]} ({proposal[2]})" if own else f"{kind}"
            msg = (
                f"lookahead lost: no certified continuation from the proposed step and {had}; "
                f"best effort: {effort}, certified for {t_bad:.2f} s"
            )
            events.append(Event("lookahead_lost", when, msg, reason=proposal[1], clearance=rho0))
        self._lost = True
        self.continuation, self.kind = None, "none"
        self._searched = self._to_goal = False
        if motion is None or own:
            return proposal
        return self._command(q0, scene, dt, rho0, motion, "evade")

    def _command(
        self, q0: NDArray, scene: Scene, dt: float, rho0: float, motion: TimedMotion, mode: str
    ) -> tuple[NDArray, str, str]:
        """``motion``'s configuration at ``dt`` (within the speed limit) as the command: mode
        ``mode`` ("hold" when it does not move), certificate "robust" when it passes
        :func:`~elastic.planners.certify.certify_motion`, else "predicted"."""
        limit = self.speed * dt
        q = q0 + np.clip(motion.at(dt) - q0, -limit, limit)
        if not np.any(q != q0):
            mode = "hold"
        robust = certify_motion(self.arm, scene, q0, q, dt, margin=self.rp.margin, rho_a=rho0,
                                max_depth=self.rp.motion_depth)  # fmt: skip
        return q, mode, "robust" if robust else "predicted"

    def close(self) -> None:
        """Stop the search's worker (idempotent)."""
        if self.search is not None:
            self.search.close()
