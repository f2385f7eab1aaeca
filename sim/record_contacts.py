"""Contacts in a recording: rate-limited ``[contact]`` event lines and the contact points.

A link pushing an obstacle touches it again and again (pymunk's begin, separate, begin...): one
message per (link, obstacle) pair is logged at most every :data:`CONTACT_LOG_INTERVAL` s of sim
time, and the touches in between are counted and reported with the next message of that pair or
at :meth:`ContactReporter.flush`. Every contact point is drawn (``world/contacts``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from sim import schema

if TYPE_CHECKING:
    from sim.contacts import Contact

CONTACT_LOG_INTERVAL = 0.25  # s of sim time between two contact messages of one link/obstacle

#: ``emit(tick, sim_time, entity, archetype)``: log ``archetype`` under ``entity`` at that time.
Emit = Callable[[int, float, str, Any], None]

Pair = tuple[int, int]  # (link, obstacle)


class ContactReporter:
    """Turns the world's contacts into event lines and points, through ``emit``.

    Args:
        emit: logs one archetype at a tick and sim time (the recorder sets the stream's time).
        interval: sim-time seconds between two messages of one (link, obstacle) pair.
    """

    def __init__(self, emit: Emit, interval: float = CONTACT_LOG_INTERVAL) -> None:
        self._emit = emit
        self._interval = float(interval)
        self._seen = 0
        self._backlog: dict[Pair, list[Contact]] = {}
        self._logged: dict[Pair, float] = {}
        self._points: list[NDArray] = []

    def new(self, contacts: Sequence[Contact]) -> list[Contact]:
        """The contacts of ``contacts`` (the world's growing list) not seen before."""
        if len(contacts) <= self._seen:
            return []
        out = list(contacts[self._seen :])
        self._seen = len(contacts)
        return out

    @property
    def pending(self) -> bool:
        """Whether touches wait to be reported (a pair's message is not due yet)."""
        return bool(self._backlog)

    def log(self, tick: int, t: float, contacts: Sequence[Contact]) -> None:
        """Take ``contacts`` (new at ``t`` s) and log every pair's message that is due."""
        self._points.extend(c.point for c in contacts)
        for c in contacts:
            self._backlog.setdefault((c.link, c.obstacle), []).append(c)
        for pair in list(self._backlog):
            last = self._logged.get(pair, -math.inf)
            if t - last >= self._interval:
                self._report(tick, t, pair, self._backlog.pop(pair))
                self._logged[pair] = t

    def _report(self, tick: int, t: float, pair: Pair, cs: list[Contact]) -> None:
        """One ``[contact]`` line for ``cs`` (one pair's touches); level from the deepest."""
        depth = max(float(c.depth) for c in cs)
        p = cs[0].point
        more = f", {len(cs)} touches until t = {cs[-1].time:.3f} s" if len(cs) > 1 else ""
        message = (
            f"link {pair[0]} touched obstacle {pair[1]} at ({p[0]:.2f}, {p[1]:.2f}), "
            f"t = {cs[0].time:.3f} s, depth {depth:.3f}{more}"
        )
        text = schema.event_text("contact", message)
        self._emit(tick, t, schema.EVENTS, rr.TextLog(text, level=schema.contact_level(depth)))

    def log_points(self, tick: int, t: float) -> None:
        """Draw the contact points gathered since the last call (nothing without any)."""
        if self._points:
            self._emit(tick, t, schema.CONTACTS, rr.Points2D(np.array(self._points)))
            self._points = []

    def flush(self, tick: int, t: float) -> None:
        """Report every waiting pair and draw the points, at ``tick`` / ``t``."""
        for pair in list(self._backlog):
            self._report(tick, t, pair, self._backlog.pop(pair))
        self.log_points(tick, t)
