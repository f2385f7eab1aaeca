"""Jerk-limited joint commands: :class:`CommandFilter`, one ruckig step per control tick.

An arm with acceleration or jerk limits (``PlanarArm(max_joint_accel=A, max_joint_jerk=J)``)
cannot take a velocity integrator's commands: a reversal from one tick to the next asks for an
infinite acceleration. The filter keeps the arm's state ``(q, q', q'')`` and each tick moves it
along the time-optimal profile toward a target with

    |q'_k| <= v_max,   |q''_k| <= A_k,   |q'''_k| <= J_k

(ruckig's online trajectory generation: L. Berscheid and T. Kroeger, "Jerk-limited Real-time
Trajectory Generation with Arbitrary Target States", RSS 2021; only ruckig's local, open-source
part is used). The target is a position (with a velocity there, 0 by default: the profile stops
on it without overshooting it) or a velocity alone (servoing: the profile reaches it as fast as
the limits allow). A missing acceleration limit is infinite (ruckig's profiles are then jerk-only);
a missing jerk limit is infinite (trapezoidal velocity profiles).

Consecutive ticks continue one profile from the state the last tick reached, so the motion is one
trajectory with those bounds: its configurations sampled every ``dt``, differenced twice, stay
within ``A`` (a sampled second difference over ``dt^2`` is a weighted mean of ``q''`` by the
mean-value theorem), and differenced three times within ``J``.

Joint limits: a position target is clipped into them and the profile kept inside them (ruckig's
``min_position`` / ``max_position``). A velocity step is taken only if braking from where it ends
(the hardest stop, velocity target 0) stays inside them; otherwise the joints whose stop would
leave them brake now, or all joints if that is still not enough. From a state whose stop stays
inside, the arm never leaves them.

The arm sampled every ``dt`` is checked by finite differences (:mod:`elastic.control.rate_clamp`,
the world's rule). The filter keeps that discrete state too and clamps its own step by the same
rule: a no-op for the filter's own motion (up to rounding), the guarantee after the arm's
state was not the filter's (a world that braked while a command was computed: :meth:`measure`).
A clamped step restarts the profile from the discrete state.

"Already there": ruckig refuses a profile that starts on its target with a leftover velocity of
1e-16 rad/s (``RuckigError``, seen here); velocities and accelerations below :data:`SNAP` are
snapped to 0, and a state already at its target is stepped without a call. A reused ruckig
instance also raised ``RuckigError`` (synchronisation, "error in step 2") on an input a fresh one
solves: a failed step is retried fresh, then unsynchronised, and as a last resort the arm stops by
the discrete rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import (
    ControlInterface,
    InputParameter,
    OutputParameter,
    Result,
    Ruckig,
    RuckigError,
    Synchronization,
    Trajectory,
)

from elastic.control.rate_clamp import FILTER_SLACK, clamp_step
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.validate import as_config, positive

__all__ = ["SNAP", "CommandFilter", "MotionState", "stopping_distance", "stopping_speed"]

SNAP = 1e-9
"""rad/s, rad/s^2 and rad: velocities and accelerations below it are 0, and a position within it
of its target is there (the "already there" pitfall of the module docstring)."""


@dataclass(frozen=True, eq=False)
class MotionState:
    """The arm's joint state: ``(n,)`` position (rad), velocity (rad/s), acceleration (rad/s^2)."""

    position: NDArray
    velocity: NDArray
    acceleration: NDArray


def stopping_distance(speed: float, accel: float, jerk: float) -> tuple[float, float]:
    """``(distance rad, time s)`` a joint at zero acceleration takes to stop from ``speed``
    under acceleration and jerk limits ``accel``, ``jerk`` (either may be inf), an upper bound:
    ``T = v / A + A / J`` and ``d = v T / 2`` (see :func:`stopping_speed`); without an accel
    limit the triangular profile's ``T = 2 sqrt(v / J)``."""
    v = abs(float(speed))
    if math.isinf(accel):
        t = 0.0 if math.isinf(jerk) else 2.0 * math.sqrt(v / jerk)
    else:
        t = v / accel + (0.0 if math.isinf(jerk) else accel / jerk)
    return 0.5 * v * t, t


