"""The replanning loop: :class:`Replanner` (one ``step`` per control tick, returning a
:class:`Command`), its plan handling (the strip kept, replanned when broken), the evasion, the
certified motion of each tick, the plan worker that runs the fallback beside the loop, and the
:class:`Event` records a review reads.
"""

from elastic.control.command import Command
from elastic.control.events import EVENT_KINDS, Event
from elastic.control.replanner import Replanner

__all__ = ["EVENT_KINDS", "Command", "Event", "Replanner"]
