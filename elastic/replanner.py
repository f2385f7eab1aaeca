"""The real-time replanning loop: follow an elastic strip, fall back to a global planner, stay safe.

One :meth:`Replanner.step` is one control tick. It keeps the strip attached to the measured
configuration, replans with the fallback when the strip breaks, and returns a :class:`Command`: the
configuration to be at ``dt`` seconds later. Every commanded motion is certified collision-free
over the tick against *any* obstacle motion whose speed stays below the scene's fastest obstacle
(not only the constant-velocity prediction) by :func:`certify_motion`; when no motion can be
certified the arm holds still.

Per tick, in order:

1. Goal: when ``max_k |wrap(q_now,k - goal_k)| < goal_tolerance`` the candidate motion is the
   (clamped) last step onto the goal; ``goal_reached`` is emitted once per arrival and ``done``
   becomes True. The strip is not updated while the arm rests at the goal.
2. Strip: otherwise ``strip.update(scene, q_now, dt)``. When it is blocked ahead (a node in
   collision with the predicted obstacles only, :data:`elastic.strip.BLOCKED_AHEAD`) it is kept and
   only its certified prefix is followed (or the arm holds). When it breaks, the fallback plans from
   ``q_now`` on the current scene and a new strip is built (``strip_broken``, then
   ``fallback_planned`` or ``fallback_failed``). After a failure the arm is in safe mode (no strip)
   and the fallback is retried every ``retry_interval`` seconds. Except when the strip broke
   because the goal is in collision (:data:`elastic.strip.BROKEN_GOAL`: an obstacle on or
   about to reach the goal) and the fallback fails too: no planner can reach an occupied goal,
   so the broken strip is kept, updated every tick and followed as far as it is certified (as
   when blocked ahead), and the arm waits near the goal instead of where the goal was covered;
   the fallback is still retried every ``retry_interval`` s, and the strip is followed in full
   again once the goal clears.
3. Follow: the candidate is the farthest point along the strip's piecewise-linear path inside the
   max-norm ball ``|q - q_now|_inf <= s`` around ``q_now`` (the goal if it is inside): where the
   path leaves the ball for the last time, so wiggles of the strip smaller than a step are cut. With
   ``s = max_joint_speed dt clip(c / slow_distance, min_speed_fraction, 1)`` and ``c`` the smallest
   strip clearance among the nodes reached.
4. Evasion rule: with ``rho_0`` the clearance at ``q_now``, ``v_max`` the fastest obstacle's
   speed, ``H`` = ``evade_horizon`` and ``c(q, t)`` the clearance against the obstacles predicted
   ``t`` seconds ahead, the arm is in danger when obstacles close in on it: holding still would
   score ``c_hold = min_t c(q_now, t) < evade_distance`` and ``c_hold < rho_0``, over
   ``t = dt, 2 dt, ... <= H`` (checked only when ``rho_0 - v_max H < evade_distance``, so static
   obstacles never trigger it: the strip and the certificate handle them). In danger, candidates
   are scored by ``min_t c(q_now + v t, t)`` over ``t <= H``, the clearance if each kept its joint
   velocity ``v``. Candidates: the strip's step, the repulsive direction
   ``g = sum_p w_p J_p^T n_p`` over the close link/obstacle pairs (witness point ``p``, unit normal
   ``n_p`` from the obstacle toward the link, ``w_p = 1/d_p - 1/d_infl``, the Khatib 1986
   potential's magnitude), every single and combined joint motion at full speed (the non-zero
   vectors of ``{-1, 0, 1}^n`` for ``n <= MAX_COMBINED_JOINTS``, else ``+-e_k``), holding still,
   and while evading the last evasion step. The strip's step is kept while its score is at least
   ``evade_distance``; otherwise the candidates are ranked by their escape value over the longer
   :data:`ESCAPE_HORIZON`: the best of ``min_t c`` when the velocity is kept throughout or the arm
   stops after each of :data:`ESCAPE_STOPS` seconds (a fast obstacle takes about a second to pass;
   over ``H`` alone, holding still and the dodge that gets out of its way score alike). While
   evading, the last evasion step is kept unless another candidate ranks more than
   :data:`KEEP_TOLERANCE` better, and both thresholds are ``RESUME_FACTOR`` times larger
   (hysteresis against switching back and forth every tick, which halves the escape speed). The
   mode is ``evade`` when the motion taken is not the strip's step or holding.
5. Certification: the chosen motion ``q_now -> q`` must pass :func:`certify_motion`; if not it is
   halved (``max_halvings`` times), then the other candidates are tried. If none passes, the same
   candidates are tried against the constant-velocity prediction only
   (``certify_path(arm, scene, [q_now, q], [0, dt])``, certificate "predicted": the robust test
   refuses every motion that cannot outrun a worst-case approach, even one away from a fast
   obstacle); then the arm holds (``hold``,
   certificate "none"). The common case costs no geometry call: with
   ``D = sum_k R_k |q_k - q_now,k|`` the motion is certified outright when
   ``D + v_max dt + margin < rho_0``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic._validate import as_config, positive
from elastic.arm import PlanarArm
from elastic.certify import certify_path
from elastic.errors import InputError, PlanningError, UnknownOptionError
from elastic.events import Event
from elastic.scene import Scene
from elastic.strip import BROKEN_GOAL, ElasticStrip, StripParams, StripStatus
from elastic.trajectory import Trajectory

TWO_PI = 2.0 * math.pi

# Replanner options and their defaults (lengths in the scene's units, times in seconds).
OPTIONS: dict[str, Any] = {
    "goal_tolerance": 1e-3,  # rad, max-norm of the wrapped joint error
    "slow_distance": 1.0,  # clearance below which the arm slows down along the strip
    "min_speed_fraction": 0.25,  # slowest speed along the strip, as a fraction of the limit
    "evade_distance": 0.75,  # predicted clearance below which evasion is considered
    "evade_horizon": 0.3,  # s, how far ahead candidate motions are scored
    "retry_interval": 0.5,  # s between fallback attempts in safe mode
    "margin": 0.0,  # extra clearance every commanded motion must keep
    "max_halvings": 4,  # times a rejected step is halved before trying something else
    "strip_params": None,  # a StripParams; individual StripParams fields override it
}
MAX_SCORE_SAMPLES = 8  # time samples per candidate when scoring evasion
MAX_COMBINED_JOINTS = 3  # up to this many joints, evasion also tries combined joint motions
ESCAPE_HORIZON = 1.2  # s, how far ahead evasion candidates are ranked (move, then stop)
ESCAPE_SAMPLES = 6  # time samples between evade_horizon and ESCAPE_HORIZON
ESCAPE_STOPS = (0.3, 0.6)  # s, times at which a ranked escape may stop (besides never)
KEEP_TOLERANCE = 0.1  # while evading, the last evasion velocity is kept within this of the best
CERTIFICATES: tuple[str, ...] = ("robust", "predicted", "none")
RESUME_FACTOR = 1.5  # while evading, the preferred motion must score RESUME_FACTOR * evade_distance


def wrap(angle: ArrayLike) -> NDArray:
    """Angles mapped to ``(-pi, pi]``."""
    a = np.asarray(angle, dtype=float)
    return -(np.mod(-a + math.pi, TWO_PI) - math.pi)


def _directions(n: int) -> NDArray:
    """``(D, n)`` evasion directions at full speed: every non-zero vector of ``{-1, 0, 1}^n``
    (single and combined joint motions) for ``n <= MAX_COMBINED_JOINTS``, else ``+-e_k``."""
    if n <= MAX_COMBINED_JOINTS:
        grid = np.array(np.meshgrid(*([[-1.0, 0.0, 1.0]] * n), indexing="ij")).reshape(n, -1).T
        return grid[np.any(grid != 0.0, axis=1)]
    eye = np.eye(n)
    return np.concatenate((eye, -eye))


def certify_motion(
    arm: PlanarArm,
    scene: Scene,
    q_a: NDArray,
    q_b: NDArray,
    duration: float,
    *,
    margin: float = 0.0,
    rho_a: float | None = None,
    max_depth: int = 8,
) -> bool:
    """True when the straight motion ``q_a -> q_b`` over ``duration`` seconds is collision-free.

    The arm moves linearly in time, ``q(tau) = q_a + (tau / duration)(q_b - q_a)``. Obstacles may
    move in any way at speed at most ``v_max = scene.max_speed``, so at time tau each is within
    ``v_max tau`` of where the snapshot shows it. For a piece ``[f_a, f_b]`` of the motion (times
    ``t_a <= t_b``) with static clearances ``rho_a, rho_b`` at its ends and bubble bound
    ``D = sum_k R_k |dq_k|`` (Quinlan & Khatib 1993), every configuration on it has static
    clearance at least ``(rho_a + rho_b - D) / 2``, hence the piece is free with ``margin`` when

        D + 2 v_max t_b + 2 margin < rho_a + rho_b.

    Failing pieces are bisected up to ``max_depth`` times. ``rho_a`` is the static clearance at
    ``q_a`` when the caller knows it; with it, a motion with ``D + v_max duration + margin < rho_a``
    is certified without any geometry call (``rho_b >= rho_a - D``).
    """
    v_max = scene.max_speed
    reach = arm.reach
    dq = q_b - q_a
    d_full = float(np.abs(dq) @ reach)
    if rho_a is not None and d_full + v_max * duration + margin < rho_a:
        return True
    if rho_a is None:
        rho = scene.clearance(arm, np.stack((q_a, q_b)))
        ra0, rb0 = float(rho[0]), float(rho[1])
    else:
        ra0, rb0 = rho_a, float(scene.clearance(arm, q_b))
    if ra0 <= margin or rb0 <= margin + v_max * duration:
        return False
    fa, fb = np.zeros(1), np.ones(1)
    ra, rb = np.array([ra0]), np.array([rb0])
    for _ in range(max_depth + 1):
        need = d_full * (fb - fa) + 2 * v_max * duration * fb + 2 * margin >= ra + rb
        if not np.any(need):
            return True
        fa, fb, ra, rb = fa[need], fb[need], ra[need], rb[need]
        fm = 0.5 * (fa + fb)
        rm = scene.clearance(arm, q_a + fm[:, None] * dq)
        if np.any(rm <= margin + v_max * duration * fm):
            return False
        fa, fb = np.concatenate((fa, fm)), np.concatenate((fm, fb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return False


@dataclass(frozen=True, eq=False)
class Command:
    """What the replanner asks for this tick.

    Attributes:
        q: ``(n,)`` configuration to be at after ``dt`` (rad); ``|q - q_now|_inf <= v dt``.
        qdot: ``(n,)`` joint velocity ``(q - q_now) / dt`` (rad/s).
        status: the strip's status this tick, or None before any strip exists.
        events: the :class:`~elastic.events.Event` records of this tick, in order.
        mode: "follow" (along the strip), "goal" (at the goal), "evade" or "hold".
        certificate: how the motion ``q_now -> q`` was certified, one of :data:`CERTIFICATES`:
            "robust" (:func:`certify_motion`: free for any obstacle motion at speed <= v_max),
            "predicted" (``certify_path`` with times ``[0, dt]``: free if the obstacles keep their
            velocities; used only when no robust motion exists) or "none" (a forced hold).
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


