"""The campaign's progress line: episodes done, rate, elapsed time, time left, failures, errors.

``[#####     ]  52/100 episodes  2.6/s  elapsed 20s  eta 18s  failed 3  (last: ...)``, with
``errors N`` (episodes whose worker died on every attempt) and ``retried N`` once there are any,
after a first line with the Dask dashboard's address when there is one.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO


class CampaignProgress:
    """Call it with each finished episode's record (``success``, ``strategy``, ``mode``,
    ``count``, ``speed``, ``seed``, or ``error`` for an error record); it redraws one line
    and ends it after ``total``.

    Args:
        total: episodes of the campaign.
        stream: where to draw (default stderr).
        width: characters of the bar.
        done: episodes already finished (a resumed campaign's, from the store): counted in the
            bar, not in the rate.
        dashboard: the Dask dashboard's URL, printed once first.
    """

    def __init__(
        self,
        total: int,
        stream: TextIO | None = None,
        width: int = 30,
        done: int = 0,
        dashboard: str | None = None,
    ) -> None:
        self.total = max(1, total)
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.start = time.monotonic()
        self.done = done
        self.ran = 0  # episodes finished in this run (the rate's numerator)
        self.failed = 0
        self.errors = 0
        self.retries = 0
        if dashboard:
            self.stream.write(f"dask dashboard: {dashboard}\n")
            self.stream.flush()

    def retried(self, job: Any, error: BaseException) -> None:
        """An episode's worker died and the episode was submitted again."""
        self.retries += 1

    def __call__(self, record: dict[str, Any]) -> None:
        self.done += 1
        self.ran += 1
        if "error" in record:
            self.errors += 1
        else:
            self.failed += not record["success"]
        frac = min(1.0, self.done / self.total)
        elapsed = time.monotonic() - self.start
        rate = self.ran / elapsed if elapsed > 0 else math.nan
        eta = (self.total - self.done) / rate if rate > 0 else math.nan
        bar = "#" * round(frac * self.width)
        extra = "".join(
            f"  {name} {n}" for name, n in (("errors", self.errors), ("retried", self.retries)) if n
        )
        line = (
            f"\r[{bar:<{self.width}}] {self.done:>4}/{self.total} episodes  {rate:.1f}/s  "
            f"elapsed {_duration(elapsed)}  eta {_duration(eta)}  failed {self.failed}{extra}  "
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
    h, m = divmod(m, 60)
    if h:
        return f"{h}h{m:02d}m"
    return f"{m}m{sec:02d}s" if m else f"{sec}s"
