"""What an episode reports: :class:`Progress` while it runs, :class:`EpisodeResult` at the end."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sim.world import Contact

if TYPE_CHECKING:
    from sim.episode_config import EpisodeConfig


@dataclass(frozen=True)
class Progress:
    """What a progress callback sees (times in s)."""

    tick: int  # ticks done
    n_ticks: int  # ticks of the full episode
    sim_time: float
    wall_time: float
    legs_completed: int
    contacts: int
    min_clearance: float

    @property
    def fraction(self) -> float:
        """Ticks done / ticks planned, in [0, 1]."""
        return min(1.0, self.tick / self.n_ticks)


@dataclass
class EpisodeResult:
    """The metrics of one episode.

    Attributes:
        config: the episode's configuration.
        ticks: control ticks run.
        sim_seconds: simulated time (s).
        wall_seconds: wall time of the loop (s; wall clock).
        goals_reached: legs whose goal was reached (the first arrival of each leg).
        legs: legs started.
        contacts: link-obstacle touches reported by pymunk (ground truth).
        contact_events: the :class:`~sim.world.Contact` records (time, link, obstacle, point,
            depth).
        strip_breaks, fallbacks, fallback_failures, evasions, holds: the controllers' counters
            summed over the legs (0 for a counter a controller lacks).
        min_clearance: smallest clearance of the arm at a tick (units; +inf without obstacles).
        tick_ms: ``(steps,)`` wall time of each ``controller.step`` (ms; wall clock); one per tick
            unless a step was charged more than one (``latency_ticks``).
        latency_ticks: ticks in which the world moved while the arm held, waiting for a command
            still being computed (:mod:`sim.latency`; 0 with ``latency="none"``).
        time_to_goal: simulated seconds from the start of each completed leg to its arrival.
        path_length: executed joint-space path length ``sum |wrap_angle(q_{k+1} - q_k)|_2`` (rad).
        limit_violations: ticks at whose end the arm's configuration was outside its joint
            limits (0 for an arm without limits).
        self_collisions: ticks at whose end two non-adjacent links of the arm touched (its
            self-distance <= 0; 0 for an arm without self-collision pairs).
        accel_violations, jerk_violations: commands that asked the world for more than the arm's
            ``max_joint_accel`` / ``max_joint_jerk`` (:mod:`sim.rate_limits`; 0 without one).
        interrupted: the loop was stopped by Ctrl-C.
        event_counts: events of the controllers and of the episode, by kind (e.g.
            ``goal_occupied``, ``leg``, ``interrupted``).
    """

    config: EpisodeConfig
    ticks: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    goals_reached: int = 0
    legs: int = 0
    contacts: int = 0
    contact_events: list[Contact] = field(default_factory=list)
    strip_breaks: int = 0
    fallbacks: int = 0
    fallback_failures: int = 0
    evasions: int = 0
    holds: int = 0
    min_clearance: float = math.inf
    tick_ms: NDArray = field(default_factory=lambda: np.zeros(0))
    latency_ticks: int = 0
    time_to_goal: list[float] = field(default_factory=list)
    path_length: float = 0.0
    limit_violations: int = 0
    self_collisions: int = 0
    accel_violations: int = 0
    jerk_violations: int = 0
    interrupted: bool = False
    event_counts: dict[str, int] = field(default_factory=dict)

    WALL_FIELDS = ("wall_seconds", "tick_ms")
    """The only fields that depend on the wall clock, unless ``config.latency`` is "measured"
    (then when each command takes effect does too)."""

    def tick_ms_percentile(self, p: float) -> float:
        """The ``p``-th percentile of ``tick_ms`` (nan for an empty run)."""
        return float(np.percentile(self.tick_ms, p)) if len(self.tick_ms) else math.nan

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second (nan before any tick)."""
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.nan

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of the metrics (non-finite floats become None)."""
        out: dict[str, Any] = {
            "strategy": self.config.strategy,
            "latency": self.config.latency,
            "contacts": self.contacts,
            "goals_reached": self.goals_reached,
            "legs": self.legs,
            "strip_breaks": self.strip_breaks,
            "fallbacks": self.fallbacks,
            "fallback_failures": self.fallback_failures,
            "evasions": self.evasions,
            "holds": self.holds,
            "min_clearance": _finite(self.min_clearance),
            "ticks": self.ticks,
            "latency_ticks": self.latency_ticks,
            "tick_ms_p50": _finite(self.tick_ms_percentile(50)),
            "tick_ms_p99": _finite(self.tick_ms_percentile(99)),
            "tick_ms_p999": _finite(self.tick_ms_percentile(99.9)),
            "tick_ms_max": _finite(float(self.tick_ms.max()) if len(self.tick_ms) else math.nan),
            "sim_seconds": self.sim_seconds,
            "wall_seconds": self.wall_seconds,
            "realtime_factor": _finite(self.realtime_factor),
            "time_to_goal": list(self.time_to_goal),
            "path_length": self.path_length,
            "limit_violations": self.limit_violations,
            "self_collisions": self.self_collisions,
            "accel_violations": self.accel_violations,
            "jerk_violations": self.jerk_violations,
            "interrupted": self.interrupted,
            "event_counts": dict(self.event_counts),
            "contact_events": [
                {
                    "time": c.time,
                    "link": c.link,
                    "obstacle": c.obstacle,
                    "point": [_finite(float(x)) for x in c.point],
                    "depth": c.depth,
                }
                for c in self.contact_events
            ],
            "config": asdict(self.config),
        }
        return out


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None
