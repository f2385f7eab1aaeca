"""The state of one episode's loop, advanced one controller step at a time (:class:`EpisodeLoop`).

:func:`sim.episode.run_episode` builds it and drives it; the steps of one call of
:meth:`EpisodeLoop.step` are those of :mod:`sim.episode`'s docstring, with the latency model of
:mod:`sim.latency`: the controller's step is charged ``L`` ticks, the world moves ``L - 1`` ticks
with the arm held, then one tick with the command.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.angles import wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.self_collision import self_clearance
from sim.arms import shuttle_ends
from sim.controller import ControlCommand, Controller, ControllerFactory, EpisodeEvent, EventRecord
from sim.latency import compute_seconds, ticks_charged
from sim.rate_limits import RATE_METRICS
from sim.results import EpisodeResult, Progress
from sim.world import World

if TYPE_CHECKING:
    from sim.episode_config import EpisodeConfig
    from sim.record import Recorder

COUNTERS: tuple[str, ...] = ("breaks", "fallbacks", "fallback_failures", "evasions", "holds")
"""The :class:`~sim.controller.Controller` counters summed over an episode's legs."""
PROGRESS_HZ = 20.0  # progress callbacks per second of simulated time


def close_controller(ctrl: Any) -> None:
    """Call ``ctrl.close()`` when the controller has one (it may own a planner thread or
    process: :meth:`elastic.control.replanner.Replanner.close`)."""
    close = getattr(ctrl, "close", None)
    if callable(close):
        close()


