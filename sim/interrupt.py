"""Ctrl-C between ticks: a SIGINT during a loop is noted and acted on at the next safe point.

A ``KeyboardInterrupt`` raised in the middle of a tick can leave its parts out of step (the world
stepped but the tick not recorded, a counter bumped but its event not logged). Inside
:func:`deferred_sigint` the first SIGINT only sets a flag that the loop polls between ticks; a
second one raises ``KeyboardInterrupt`` at once, so a loop stuck inside one tick can still be
stopped. Outside the main thread (where Python delivers signals) it changes nothing.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def deferred_sigint() -> Iterator[Callable[[], bool]]:
    """Yield ``requested()``: True once a SIGINT arrived; the previous handler is restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    hits = 0

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal hits
        hits += 1
        if hits > 1:
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield lambda: hits > 0
    finally:
        signal.signal(signal.SIGINT, previous)