def stopping_speed(distance: float, accel: float, jerk: float) -> float:
    """The largest speed (rad/s) from which a joint at zero acceleration stops within
    ``distance`` rad under ``|q''| <= accel`` and ``|q'''| <= jerk`` (either may be inf).

    Stopping from speed ``v`` takes ``T = v / A + A / J`` with a point-symmetric velocity profile,
    so ``d = v T / 2 = v^2 / (2 A) + v A / (2 J)``; for ``v < A^2 / J`` the true profile
    (triangular acceleration) is shorter (``v^(3/2) / sqrt(J) <= (v^2 / A + v A / J) / 2``, the
    mean inequality), so the root below is conservative. Without an accel limit it is the
    triangular profile's ``v = (d^2 J)^(1/3)``.
    """
    d = max(float(distance), 0.0)
    if math.isinf(accel):
        return math.inf if math.isinf(jerk) else (d * d * jerk) ** (1.0 / 3.0)
    b = 0.0 if math.isinf(jerk) else accel / jerk  # v^2 / A + v b - 2 d = 0
    return 0.5 * accel * (-b + math.sqrt(b * b + 8.0 * d / accel))


class CommandFilter:
    """The arm's joint state under its rate limits, stepped toward a target each tick.

    Args:
        arm: the robot; its ``max_joint_accel`` / ``max_joint_jerk`` (None: unlimited) and joint
            limits are respected.
        max_joint_speed: rad/s (> 0), every joint's speed limit.
        q0: ``(n,)`` the start, at rest (default: set by the first :meth:`reset`/:meth:`step`).

    Raises:
        InputError: a bad argument.
    """

    def __init__(self, arm: PlanarArm, max_joint_speed: float, q0: ArrayLike | None = None):
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        self.arm = arm
        n = arm.n
        self.max_joint_speed = positive(max_joint_speed, "max_joint_speed")
        inf = np.full(n, math.inf)
        self._accel = inf if arm.max_joint_accel is None else arm.max_joint_accel
        self._jerk = inf if arm.max_joint_jerk is None else arm.max_joint_jerk
        self._otg: dict[float, Ruckig] = {}
        self._inp, self._out = InputParameter(n), OutputParameter(n)
        self._inp.max_velocity = [self.max_joint_speed] * n
        self._inp.max_acceleration = self._accel.tolist()
        self._inp.max_jerk = self._jerk.tolist()
        self.state: MotionState | None = None
        self._discrete = (np.zeros(n), np.zeros(n))  # finite-difference velocity, acceleration
        self._pending = (np.zeros(n), 1.0)  # the last proposal's q_now and dt
        if q0 is not None:
            self.reset(q0)

    def reset(self, q: ArrayLike) -> None:
        """At rest at ``q (n,)``."""
        z = np.zeros(self.arm.n)
        self.state = MotionState(as_config(q, self.arm.n, "q").copy(), z, z.copy())
        self._discrete = (z.copy(), z.copy())

    def measure(self, velocity: ArrayLike, acceleration: ArrayLike) -> None:
        """The arm's measured finite-difference velocity and acceleration over its last sample
        (rad/s, rad/s^2, each ``(n,)``: e.g. :attr:`sim.world.World.qdot` and ``qddot``). When
        they are not the filter's own, the next step starts from them."""
        v = as_config(velocity, self.arm.n, "velocity")
        a = as_config(acceleration, self.arm.n, "acceleration")
        dv, da = self._discrete
        if np.any(np.abs(v - dv) > SNAP) or np.any(np.abs(a - da) > SNAP):
            if self.state is not None:
                self.state = MotionState(self.state.position, v.copy(), a.copy())
        self._discrete = (v.copy(), a.copy())

    def stopping_speed(self, distance: float) -> float:
        """:func:`stopping_speed` of the most limited joint (rad/s)."""
        return stopping_speed(distance, float(self._accel.min()), float(self._jerk.min()))

    def near(self, offset: NDArray, dt: float) -> bool:
        """True when a target ``offset (n,)`` rad away (max norm) is within twice the stopping
        distance of the filter's state (:func:`stopping_distance` of its speed, plus the
        distance ``a^2 / (2 J)`` its acceleration adds) plus one tick at the speed limit: from
        there on, a position target, not a velocity, brings the arm to it."""
        if self.state is None:
            return False
        accel, jerk = float(self._accel.min()), float(self._jerk.min())
        v = float(np.abs(self.state.velocity).max())
        a = float(np.abs(self.state.acceleration).max())
        extra = 0.0 if math.isinf(jerk) else a * a / (2 * jerk)
        reach = 2 * (stopping_distance(v, accel, jerk)[0] + extra) + self.max_joint_speed * dt
        return float(np.abs(offset).max()) <= reach

    def safe_speed(self, clearance: float, obstacle_speed: float, margin: float) -> float:
        """The largest joint speed (rad/s, max norm, at most the speed limit) from which the
        arm stops before an obstacle ``clearance`` away, approaching at ``obstacle_speed``, can
        reach it with ``margin`` to spare: ``R d(v) + w T(v) + margin <= clearance``, with
        ``R = sum_k R_k`` (no arm point moves more than ``R`` per radian of max-norm joint motion,
        :attr:`~elastic.geometry.kinematics.PlanarArm.reach`) and ``d, T`` of
        :func:`stopping_distance` for the most limited joint (bisection; 0 when even a standing
        arm is too close, nan clearance included)."""
        if not clearance > margin:
            return 0.0
        accel, jerk = float(self._accel.min()), float(self._jerk.min())
        reach = float(self.arm.reach.sum())

        def fits(v: float) -> bool:
            d, t = stopping_distance(v, accel, jerk)
            return reach * d + obstacle_speed * t + margin <= clearance

        lo, hi = 0.0, self.max_joint_speed
        if fits(hi):
            return hi
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
        return lo

    def propose(
        self,
        q_now: ArrayLike,
        dt: float,
        target_position: ArrayLike | None = None,
        target_velocity: ArrayLike | None = None,
    ) -> MotionState:
        """The state ``dt`` s on, from ``q_now`` with the filter's velocity and acceleration,
        toward the target (module docstring); the filter's state is not changed (:meth:`accept`).

        Args:
            q_now: ``(n,)`` the measured configuration (rad); the velocity and acceleration are
                the last accepted state's (the arm is taken to track its commands).
            dt: s (> 0).
            target_position: ``(n,)`` rad, or None for a velocity target.
            target_velocity: ``(n,)`` rad/s (clipped to the speed limit); with a position, the
                velocity to arrive with (default 0); without one, the velocity to reach.

        Raises:
            InputError: bad arguments. (When ruckig finds no profile, the step is the hardest
            stop of the discrete rule, :mod:`elastic.control.rate_clamp`.)
        """
        n = self.arm.n
        q = as_config(q_now, n, "q_now")
        h = positive(dt, "dt")
        if self.state is None:  # from the measured state, at rest unless measured
            self.state = MotionState(q.copy(), *(x.copy() for x in self._discrete))
        self._pending = (q, h)
        v = np.where(np.abs(self.state.velocity) < SNAP, 0.0, self.state.velocity)
        a = np.where(np.abs(self.state.acceleration) < SNAP, 0.0, self.state.acceleration)
        vmax = self.max_joint_speed
        vt = np.zeros(n) if target_velocity is None else as_config(target_velocity, n, "target")
        vt = np.clip(np.where(np.abs(vt) < SNAP, 0.0, vt), -vmax, vmax)
        if target_position is None:
            out = self._velocity_step(q, v, a, vt, h)
            if self.arm.has_limits and not self._stops_inside(out):
                hold = ~self._stop_inside_per_joint(out)
                out = self._velocity_step(q, v, a, np.where(hold, 0.0, vt), h)
                if not self._stops_inside(out):
                    out = self._velocity_step(q, v, a, np.zeros(n), h)
        else:
            p = self.arm.clip(as_config(target_position, n, "target_position"))
            if np.all(np.abs(p - q) < SNAP) and not (vt.any() or v.any() or a.any()):
                return MotionState(p, np.zeros(n), np.zeros(n))
            out = self._run(ControlInterface.Position, q, v, a, h, vt, p)
        if self.arm.has_limits:  # rounding only: the profiles stay inside
            out = MotionState(self.arm.clip(out.position), out.velocity, out.acceleration)
        dv, da = self._discrete
        accel = None if self.arm.max_joint_accel is None else self._accel
        jerk = None if self.arm.max_joint_jerk is None else self._jerk
        dq, clamped = clamp_step(out.position - q, dv, da, h, accel, jerk, FILTER_SLACK)
        if clamped:  # the discrete state is the arm's: restart the profile from it
            v1 = dq / h
            out = MotionState(q + dq, v1, (v1 - dv) / h)
        return out

    def accept(self, state: MotionState) -> None:
        """Make ``state`` the filter's (the command that was sent), from the last proposal's
        ``q_now`` and ``dt``."""
        q, h = self._pending
        dv = self._discrete[0]
        v1 = (state.position - q) / h
        self._discrete = (v1, (v1 - dv) / h)
        self.state = state

    def step(
        self,
        q_now: ArrayLike,
        dt: float,
        target_position: ArrayLike | None = None,
        target_velocity: ArrayLike | None = None,
    ) -> MotionState:
        """:meth:`propose`, then :meth:`accept` it."""
        out = self.propose(q_now, dt, target_position, target_velocity)
        self.accept(out)
        return out

    # ------------------------------------------------------------------ ruckig
    def _velocity_step(
        self, q: NDArray, v: NDArray, a: NDArray, vt: NDArray, h: float
    ) -> MotionState:
        if np.all(np.abs(v - vt) < SNAP) and not a.any():  # already at the target velocity
            return MotionState(q + vt * h, vt.copy(), np.zeros_like(vt))
        return self._run(ControlInterface.Velocity, q, v, a, h, vt, None)

    def _prepare(
        self, interface: ControlInterface, q: NDArray, v: NDArray, a: NDArray, vt: NDArray
    ) -> InputParameter:
        inp = self._inp
        inp.control_interface = interface
        inp.current_position, inp.current_velocity = q.tolist(), v.tolist()
        inp.current_acceleration = a.tolist()
        inp.target_velocity, inp.target_acceleration = vt.tolist(), [0.0] * self.arm.n
        inp.target_position = q.tolist()
        if interface == ControlInterface.Position and self.arm.has_limits:
            inp.min_position, inp.max_position = self.arm.lower.tolist(), self.arm.upper.tolist()
        else:
            inp.min_position = [-math.inf] * self.arm.n
            inp.max_position = [math.inf] * self.arm.n
        return inp

    def _run(
        self,
        interface: ControlInterface,
        q: NDArray,
        v: NDArray,
        a: NDArray,
        h: float,
        vt: NDArray,
        target: NDArray | None,
    ) -> MotionState:
        inp = self._prepare(interface, q, v, a, vt)
        if target is not None:
            inp.target_position = target.tolist()
        if not self._update(inp, h):
            return self._discrete_stop(q, h)
        out = self._out
        return MotionState(
            np.array(out.new_position), np.array(out.new_velocity), np.array(out.new_acceleration)
        )

    def _update(self, inp: InputParameter, h: float) -> bool:
        """One ruckig step into ``self._out``; False when ruckig finds no profile. A reused
        instance raised ``RuckigError`` ("error in step 2", synchronisation) on an input a fresh
        one solves (seen here), so a failure is retried on a fresh instance, then without
        synchronisation."""
        otg = self._otg.get(h)
        if otg is None:
            otg = self._otg[h] = Ruckig(self.arm.n, h)
        for attempt in range(3):
            if attempt:
                otg = self._otg[h] = Ruckig(self.arm.n, h)
            inp.synchronization = Synchronization.No if attempt == 2 else Synchronization.Time
            try:
                res = otg.update(inp, self._out)
            except RuckigError:
                continue
            if res in (Result.Working, Result.Finished):
                inp.synchronization = Synchronization.Time
                return True
        inp.synchronization = Synchronization.Time
        return False

    def _discrete_stop(self, q: NDArray, h: float) -> MotionState:
        """The hardest stop by the discrete rule (:func:`~elastic.control.rate_clamp.clamp_step`
        of ``dq = 0``): the last resort when ruckig finds no profile."""
        dv, da = self._discrete
        accel = None if self.arm.max_joint_accel is None else self._accel
        jerk = None if self.arm.max_joint_jerk is None else self._jerk
        dq, _ = clamp_step(np.zeros_like(q), dv, da, h, accel, jerk)
        v1 = dq / h
        return MotionState(q + dq, v1, (v1 - dv) / h)

    def _stop_extent(self, state: MotionState) -> tuple[NDArray, NDArray]:
        """``(lowest (n,), highest (n,))`` positions of the hardest stop from ``state``."""
        v = np.where(np.abs(state.velocity) < SNAP, 0.0, state.velocity)
        a = np.where(np.abs(state.acceleration) < SNAP, 0.0, state.acceleration)
        if not (v.any() or a.any()):
            return state.position, state.position
        inp = self._prepare(ControlInterface.Velocity, state.position, v, a, np.zeros_like(v))
        traj = Trajectory(self.arm.n)
        try:
            res = Ruckig(self.arm.n).calculate(inp, traj)
        except RuckigError:
            res = Result.Error
        if res not in (Result.Working, Result.Finished):  # unknown: not inside
            return np.full(self.arm.n, -math.inf), np.full(self.arm.n, math.inf)
        ext = traj.position_extrema
        return np.array([e.min for e in ext]), np.array([e.max for e in ext])

    def _stop_inside_per_joint(self, state: MotionState) -> NDArray:
        lo, hi = self._stop_extent(state)
        return (lo >= self.arm.lower) & (hi <= self.arm.upper)

    def _stops_inside(self, state: MotionState) -> bool:
        return bool(np.all(self._stop_inside_per_joint(state)))
