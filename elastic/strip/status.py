"""The elastic strip's verdict on one update: :class:`StripStatus` and the reasons it gives.

A strip that is not ok is either broken (one of :data:`BROKEN_REASONS`: the caller replans) or
:data:`BLOCKED_AHEAD` (a node is in collision only with the *predicted* obstacles: the caller may
follow the certified prefix, or hold). The break conditions are those of Quinlan & Khatib 1993 and
Brock & Khatib 2002: a configuration in collision, a gap that cannot be closed, the current
configuration not attachable, no convergence, the goal itself in collision.
"""

from __future__ import annotations

from dataclasses import dataclass

BROKEN_COLLISION = "node in collision"
BROKEN_GAP = "gap cannot be closed"
BROKEN_GOAL = "goal in collision"
BROKEN_ATTACH = "current configuration cannot be attached"
BROKEN_CONVERGENCE = "no convergence"
BROKEN_REASONS = (BROKEN_COLLISION, BROKEN_GAP, BROKEN_GOAL, BROKEN_ATTACH, BROKEN_CONVERGENCE)
BLOCKED_AHEAD = "blocked ahead (predicted)"
STATUS_REASONS = (*BROKEN_REASONS, BLOCKED_AHEAD)


@dataclass(frozen=True)
class StripStatus:
    """The verdict of one update.

    Attributes:
        ok: the strip connects ``q_now`` to the goal through certified free space.
        reason: ``None`` when ok, else one of :data:`BROKEN_REASONS` or :data:`BLOCKED_AHEAD`
            (``None`` before the first update).
        node: index of the offending node (for a gap, the segment's first node), or ``None``.
        min_clearance: smallest node clearance (length units; ``inf`` with no obstacles).
        nodes: number of nodes.
    """

    ok: bool
    reason: str | None
    node: int | None
    min_clearance: float
    nodes: int

    @property
    def broken(self) -> bool:
        """The strip cannot be used: the caller must replan (``reason in BROKEN_REASONS``).

        False when ok and when :data:`BLOCKED_AHEAD` (follow the certified prefix, or hold).
        """
        return self.reason in BROKEN_REASONS
