"""What the replanner asks for in one control tick: :class:`Command`."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import NDArray

from elastic.control.events import Event
from elastic.strip.status import StripStatus


@dataclass(frozen=True, eq=False)
class Command:
    """What the replanner asks for this tick.

    Attributes:
        q: ``(n,)`` configuration to be at after ``dt`` (rad); ``|q - q_now|_inf <= v dt``.
        qdot: ``(n,)`` joint velocity ``(q - q_now) / dt`` (rad/s).
        status: the strip's status this tick, or None before any strip exists.
        events: the :class:`~elastic.control.events.Event` records of this tick, in order.
        mode: "follow" (along the strip), "goal" (at the goal), "evade", "hold" or "continue"
            (the lookahead's certified continuation followed, :mod:`elastic.control.lookahead`).
        certificate: how the motion ``q_now -> q`` was certified, one of
            :data:`elastic.control.motion.CERTIFICATES`:
            "robust" (:func:`~elastic.planners.certify.certify_motion`: free for any obstacle
            motion at
            speed <= v_max), "predicted" (``certify_path`` with times ``[0, dt]``: free if the
            obstacles keep their velocities; used only when no robust motion exists; with the
            lookahead, also a continuation's step certified against the inflated prediction
            only) or "none" (a forced hold).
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
