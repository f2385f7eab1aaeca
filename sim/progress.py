"""A plain-text progress bar for long runs (no dependency): ``[#####     ]  52% t=10.4s ...``.

It redraws one line with a carriage return, at most every ``interval`` seconds of wall time, on a
text stream (stderr by default); :meth:`ProgressBar.close` ends the line.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from sim.results import Progress


class ProgressBar:
    """Callable progress sink for :func:`sim.episode.run_episode`.

    Args:
        stream: where to draw (default ``sys.stderr``).
        width: characters inside the brackets.
        interval: minimum wall seconds between two redraws (the last update is always drawn).
    """

    def __init__(self, stream: TextIO | None = None, width: int = 30, interval: float = 0.25):
        self.stream = sys.stderr if stream is None else stream
        self.width = max(1, int(width))
        self.interval = float(interval)
        self._last = -float("inf")
        self._drawn = 0  # length of the last line drawn (0: nothing on the line)
        self._skipped: Progress | None = None  # the latest update not drawn yet
        self._text = ""  # the last line drawn

    @staticmethod
    def line(p: Progress, width: int = 30) -> str:
        """The text of one update, e.g. ``[###   ]  52% t=10.4s legs=3 contacts=0``."""
        filled = round(p.fraction * width)
        bar = "#" * filled + " " * (width - filled)
        return (
            f"[{bar}] {100 * p.fraction:3.0f}% t={p.sim_time:.1f}s legs={p.legs_completed} "
            f"contacts={p.contacts}"
        )

    def __call__(self, p: Progress) -> None:
        now = time.monotonic()
        if now - self._last < self.interval and p.tick < p.n_ticks:
            self._skipped = p
            return
        self._last, self._skipped = now, None
        text = self.line(p, self.width)
        if text == self._text:
            return
        self._text = text
        pad = " " * max(0, self._drawn - len(text))
        self.stream.write("\r" + text + pad)
        self.stream.flush()
        self._drawn = len(text)

    def close(self) -> None:
        """Draw the latest update if it was skipped, then end the line (if anything was drawn)."""
        if self._skipped is not None:
            self._last = -float("inf")
            self(self._skipped)
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = 0