def _strip_fields() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(StripParams) if f.name != "max_joint_speed")


class Replanner:
    """Follows an elastic strip toward ``goal``, with a global fallback and a safe mode.

    Args:
        arm: the robot.
        goal: ``(n,)`` goal configuration (rad).
        planner: plans the first trajectory: ``.plan(start, goal, scene) -> Trajectory``, raising
            :class:`~elastic.errors.PlanningError`.
        fallback: the same contract; plans whenever the strip breaks (None: no fallback).
        max_joint_speed: speed limit of every joint (rad/s), shared with the strip.
        **params: the keys of :data:`OPTIONS` and the fields of ``StripParams``.

    Raises:
        UnknownOptionError: an unknown keyword (the message lists the valid ones).
        InputError: a bad value.
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        planner: Any,
        fallback: Any,
        max_joint_speed: float = 1.0,
        **params: Any,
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
        self.max_joint_speed = positive(max_joint_speed, "max_joint_speed")

        strip_fields = _strip_fields()
        valid = (*OPTIONS, "max_joint_speed", *strip_fields)
        opts = dict(OPTIONS)
        overrides: dict[str, Any] = {}
        for key, value in params.items():
            if key in OPTIONS:
                opts[key] = value
            elif key in strip_fields:
                overrides[key] = value
            else:
                raise UnknownOptionError("Replanner option", key, valid)
        self.goal_tolerance = positive(opts["goal_tolerance"], "goal_tolerance")
        self.slow_distance = positive(opts["slow_distance"], "slow_distance")
        frac = positive(opts["min_speed_fraction"], "min_speed_fraction")
        if frac > 1:
            raise InputError(f"min_speed_fraction must be in (0, 1], got {frac!r}")
        self.min_speed_fraction = frac
        self.evade_distance = positive(opts["evade_distance"], "evade_distance", allow_zero=True)
        self.evade_horizon = positive(opts["evade_horizon"], "evade_horizon", allow_zero=True)
        self.retry_interval = positive(opts["retry_interval"], "retry_interval", allow_zero=True)
        self.margin = positive(opts["margin"], "margin", allow_zero=True)
        halvings = opts["max_halvings"]
        if isinstance(halvings, bool) or not isinstance(halvings, (int, np.integer)):
            raise InputError(f"max_halvings must be an int >= 0, got {halvings!r}")
        if halvings < 0:
            raise InputError(f"max_halvings must be >= 0, got {halvings!r}")
        self.max_halvings = int(halvings)
        base = opts["strip_params"]
        if base is None:
            base = StripParams()
        elif not isinstance(base, StripParams):
            raise InputError(f"strip_params must be a StripParams, got {type(base).__name__}")
        try:
            self.strip_params = dataclasses.replace(
                base, **overrides, max_joint_speed=self.max_joint_speed
            )
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"bad strip parameter: {exc}") from exc

        self._strip: ElasticStrip | None = None
        self._trajectory: Trajectory | None = None
        self._status: StripStatus | None = None
        self._time = 0.0
        self._pending = 0.0  # s since the strip was last updated
        self._started = False
        self._retry_at = 0.0
        self._goal_wait = False  # following a strip broken only by an occupied goal
        self._done = False
        self._mode = "none"  # no command yet
        self._clearance = math.nan
        self._last_step = np.zeros(arm.n)  # q - q_now of the last command
        self.plans = 0
        self.breaks = 0
        self.fallbacks = 0
        self.fallback_failures = 0
        self.evasions = 0
        self.holds = 0

    # ------------------------------------------------------------------ recorder-facing state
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
        limit = self.max_joint_speed * dt

        if not self._started:
            self._started = True
            self._initial_plan(q0, scene, events)
        else:
            self._pending += dt

        err = wrap(self.goal - q0)
        candidate = q0.copy()
        preferred = "hold"
        rho0: float | None = None
        if np.max(np.abs(err)) < self.goal_tolerance:
            if not self._done:
                self._done = True
                events.append(Event("goal_reached", self._time, "arrived at the goal"))
            candidate = q0 + np.clip(err, -limit, limit)
            preferred = "goal"
        else:
            self._done = False
            self._advance_strip(q0, scene, events)
            if self._strip is not None:
                candidate, rho0 = self._follow(q0, limit)
                far = rho0 >= self._strip.params.influence_distance
                if far and scene.has_polygons:
                    rho0 = None  # far from polygons the strip keeps lower bounds: measure q_now
                blocked = self._status is not None and not self._status.ok
                preferred = "hold" if blocked and np.array_equal(candidate, q0) else "follow"

        if rho0 is None:
            rho0 = float(scene.clearance(self.arm, q0))
        self._clearance = rho0
        q, mode, certificate = self._choose(q0, scene, dt, candidate, preferred, rho0)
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
        self._mode = mode
        self._last_step = q - q0
        return Command(q, (q - q0) / dt, self._status, tuple(events), mode, certificate, rho0)

    # ------------------------------------------------------------------ planning
    def _build(self, traj: Trajectory, q0: NDArray, scene: Scene) -> str | None:
        """Build a strip on ``traj`` and attach it; returns the break reason, or None if ok."""
        try:
            strip = ElasticStrip(self.arm, traj, self.strip_params)
        except InputError as exc:  # e.g. more rows than max_nodes: the plan is unusable
            return f"the strip cannot take the new plan: {exc}"
        status = strip.update(scene, q0, 0.0)
        self._pending = 0.0
        if status.broken:
            return f"the strip built on the new plan is broken: {status.reason}"
        self._strip, self._trajectory, self._status = strip, traj, status
        self.plans += 1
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
        """Plan with the fallback; on failure enter safe mode and schedule a retry.

        Safe mode keeps the old strip when it broke only because the goal is in collision (the
        module docstring, step 2).
        """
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
        self.fallback_failures += 1
        self._retry_at = self._time + self.retry_interval
        retry = f"retry in {self.retry_interval:g} s"
        self._goal_wait = old is not None and old.status.reason == BROKEN_GOAL
        if self._goal_wait:
            self._strip = old
            mode = "goal occupied: following the strip's certified part"
        else:
            mode = "safe mode"
        msg = f"fallback failed ({reason}) after: {why}; {mode}, {retry}"
        events.append(
            Event("fallback_failed", self._time, msg, reason=reason, planner=name, seconds=seconds)
        )

    def _advance_strip(self, q0: NDArray, scene: Scene, events: list[Event]) -> None:
        """Update the strip (or retry the fallback in safe mode); replan when it breaks."""
        if self._strip is not None:
            if self._pending > 0.0:
                self._status = self._strip.update(scene, q0, self._pending)
                self._pending = 0.0
            status = self._status
            assert status is not None
            if not status.broken:  # ok, or blocked ahead by prediction: follow what is certified
                self._goal_wait = False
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
    def _follow(self, q0: NDArray, limit: float) -> tuple[NDArray, float]:
        """The farthest point along the strip within ``s`` (max-norm) of ``q0``; clearance at q0.

        When the strip is blocked ahead (by prediction), only its certified prefix is followed.
        """
        strip = self._strip
        assert strip is not None
        k = max(strip.certified_nodes, 1)  # all nodes when ok; the certified prefix when blocked
        path = strip.configs[:k]
        clear = strip.clearance[:k]
        rho0 = float(clear[0])
        dist = np.abs(path - q0).max(axis=1)
        beyond = dist > limit
        last = int(beyond.argmax()) + 1 if beyond.any() else len(path)
        c = float(clear[:last].min())
        s = limit * min(1.0, max(self.min_speed_fraction, c / self.slow_distance))
        inside = dist <= s  # True at node 0 (configs[0] == q_now)
        j = len(path) - 1 - int(inside[::-1].argmax())
        if j == len(path) - 1:
            return path[-1].copy(), rho0
        a = path[j] - q0  # node j is inside the ball, node j + 1 outside
        b = path[j + 1] - path[j]
        # The segment leaves the ball where the first joint reaches |a_k + lam b_k| = s.
        lam = 1.0
        for ak, bk in zip(a.tolist(), b.tolist(), strict=True):
            if bk > 0.0:
                lam = min(lam, (s - ak) / bk)
            elif bk < 0.0:
                lam = min(lam, (s + ak) / -bk)
        target = q0 + np.clip(a + max(lam, 0.0) * b, -s, s)
        return target, rho0

    def _choose(
        self,
        q0: NDArray,
        scene: Scene,
        dt: float,
        candidate: NDArray,
        preferred: str,
        rho0: float,
    ) -> tuple[NDArray, str, str]:
        """Pick a certified motion: ``(q, mode, certificate)``.

        ``candidate`` is the motion of the ``preferred`` mode ("follow", "goal", or "hold", where
        ``candidate`` is ``q0``).
        """
        v_max = scene.max_speed
        threshold = self.evade_distance * (RESUME_FACTOR if self._mode == "evade" else 1.0)
        danger = False
        if v_max > 0.0 and rho0 - v_max * self.evade_horizon < threshold:
            # Obstacles closing in on q_now: holding still is predicted to lose clearance.
            still = float(self._scores(q0, q0[None], scene, dt)[0])
            danger = still < threshold and still < rho0
        if not danger:
            q = self._certified_step(q0, candidate, scene, dt, rho0, "robust")
            if q is not None:
                return q, preferred, "robust"
        # Score every candidate by its predicted clearance if it kept its velocity; the preferred
        # one (row 0) keeps priority while it scores above the threshold.
        cands, kinds = self._candidates(q0, scene, dt, candidate, preferred)
        scores, escape = self._escape_scores(q0, cands, scene, dt)
        order = [int(i) for i in np.argsort(-escape, kind="stable")]
        if scores[0] >= threshold:
            order.remove(0)
            order.insert(0, 0)
        elif kinds[-1] == "keep" and escape[-1] >= escape[order[0]] - KEEP_TOLERANCE:
            # Hysteresis: a dodge switched every tick goes nowhere; keep the last one unless
            # another motion ranks clearly better.
            order.remove(len(kinds) - 1)
            order.insert(0, len(kinds) - 1)
        for certificate in CERTIFICATES[:2]:
            for i in order:
                q = self._certified_step(q0, cands[i], scene, dt, rho0, certificate)
                if q is not None:
                    return q, "evade" if kinds[i] == "keep" else kinds[i], certificate
        return q0.copy(), "hold", "none"

    def _candidates(
        self, q0: NDArray, scene: Scene, dt: float, candidate: NDArray, preferred: str
    ) -> tuple[NDArray, list[str]]:
        """``(C, n)`` candidate targets after ``dt`` and their modes, the preferred one first."""
        n = self.arm.n
        limit = self.max_joint_speed * dt
        rows = [candidate]
        kinds = [preferred]
        g = self._repulsion(q0, scene, dt)
        gmax = float(np.max(np.abs(g)))
        if gmax > 1e-12:
            rows.append(q0 + limit * g / gmax)
            kinds.append("evade")
        dirs = _directions(n)
        rows.extend(q0 + limit * dirs)
        kinds.extend(["evade"] * len(dirs))
        if preferred != "hold":
            rows.append(q0.copy())
            kinds.append("hold")
        if self._mode == "evade" and np.any(self._last_step):
            rows.append(q0 + np.clip(self._last_step, -limit, limit))
            kinds.append("keep")  # the last evasion velocity (always the last row)
        return np.array(rows), kinds

    def _repulsion(self, q0: NDArray, scene: Scene, dt: float) -> NDArray:
        """``(n,)`` joint-space repulsive direction ``sum_p w_p J_p^T n_p`` (obstacles at +dt)."""
        if len(scene) == 0:
            return np.zeros(self.arm.n)
        dist = scene.distances(self.arm, q0, dt)
        d_infl = self.evade_distance + scene.max_speed * self.evade_horizon + 1e-9
        d = dist.distance  # (n, M)
        close = d < d_infl
        if not np.any(close):
            return np.zeros(self.arm.n)
        w = np.where(close, 1.0 / np.maximum(d, 1e-3) - 1.0 / d_infl, 0.0)
        link = np.broadcast_to(np.arange(self.arm.n)[:, None], d.shape)
        jac = self.arm.jacobian_at(q0, link, dist.point_link)  # (n, M, 2, n)
        torque = np.einsum("lmxk,lmx->lmk", jac, dist.normal)
        return np.einsum("lm,lmk->k", w, torque)

    def _scores(self, q0: NDArray, targets: NDArray, scene: Scene, dt: float) -> NDArray:
        """``(C,)`` min predicted clearance of each candidate continued over the horizon."""
        if len(scene) == 0:
            return np.full(len(targets), np.inf)
        k = max(1, math.ceil(self.evade_horizon / dt - 1e-9))
        k = min(k, MAX_SCORE_SAMPLES)
        t = np.linspace(dt, max(dt, self.evade_horizon), k)
        vel = (targets - q0) / dt  # (C, n)
        q = q0 + vel[:, None, :] * t[:, None]  # (C, K, n)
        return scene.clearance(self.arm, q, t).min(axis=1)

    def _escape_scores(
        self, q0: NDArray, targets: NDArray, scene: Scene, dt: float
    ) -> tuple[NDArray, NDArray]:
        """``(score, escape)``, both ``(C,)``.

        ``score`` is :meth:`_scores` (the candidate's velocity kept over ``evade_horizon``).
        ``escape`` ranks the candidates over the longer :data:`ESCAPE_HORIZON`: the best, over
        keeping the velocity throughout or stopping after each of :data:`ESCAPE_STOPS` seconds, of
        the min predicted clearance. A dodge must often be kept up for a second while a fast
        obstacle passes; over ``evade_horizon`` alone holding still and the dodge look alike.
        """
        c = len(targets)
        if len(scene) == 0:
            inf = np.full(c, np.inf)
            return inf, inf
        h = max(dt, self.evade_horizon)
        k = min(max(1, math.ceil(self.evade_horizon / dt - 1e-9)), MAX_SCORE_SAMPLES)
        t_short = np.linspace(dt, h, k)
        t_long = (
            np.linspace(h, ESCAPE_HORIZON, ESCAPE_SAMPLES + 1)[1:]
            if ESCAPE_HORIZON > h
            else np.zeros(0)
        )
        t = np.concatenate((t_short, t_long))
        vel = (targets - q0) / dt  # (C, n)
        parts = [q0 + vel[:, None, :] * t[:, None]]  # (C, T, n): keep the velocity
        times = [t]
        stops = [(stop, t > stop) for stop in ESCAPE_STOPS if t[0] <= stop < t[-1]]
        for stop, later in stops:  # stopped at q0 + vel stop from then on
            parts.append(
                np.broadcast_to((q0 + vel * stop)[:, None, :], (c, int(later.sum()), len(q0)))
            )
            times.append(t[later])
        cap = RESUME_FACTOR * self.evade_distance + scene.max_speed * ESCAPE_HORIZON
        kernel = scene.kernel(self.arm)
        per = kernel.clearance(np.concatenate(parts, axis=1), np.concatenate(times), cap)  # (C, S)
        score = per[:, :k].min(axis=1)
        moving = per[:, : len(t)]
        escape = moving.min(axis=1)
        j = len(t)
        for _, later in stops:
            m = int(later.sum())
            before = moving[:, ~later].min(axis=1)
            escape = np.maximum(escape, np.minimum(before, per[:, j : j + m].min(axis=1)))
            j += m
        return score, escape

    def _certified_step(
        self,
        q0: NDArray,
        target: NDArray,
        scene: Scene,
        dt: float,
        rho0: float,
        certificate: str,
    ) -> NDArray | None:
        """``target`` or a halved step toward it passing ``certificate``, else None."""
        limit = self.max_joint_speed * dt
        dq = np.clip(target - q0, -limit, limit)
        for _ in range(self.max_halvings + 1):
            q = q0 + dq
            if certificate == "robust":
                ok = certify_motion(self.arm, scene, q0, q, dt, margin=self.margin, rho_a=rho0)
            else:
                path = np.stack((q0, q))
                ok = certify_path(self.arm, scene, path, (0.0, dt), margin=self.margin).ok
            if ok:
                return q
            if not np.any(dq):
                break
            dq = 0.5 * dq
        return None
