"""Structured events of the replanning loop, for recorders and tests (no logging, no printing).

Each :class:`Event` is an immutable record of something the
:class:`~elastic.control.replanner.Replanner`
decided during one tick; ``time`` is the replanner's own clock (the sum of the ``dt`` it was given),
never wall time. Wall-clock planning durations are data (``seconds``), measured with
``time.perf_counter``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from elastic.errors import InputError, UnknownOptionError

EVENT_KINDS: tuple[str, ...] = (
    "plan",  # the initial planner produced a trajectory; a strip was built on it
    "strip_broken",  # the strip reported it is broken (reason, node); the fallback runs next
    "fallback_planned",  # the fallback produced a trajectory; a new strip was built on it
    "fallback_failed",  # the fallback (or the strip built on its plan) failed; safe mode
    "plan_stale",  # an asynchronous plan, certified where made, failed re-certification: replan
    "goal_occupied",  # the goal is in collision, no plan can reach it: waiting (once per wait)
    "goal_reached",  # the arm arrived within goal_tolerance of the goal (once per arrival)
    "evade",  # the arm started moving along the repulsive field instead of the strip
    "hold",  # the arm started holding still (safe mode...); every tick while nothing is certified
    "lookahead",  # the kind of certified continuation taken changed (margin, horizon in message)
    "lookahead_search",  # a space-time search answered (a continuation, or why there is none)
    "lookahead_lost",  # no certified continuation: the myopic step was taken (once per loss)
)


@dataclass(frozen=True)
class Event:
    """One decision of the replanner.

    Attributes:
        kind: one of :data:`EVENT_KINDS`.
        time: the replanner's clock when it happened (s, sum of the ``dt`` given to ``step``).
        message: a one-line human-readable description.
        reason: why (a planner's ``PlanningError.reason``, the strip's break reason, ...), if any.
        planner: class name of the planner involved (``plan`` / ``fallback_*``), if any.
        seconds: wall-clock planning time (s, ``time.perf_counter``), if a planner ran.
        node: strip node involved (``strip_broken``), if any.
        clearance: the clearance that triggered the event (length units), if any.
    """

    kind: str
    time: float
    message: str
    reason: str | None = None
    planner: str | None = None
    seconds: float | None = None
    node: int | None = None
    clearance: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in EVENT_KINDS:
            raise UnknownOptionError("event kind", self.kind, EVENT_KINDS)
        if not math.isfinite(self.time):
            raise InputError(f"event time must be finite, got {self.time!r}")
        if not isinstance(self.message, str):
            raise InputError(f"event message must be a str, got {type(self.message).__name__}")
