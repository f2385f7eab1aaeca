"""Planning latency in simulated time: how long the world waits for a controller's command.

A robot's world moves while its controller computes. :func:`sim.episode.run_episode` charges each
``controller.step`` a computation time ``c`` (s) in simulated time, chosen by
``EpisodeConfig.latency``:

- ``"none"``: ``c = 0``, the world waits for the controller (deterministic; separates the
  algorithm's quality from its speed);
- a number of seconds: ``c`` fixed, the same for every step (deterministic, reproducible);
- ``"measured"``: ``c`` is the wall time of the call (what the benchmarks and the demo run): the
  results then depend on the machine's speed and load.

The command computed from the snapshot at tick ``k`` takes effect after ``L = max(1, ceil(c /
dt))`` ticks (:func:`ticks_charged`). One tick is free: the world steps once per command anyway,
and the command "be at ``q`` after ``dt``" is executed over that tick, as with ``"none"``. A
longer computation costs ``L - 1`` more ticks, during which the world moves and the arm holds
still where its previous command took it: the arm is position-controlled, its last command was
"be at ``q_now`` after ``dt``" and has been carried out, and a position servo holds its last
set-point. Then the new command is executed over one tick (from ``q_now``, the configuration it
was computed from, so its speed bound still holds), and the controller's next snapshot is taken
``L`` ticks after the last. The rule is the same for every strategy.
"""

from __future__ import annotations

import math
import numbers

from elastic.errors import InputError

Latency = str | float
"""``"measured"``, ``"none"``, or a fixed charge in seconds (>= 0)."""

LATENCY_MODES: tuple[str, ...] = ("measured", "none")
"""The named latency models; any other latency is a number of seconds."""

PROGRAM_LATENCY = "measured"
"""The latency of ``python -m sim.dynamic`` and ``python -m sim.bench`` unless ``--latency``."""

_TOLERANCE = 1e-9  # ticks: a charge of exactly L ticks (0.05 s at 100 Hz) is L ticks, not L + 1


def check_latency(value: object) -> Latency:
    """``value`` as a latency: one of :data:`LATENCY_MODES`, or a finite number of seconds >= 0
    (returned as a float).

    Raises:
        InputError: anything else (the message lists what is valid).
    """
    if isinstance(value, str):
        if value in LATENCY_MODES:
            return value
    elif isinstance(value, numbers.Real) and not isinstance(value, bool):
        v = float(value)
        if math.isfinite(v) and v >= 0:
            return v
    raise InputError(
        f"latency must be 'measured', 'none' or a finite number of seconds >= 0, got {value!r}"
    )


def parse_latency(text: str) -> Latency:
    """A command-line latency: ``measured``, ``none`` or seconds (``0.02``).

    Raises:
        InputError: anything else.
    """
    if text in LATENCY_MODES:
        return text
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds >= 0):
        raise InputError(
            f"latency must be 'measured', 'none' or a number of seconds >= 0, got {text!r}"
        )
    return seconds


def latency_label(latency: Latency) -> str:
    """How a report names the latency model: ``"measured"``, ``"none"`` or ``"0.02 s"``."""
    return latency if isinstance(latency, str) else f"{latency:g} s"


def compute_seconds(latency: Latency, wall_seconds: float) -> float:
    """The computation time ``c`` (s) charged to a step that took ``wall_seconds`` of wall time."""
    if latency == "measured":
        return wall_seconds
    if latency == "none":
        return 0.0
    return float(latency)


def ticks_charged(seconds: float, dt: float) -> int:
    """``L = max(1, ceil(seconds / dt))``: the ticks until a command computed for ``seconds`` takes
    effect (the first is free; the arm holds during the other ``L - 1``)."""
    return max(1, math.ceil(seconds / dt - _TOLERANCE))
