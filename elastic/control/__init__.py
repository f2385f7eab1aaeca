"""The replanning loop: :class:`Replanner` (one ``step`` per control tick, returning a
:class:`Command`), its plan handling (the strip kept, replanned when broken), the evasion, the
certified motion of each tick, the plan worker that runs the fallback beside the loop, and the
:class:`Event` records a review reads. Under an arm's acceleration and jerk limits, every command
goes through the ruckig :class:`CommandFilter` (:mod:`elastic.control.limited_command`).
"""

from elastic.control.command import Command
from elastic.control.command_filter import CommandFilter, MotionState
from elastic.control.events import EVENT_KINDS, Event
from elastic.control.replanner import Replanner

__all__ = ["EVENT_KINDS", "Command", "CommandFilter", "Event", "MotionState", "Replanner"]
