"""The recording's schema: entity paths, timelines, colours, event levels, the default blueprint.

Written by :class:`sim.record.Recorder`, read back by :mod:`sim.recording` and shown by
:mod:`sim.review`; every name here is public so the three agree on one copy.

Entity paths (y up: ``world`` carries the static transform ``scale (1, -1, 1)`` because Rerun's 2D
views are y-down; the default blueprint's 2D view has its origin at ``/``, above it):

====================================  ==========================================================
``world/walls``, ``world/pedestal``   static: the box edges, the disc around the base
``world/arm/links``, ``.../joints``   the arm (LineStrips2D: one two-point strip per link, at
                                      the world's radius of that link) and its joints (Points2D)
``world/obstacles/<i>``               Transform3D translation (obstacles only translate); static
                                      child ``shape`` (disc or outline), child ``velocity``
                                      (Arrows2D: one second of motion), child ``predicted``
                                      (LineStrips2D in the obstacle's frame: where the planner
                                      predicts it over :data:`PREDICTION_HORIZON`, along its
                                      path or at constant velocity; empty when at rest)
``world/strip/configs``, ``.../path`` the strip as faint arms; its end-effector path
``world/forces``                      Arrows2D: the strip's repulsive forces (``workspace_forces``)
``world/contacts``                    Points2D where a link touched an obstacle
``metrics/<name>``                    Scalars: :data:`STANDARD_METRICS` and any other metric given
``events``                            TextLog ``[kind] message``, level from :func:`event_level`
====================================  ==========================================================

Timelines: ``tick`` (sequence: the control tick) and ``sim_time`` (duration: simulated seconds).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType

import rerun.blueprint as rrb

TICK = "tick"
SIM_TIME = "sim_time"

WORLD = "world"
WALLS = "world/walls"
PEDESTAL = "world/pedestal"
ARM_LINKS = "world/arm/links"
ARM_JOINTS = "world/arm/joints"
OBSTACLES = "world/obstacles"
STRIP_CONFIGS = "world/strip/configs"
STRIP_PATH = "world/strip/path"
FORCES = "world/forces"
CONTACTS = "world/contacts"
METRICS = "metrics"
EVENTS = "events"

STANDARD_METRICS: tuple[str, ...] = ("min_clearance", "tick_ms", "strip_nodes", "fallbacks")
"""Plotted on every run: clearance at ``q_now`` (length units), ``controller.step`` wall time (ms),
strip nodes, cumulative fallbacks; and an episode's joint rates,
:data:`sim.rate_limits.RATE_METRICS`."""


RGB = tuple[int, int, int]
ARM_COLOR: RGB = (60, 120, 230)
JOINT_COLOR: RGB = (20, 40, 90)
STRIP_COLOR: tuple[int, int, int, int] = (90, 140, 220, 50)  # RGBA: faint arms
PATH_COLOR: RGB = (250, 170, 40)
FORCE_COLOR: RGB = (230, 50, 50)
CONTACT_COLOR: RGB = (220, 0, 200)
MOVING_COLOR: RGB = (240, 130, 40)
STATIC_COLOR: RGB = (140, 140, 140)
PREDICTION_COLOR: RGB = (40, 170, 160)
WALL_COLOR: RGB = (60, 60, 60)
PEDESTAL_COLOR: RGB = (90, 90, 90)

PREDICTION_HORIZON = 3.0
"""s of each obstacle's predicted path drawn (``world/obstacles/<i>/predicted``)."""

PREDICTION_SAMPLES = 31
"""Points of a drawn predicted path, evenly spaced in time (0.1 s apart over the horizon)."""

CONTACT_GRAZE = 0.02
"""Contacts at most this deep (length units) are logged WARN, deeper ones ERROR."""

EVENT_LEVELS: Mapping[str, str] = MappingProxyType(
    {
        "plan": "INFO",
        "strip_broken": "WARN",
        "fallback_planned": "INFO",
        "fallback_failed": "ERROR",
        "plan_stale": "WARN",
        "goal_occupied": "INFO",  # waiting for an obstacle to leave the goal is expected
        "goal_reached": "INFO",
        "evade": "WARN",
        "hold": "WARN",
        "lookahead": "INFO",
        "lookahead_search": "INFO",
        "lookahead_lost": "ERROR",
        "leg": "INFO",
        "interrupted": "WARN",
    }
)
"""Event kind -> TextLog level (``INFO``, ``WARN``, ``ERROR``); any other kind is ``INFO``."""

_EVENT_TEXT = re.compile(r"^\[(\w+)\]\s*")


def event_level(kind: str) -> str:
    """The TextLog level of an event of this kind (:data:`EVENT_LEVELS`, else ``INFO``)."""
    return EVENT_LEVELS.get(kind, "INFO")


def contact_level(depth: float) -> str:
    """``WARN`` for a graze (``depth <= CONTACT_GRAZE``), ``ERROR`` for a deeper contact."""
    return "WARN" if depth <= CONTACT_GRAZE else "ERROR"


def event_text(kind: str, message: str) -> str:
    """The ``events`` line of one event: ``[kind] message``."""
    return f"[{kind}] {message}"


def event_kind(text: str) -> str:
    """The kind of an ``events`` line written by :func:`event_text` (``message`` otherwise)."""
    m = _EVENT_TEXT.match(text)
    return m.group(1) if m else "message"


def obstacle_path(i: int) -> str:
    """The entity of obstacle ``i`` (its translation; children ``shape`` and ``velocity``)."""
    return f"{OBSTACLES}/{int(i)}"


def prediction_path(i: int) -> str:
    """The entity of obstacle ``i``'s predicted path (in the obstacle's frame)."""
    return f"{obstacle_path(i)}/predicted"


def metric_path(name: str) -> str:
    """The entity of metric ``name``."""
    return f"{METRICS}/{name}"


def default_blueprint(*, follow: bool = False) -> rrb.Blueprint:
    """The 2D world view beside the metrics' time series and the event log.

    ``follow``: the time panel, collapsed to one line, follows the newest data (the cursor rests
    at the end), as for a picture of the state at the end of a (cut) recording.
    """
    time_panel = (
        rrb.TimePanel(timeline=SIM_TIME, play_state="following", state="collapsed")
        if follow
        else rrb.TimePanel(timeline=SIM_TIME)
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="world", origin="/", contents=[f"/{WORLD}/**"]),
            rrb.Vertical(
                rrb.TimeSeriesView(name="min clearance", origin=f"/{metric_path('min_clearance')}"),
                rrb.TimeSeriesView(name="tick ms", origin=f"/{metric_path('tick_ms')}"),
                rrb.TimeSeriesView(name="joint accel", origin=f"/{metric_path('joint_accel')}"),
                rrb.TimeSeriesView(name="joint jerk", origin=f"/{metric_path('joint_jerk')}"),
                rrb.TimeSeriesView(
                    name="strip",
                    origin=f"/{METRICS}",
                    contents=[f"/{metric_path('strip_nodes')}", f"/{metric_path('fallbacks')}"],
                ),
                rrb.TextLogView(name="events", origin=f"/{EVENTS}"),
            ),
            column_shares=[3, 2],
        ),
        time_panel,
        collapse_panels=True,
    )
