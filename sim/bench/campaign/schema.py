"""The campaign JSON's contract with the tools that read it: the keys, what they mean, the seams.

Top level (besides ``meta``, ``rows``, ``cells``, ``paired``, ``targets``, ``failures``,
``wall_targets``, ``wall_clock``, described in :mod:`sim.bench.campaign.document`)::

    latency: "measured" | "none" | seconds
    strategies -> name -> {success_rate, success_ci: [lo, hi], success_vs_oracle, contacts,
                           episodes, tick_ms_p50, tick_ms_p99, tick_ms_p999, tick_ms_max, ...}
    episodes: [{seed, arm, mode, count, speed, strategy, success, contacts, time_to_goal,
                oracle_feasible, oracle_success, oracle_time, ...}]

Episode rows (:data:`EPISODE_KEYS` first, then the diagnostics of
:func:`sim.bench.campaign.jobs.run_job`, e.g. ``goals_reached``, ``leg_times``, ``first_contact``):

- ``seed, arm, mode, count, speed``: the episode's robot (a preset of
  :data:`elastic.geometry.arm.PRESETS`) and layout (``count`` obstacles of ``mode`` at ``speed``
  units/s, seeded ``seed``); every strategy runs the same layouts, so rows with equal
  ``(mode, count, speed, seed, arm)`` are matched pairs;
- ``strategy``, ``success`` (every leg's goal reached and no contact), ``contacts`` (pymunk's
  link-obstacle touches);
- ``time_to_goal``: simulated s, the sum over the legs of the time from a leg's start to its
  arrival; null unless every leg arrived (with or without contacts);
- ``oracle_feasible``, ``oracle_success``, ``oracle_time``: the oracle of the episode's layout
  (the optimistic bound, the replayed witness, its ``time_to_goal``), copied onto every row of
  the layout by :func:`sim.bench.oracle.campaign.attach`; null when strategy ``oracle`` did not
  run (:func:`oracle_fields` is the seam).

Per-strategy summaries (:data:`STRATEGY_KEYS`, the same keys per cell in ``rows``):
``success_rate`` (successes / episodes) and ``success_ci``, its 95 % Wilson interval
(:func:`sim.bench.campaign.stats.wilson_interval`); ``success_vs_oracle`` (successes over the
oracle's on the same layouts, null without the oracle:
:func:`sim.bench.campaign.aggregate.oracle_columns`); ``contacts`` (touches in all); ``episodes``;
``tick_ms_p50``/``p99``/``p999``/``max`` the control tick's wall time (ms; for the
replanning baselines the ticks that planned). Every key starting with ``tick_ms`` or ``wall``
depends on the wall clock; under latency "none" or a fixed charge everything else is a function of
the seeds (under "measured" every result depends on the machine's speed, :mod:`sim.latency`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sim.latency import LATENCY_MODES

EPISODE_KEYS: tuple[str, ...] = (
    "seed",
    "arm",
    "dynamics",
    "mode",
    "count",
    "speed",
    "strategy",
    "success",
    "contacts",
    "time_to_goal",
    "oracle_feasible",
    "oracle_success",
    "oracle_time",
)
"""The keys every episode row has, in this order (schema above)."""
ORACLE_KEYS: tuple[str, ...] = ("oracle_feasible", "oracle_success", "oracle_time")
STRATEGY_KEYS: tuple[str, ...] = (
    "success_rate",
    "success_ci",
    "success_vs_oracle",
    "contacts",
    "episodes",
    "tick_ms_p50",
    "tick_ms_p99",
    "tick_ms_p999",
    "tick_ms_max",
)
"""The keys every per-strategy summary has (and every per-cell row)."""
TICK_LISTS: tuple[str, ...] = ("tick_ms", "tick_ms_all")
"""A run's per-tick wall times: in the episode records, not in the JSON's rows."""


DEFAULT_ARM = "paper"
"""The arm of a row without ``arm`` (written before the campaign had an arm axis)."""


def arm_of(r: Mapping[str, Any]) -> str:
    """A row's ``arm``, :data:`DEFAULT_ARM` when it has none."""
    return str(r.get("arm", DEFAULT_ARM))