class EpisodeLoop:
    """One episode's world, controller and metrics; :meth:`step` advances it.

    Args:
        config: the episode (:class:`sim.episode_config.EpisodeConfig`).
        arm, world: its arm and world (the arm at PARK).
        factory: builds the controller of each leg.
        recorder, progress, clock: as for :func:`sim.episode.run_episode`.
    """

    def __init__(
        self,
        config: EpisodeConfig,
        arm: PlanarArm,
        world: World,
        factory: ControllerFactory,
        recorder: Recorder | None,
        progress: Callable[[Progress], None] | None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.config, self.factory, self.clock = config, factory, clock
        self.recorder, self.progress = recorder, progress
        self.arm, self.world = arm, world
        if recorder is not None and recorder.world is None:
            recorder.attach(self.world)
        park, goal = shuttle_ends(config.arm, arm)
        self.ends = (goal, park)
        self.report_every = max(1, round(config.rate / PROGRESS_HZ))
        self.result = EpisodeResult(config, legs=1)
        self.leg, self.leg_start, self.arrived, self.rested = 0, 0.0, False, 0.0
        self.k = 0  # world ticks done
        self.latency_ticks = 0  # ticks the arm held while a step was being computed
        self.finished = False  # the last leg's goal was reached and rested at
        self.tick_ms: list[float] = []  # one per controller step
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.kinds: Counter[str] = Counter()  # events by kind
        self.min_clear = math.inf
        self.path_length = 0.0
        self.limit_violations = 0  # ticks that ended outside the joint limits
        self.self_collisions = 0  # ticks that ended with two links of the arm touching
        self.scene = self.world.snapshot()
        self.q_now = self.world.q
        self.start = self.clock()
        self.ctrl: Controller | None = None
        self.ctrl = factory(self.arm, self.ends[0], config)

    # ------------------------------------------------------------------ one controller step
    def step(self) -> None:
        """Perceive, command, hold while the command is computed (``L - 1`` ticks), execute it
        over one tick, advance the legs; every tick is recorded.

        An arm with rate limits cannot hold at once: over the held ticks it goes on with the
        previous command's intent, and the late command is taken from where the arm has got to,
        both by the controller's ``retarget(q, dt, latest)``
        (:meth:`elastic.control.replanner.Replanner.retarget`); a controller without one brakes
        as hard as the limits allow instead."""
        assert self.ctrl is not None
        c = self.config
        t_step = self.world.time
        cmd, clearance = self._command()
        charged = ticks_charged(compute_seconds(c.latency, 1e-3 * self.tick_ms[-1]), c.dt)
        held = min(charged - 1, c.n_ticks - self.k)
        strip = self.ctrl.strip
        to_record: list[EventRecord] = list(cmd.events)
        metrics = {"min_clearance": clearance, "tick_ms": self.tick_ms[-1]}
        limited = self.arm.rate_limited
        for _ in range(held):  # the world moves, the arm holds (goes on, under rate limits)
            if limited:
                self._actuate(self._late(latest=False), None)
            else:
                self._actuate(self.q_now, np.zeros(self.arm.n))
            self._record(to_record, strip, metrics)
            to_record, metrics = [], {"min_clearance": self._clearance_now()}
        self.latency_ticks += held
        executed = self.k < c.n_ticks
        if executed and held and limited:
            self._actuate(self._late(latest=True), None)
        elif executed:
            self._actuate(cmd.q, cmd.qdot)
        legs: list[EventRecord] = []
        self._advance_legs(cmd.events, legs, t_step, (held + executed) * c.dt)
        if executed:
            self._record(to_record + legs, strip, metrics)

    def _late(self, latest: bool) -> NDArray:
        """Where a rate-limited arm goes in a tick of latency: the controller's previous command
        (``latest=False``, while the next is computed) or its late one taken again from where the
        arm is, by its ``retarget(q, dt, latest)``; the hardest stop without one."""
        retarget = getattr(self.ctrl, "retarget", None)
        if retarget is None:
            return self.world.braking_pose()
        self._measure()
        q: NDArray = retarget(self.world.q, self.config.dt, latest)
        return q

    def _measure(self) -> None:
        """Tell a controller that takes them the arm's velocity and acceleration (rate limits)."""
        measure = getattr(self.ctrl, "measure_rates", None)
        if measure is not None and self.arm.rate_limited:
            measure(*self.world.rates)

    def _command(self) -> tuple[ControlCommand, float]:
        """The controller's command for the current snapshot, and the clearance at ``q_now``
        (the command's when it carries a finite one, else measured against the same scene)."""
        assert self.ctrl is not None
        self._measure()
        t0 = self.clock()
        cmd = self.ctrl.step(self.q_now, self.scene, self.config.dt)
        self.tick_ms.append(1e3 * (self.clock() - t0))
        clearance = float(cmd.clearance)
        if not math.isfinite(clearance):
            clearance = self._clearance_now()
        self.min_clear = min(self.min_clear, clearance)
        return cmd, clearance

    def _clearance_now(self) -> float:
        """Clearance at ``q_now`` against the current snapshot (kept in the minimum)."""
        rho = float(self.scene.clearance(self.arm, self.q_now)) if len(self.scene) else math.inf
        self.min_clear = min(self.min_clear, rho)
        return rho

    def _actuate(self, q: NDArray, qdot: NDArray | None) -> None:
        """Step the world once toward ``q``; the new configuration and snapshot."""
        self.world.step(q, qdot)
        q_next = self.world.q
        if self.arm.has_limits and not self.arm.within_limits(q_next):
            self.limit_violations += 1
        if self.arm.self_pairs.size and not float(self_clearance(self.arm, q_next)) > 0:
            self.self_collisions += 1
        dq = wrap_angle(q_next - self.q_now)
        self.path_length += math.sqrt(float(dq @ dq))
        self.q_now = q_next
        self.scene = self.world.snapshot()
        self.k += 1

    def _record(self, events: Sequence[EventRecord], strip: Any, metrics: dict[str, float]) -> None:
        """Count the tick's events, log the tick just done, report progress when due."""
        for e in events:
            self.kinds[e.kind] += 1
        if self.recorder is not None:
            velocity, acceleration = self.world.rates
            rates = (velocity, acceleration, self.world.jerk)
            for name, x in zip(RATE_METRICS, rates, strict=True):
                metrics[name] = float(np.abs(x).max())
            self.recorder.log_tick(
                self.k - 1, self.world.time, self.q_now, strip=strip, events=events,
                metrics=metrics,
            )  # fmt: skip
        if self.k % self.report_every == 0:
            self.report()

    def _advance_legs(
        self, events: Sequence[EventRecord], legs: list[EventRecord], t_step: float, elapsed: float
    ) -> None:
        """Count an arrival (a ``goal_reached`` among the step's ``events``); after ``dwell`` s
        at the goal (``elapsed``: the step's simulated s) start the next leg, its event appended
        to ``legs``, or finish."""
        assert self.ctrl is not None
        r, c = self.result, self.config
        if not self.arrived and any(e.kind == "goal_reached" for e in events):
            self.arrived = True
            r.goals_reached += 1
            r.time_to_goal.append(t_step - self.leg_start)
        done = bool(self.ctrl.done)
        self.rested = self.rested + elapsed if done else 0.0
        if not (done and self.rested >= c.dwell):
            return
        if c.legs > 0 and self.leg + 1 >= c.legs:
            self.finished = True
            return
        self.close()
        self.leg += 1
        self.ctrl = self.factory(self.arm, self.ends[self.leg % 2], c)
        r.legs += 1
        self.leg_start, self.arrived, self.rested = self.world.time, False, 0.0
        to = "GOAL" if self.leg % 2 == 0 else "PARK"
        legs.append(EpisodeEvent("leg", f"leg {self.leg}: toward {to}"))

    # ------------------------------------------------------------------ between steps
    def catch_up(self) -> None:
        """Under measured latency: let a controller that plans beside the loop catch up with
        simulated time (``ctrl.catch_up()``,
        :meth:`elastic.control.replanner.Replanner.catch_up`)."""
        wait = getattr(self.ctrl, "catch_up", None)
        if callable(wait):
            wait()

    def pace(self) -> None:
        """Sleep until the wall clock has caught up with simulated time."""
        lag = self.world.time - (self.clock() - self.start)
        if lag > 0:
            time.sleep(lag)

    def report(self) -> None:
        """Call the progress callback (if any)."""
        if self.progress is not None:
            self.progress(
                Progress(
                    self.k, self.config.n_ticks, self.world.time,
                    self.clock() - self.start, self.result.goals_reached,
                    len(self.world.contacts), self.min_clear,
                )
            )  # fmt: skip

    # ------------------------------------------------------------------ the end
    def close(self) -> None:
        """Add the current controller's counters to the episode's and close it (once)."""
        ctrl, self.ctrl = self.ctrl, None
        if ctrl is None:
            return
        counts = self.counts
        for name in COUNTERS:
            counts[name] += getattr(ctrl, name)
        close_controller(ctrl)

    def finish(self) -> EpisodeResult:
        """The result, after the last step (or an interruption); closes the controller."""
        self.close()
        r = self.result
        r.wall_seconds = self.clock() - self.start
        if len(self.scene):
            self.min_clear = min(self.min_clear, float(self.scene.clearance(self.arm, self.q_now)))
        r.ticks, r.sim_seconds = self.k, self.world.time
        r.tick_ms = np.array(self.tick_ms)
        r.latency_ticks = self.latency_ticks
        r.min_clearance, r.path_length = self.min_clear, self.path_length
        r.limit_violations = self.limit_violations
        r.self_collisions = self.self_collisions
        r.accel_violations = self.world.accel_violations
        r.jerk_violations = self.world.jerk_violations
        r.contact_events = list(self.world.contacts)
        r.contacts = len(self.world.contacts)
        c = self.counts
        r.strip_breaks, r.fallbacks = c["breaks"], c["fallbacks"]
        r.fallback_failures, r.evasions, r.holds = c["fallback_failures"], c["evasions"], c["holds"]
        if r.interrupted:
            note = EpisodeEvent(
                "interrupted", f"interrupted by Ctrl-C at t = {r.sim_seconds:.2f} s"
            )
            self.kinds[note.kind] += 1
            if self.recorder is not None:
                self.recorder.log_event(note)
        r.event_counts = dict(self.kinds)
        self.report()
        if self.recorder is not None:
            self.recorder.flush()
        return r
