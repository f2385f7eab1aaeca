"""The lookahead's tunables (:class:`LookaheadParams`), validated on construction.

The :class:`~elastic.control.replanner.Replanner` takes one as ``lookahead=`` (its default is
``LookaheadParams()``; ``lookahead=None`` is the myopic controller, every step certified for one
tick only). What each value governs is in :mod:`elastic.control.lookahead` (the invariant and
its cheap candidates, in the tick) and :mod:`elastic.control.search` (the space-time search).
Lengths in the scene's units, times in s.
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass
from typing import Any

from elastic.errors import InputError, UnknownOptionError
from elastic.params import real
from elastic.spacetime.margin import Margin
from elastic.validate import check_resolution_deg

DEFAULT_MARGIN = Margin(epsilon=0.05, accel=0.25, factor_v=2.0)
"""The lookahead's default margin. Measured on the campaign's worlds (``moving`` 6 discs at 2
units/s, ``crossing`` 5 at 1.5, ``moving`` 12 at 2.5; 6 seeds each, every 5th tick of 12 s), the
constant-velocity prediction's error is bimodal: exactly 0 in 86-93% of the samples at τ = 1 s
(no bounce in between), and 1-6 units after a bounce (p99 at τ = 1.5 s: 3.3-6.4 units). No
``a τ²/2`` bounds the bounces short of freezing the arm (a = 1, δ(1.5 s) = 1.2, left the
crossing worlds without any certified continuation from the start); a small a keeps ε and a
growing cushion, and a bounce is met by re-checking the continuation against every new
prediction (an invariant loss when nothing certifies, counted)."""


def _count(value: object, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class LookaheadParams:
    """Tunables of the lookahead invariant (every command has a certified continuation).

    Attributes:
        horizon: H, s (> 0): a command is taken only with a continuation certified over at
            least H after the commanded state (``dt + H`` from the snapshot).
        slack: s (>= 0): the cheap candidates and the search plan ``H + slack`` ahead, so that
            a stored continuation can be followed for ``slack`` s before it must be extended
            (by holding its end) to keep covering H.
        margin: δ(τ), the inflation of the predicted obstacles (:class:`Margin`); default
            ``Margin(epsilon=0.05, accel=0.25)``: :data:`DEFAULT_MARGIN`.
        row_dt: s (> 0): row spacing of the cheap candidates' holds (the check is dense
            between rows; rows only spare it bisection).
        max_depth: bisection levels per segment of the dense check (integer >= 0).
        escapes: escape candidates tried per tick (integer >= 0): the repulsive direction and
            the joint motions of the evasion, most aligned with the repulsion first.
        escape_time: s (> 0): an escape moves at the speed limit for this long, then holds.
        resolution_deg: the space-time search's lattice cell (degrees).
        search_interval: s (>= 0) between two space-time searches.
        search_slack: s (each >= 0): the search's horizons are ``H + each``, tried in turn
            until one finds a continuation (the longer covers the search's own latency beside
            the loop; the shorter must still exceed a tick, as the continuation is held to
            ``dt + H``).
        search: run the space-time search at all (when the strip is broken or missing, the goal
            occupied, or the cheap candidates fail).

    Raises:
        InputError: a value out of its range.
    """

    horizon: float = 1.5
    slack: float = 0.3
    margin: Margin = DEFAULT_MARGIN
    row_dt: float = 0.1
    max_depth: int = 8
    escapes: int = 9
    escape_time: float = 0.3
    resolution_deg: float = 2.0
    search_interval: float = 0.25
    search_slack: tuple[float, ...] = (0.3, 0.1)
    search: bool = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "horizon", real(self.horizon, "horizon", 0.0, strict=True))
        set_(self, "slack", real(self.slack, "slack", 0.0, strict=False))
        set_(self, "row_dt", real(self.row_dt, "row_dt", 0.0, strict=True))
        set_(self, "escape_time", real(self.escape_time, "escape_time", 0.0, strict=True))
        interval = real(self.search_interval, "search_interval", 0.0, strict=False)
        set_(self, "search_interval", interval)
        set_(self, "max_depth", _count(self.max_depth, "max_depth", 0))
        set_(self, "escapes", _count(self.escapes, "escapes", 0))
        set_(self, "resolution_deg", check_resolution_deg(self.resolution_deg))
        slack = self.search_slack
        if isinstance(slack, (str, bytes)) or not hasattr(slack, "__iter__") or not len(slack):
            raise InputError(f"search_slack must be a non-empty sequence of s, got {slack!r}")
        set_(self, "search_slack", tuple(real(x, "search_slack", 0.0, strict=False) for x in slack))
        if not isinstance(self.margin, Margin):
            raise InputError(f"margin must be a Margin, got {type(self.margin).__name__}")
        if not isinstance(self.search, bool):
            raise InputError(f"search must be a bool, got {self.search!r}")

    @property
    def plan_horizon(self) -> float:
        """``H + slack`` (s): how far ahead the candidates and the search plan."""
        return self.horizon + self.slack

    def replace(self, **overrides: Any) -> LookaheadParams:
        """A copy with ``overrides`` (field names) replaced, validated.

        Raises:
            UnknownOptionError: a name that is not a field.
        """
        valid = [f.name for f in dataclasses.fields(self)]
        for key in overrides:
            if key not in valid:
                raise UnknownOptionError("lookahead option", key, valid)
        return dataclasses.replace(self, **overrides)