DEFAULT_DYNAMICS = "none"
"""The dynamics of a row without ``dynamics`` (written before the campaign had a dynamics axis):
no acceleration or jerk limit (:mod:`sim.bench.campaign.dynamics`)."""


def dynamics_of(r: Mapping[str, Any]) -> str:
    """A row's ``dynamics``, :data:`DEFAULT_DYNAMICS` when it has none."""
    return str(r.get("dynamics", DEFAULT_DYNAMICS))


def cell_key(r: Mapping[str, Any]) -> tuple[str, int, float, str, str]:
    """The grid cell of an episode row or a per-cell row: ``(mode, count, speed, arm,
    dynamics)`` (a row without ``arm`` or ``dynamics``, from before those axes, is the paper's
    arm without rate limits)."""
    return (r["mode"], r["count"], r["speed"], arm_of(r), dynamics_of(r))


def cell_fields(c: tuple[str, int, float, str, str]) -> dict[str, Any]:
    """A :func:`cell_key` as the row fields it came from."""
    return {"mode": c[0], "count": c[1], "speed": c[2], "arm": c[3], "dynamics": c[4]}


def cell_order(c: tuple[str, int, float, str, str]) -> tuple:
    """Sort key of a cell after its mode: count, speed, then the default arm and dynamics
    before the others (so arms and dynamics stand side by side)."""
    return (c[1], c[2], c[3] != DEFAULT_ARM, c[3], c[4] != DEFAULT_DYNAMICS, c[4])


def episode_key(r: Mapping[str, Any]) -> tuple[str, int, float, int, str, str]:
    """What matches the rows of two strategies: ``(mode, count, speed, seed, arm, dynamics)``."""
    return (r["mode"], r["count"], r["speed"], r["seed"], arm_of(r), dynamics_of(r))


def mode_label(r: Mapping[str, Any]) -> str:
    """A row's mode as the report's tables show it: ``mode``, with ``(arm, dynamics)`` after it
    for an arm other than the paper's or dynamics other than none (cells are sorted by
    :func:`cell_order`, so they stand side by side)."""
    extra = [x for x, d in ((arm_of(r), DEFAULT_ARM), (dynamics_of(r), DEFAULT_DYNAMICS)) if x != d]
    return r["mode"] if not extra else f"{r['mode']} ({', '.join(extra)})"


def oracle_fields(record: Mapping[str, Any]) -> dict[str, Any]:
    """The oracle's columns of an episode: the record's when it carries them, else null.

    The seam for the oracle: :func:`sim.bench.oracle.campaign.attach` sets ``oracle_feasible``,
    ``oracle_success`` and ``oracle_time`` on every record from its layout's (by
    :func:`episode_key`) ``oracle`` record.
    """
    return {k: record.get(k) for k in ORACLE_KEYS}


def episode_row(record: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON row of an episode record: :data:`EPISODE_KEYS` first, then its diagnostics
    (without the per-tick lists :data:`TICK_LISTS`)."""
    record = {"arm": arm_of(record), "dynamics": dynamics_of(record), **record}
    row = {k: record[k] for k in EPISODE_KEYS if k not in ORACLE_KEYS}
    row |= oracle_fields(record)
    ordered = {k: row[k] for k in EPISODE_KEYS}
    rest = {k: v for k, v in record.items() if k not in ordered and k not in TICK_LISTS}
    return ordered | rest


def problems(doc: Mapping[str, Any]) -> list[str]:
    """What in a campaign document breaks the schema (empty when it holds): missing keys,
    rates outside [0, 1], intervals that do not contain their rate."""
    out = []
    latency = doc.get("latency")
    if not (latency in LATENCY_MODES or isinstance(latency, (int, float))):
        out.append(f"latency {latency!r} is not 'measured', 'none' or seconds")
    for name, m in doc.get("strategies", {}).items():
        out += [f"strategies.{name} lacks {k}" for k in STRATEGY_KEYS if k not in m]
        rate, ci = m.get("success_rate"), m.get("success_ci")
        if rate is not None and not (ci and 0 <= ci[0] <= rate <= ci[1] <= 1):
            out.append(f"strategies.{name}: success_ci {ci} does not hold rate {rate}")
    for i, row in enumerate(doc.get("episodes", [])):
        out += [f"episodes[{i}] lacks {k}" for k in EPISODE_KEYS if k not in row]
    return out
