"""The campaign's progress line: episodes done, elapsed time, estimated time left, failures."""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO


class CampaignProgress:
    """``[#####     ]  52/100 episodes  elapsed 1m03s  eta 58s  failed 3`` on a stream.

    Call it with each finished episode's record (``success``, ``strategy``, ``mode``,
    ``count``, ``speed``, ``seed``); it redraws one line and ends it after ``total``.
    """

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30) -> None:
        self.total = max(1, total)
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.start = time.monotonic()
        self.done = 0
        self.failed = 0

    def __call__(self, record: dict[str, Any]) -> None:
        self.done += 1
        self.failed += not record["success"]
        frac = self.done / self.total
        elapsed = time.monotonic() - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else math.nan
        bar = "#" * round(frac * self.width)
        line = (
            f"\r[{bar:<{self.width}}] {self.done:>4}/{self.total} episodes  elapsed "
            f"{_duration(elapsed)}  eta {_duration(eta)}  failed {self.failed}  "
            f"(last: {record['strategy']} {record['mode']} n={record['count']} "
            f"v={record['speed']:g} seed={record['seed']})"
        )
        self.stream.write(line[: 150 + 1].ljust(120))
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    m, sec = divmod(round(s), 60)
    return f"{m}m{sec:02d}s" if m else f"{sec}s"
