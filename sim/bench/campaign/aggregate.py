"""From the campaign's episode records to its metrics: per strategy, per cell, comparisons.

Per group of episodes (:func:`aggregate`): success rate with its 95 % Wilson interval, contacts
(touches, and episodes with one), time to goal (median over the successful episodes of the
episode's ``time_to_goal``, s), path length (mean executed joint-space length of the successful
episodes, rad), minimum clearance (smallest over the episodes, and the median of the episodes'
minima), strip breaks, fallbacks, holds, and the control tick's wall time p50, p99, p99.9 and
max. For the replanning baselines the tick time is that of the ticks that planned (``tick_ms``),
all ticks are in ``tick_ms_all``. :func:`oracle_columns` gives the group's ``success_vs_oracle``
from the records' oracle fields (:func:`sim.bench.campaign.schema.oracle_fields`, set by
:func:`sim.bench.oracle.campaign.attach`; null when the oracle did not run).

Comparisons (:func:`summarise`): per cell the best strategy or a tie
(:func:`sim.bench.campaign.stats.best_of`), and :data:`OURS` against every other strategy on the
same episodes, over all cells and per cell, with McNemar's exact test
(:func:`sim.bench.campaign.stats.paired`). :data:`ORACLE`, the ceiling, is in neither: it is no
rival (the oracle's own section compares every strategy with it).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.bench.campaign.schema import cell_fields, cell_key, cell_order, episode_key, oracle_fields
from sim.bench.campaign.stats import best_of, paired, rate_with_interval
from sim.scenarios import MODES

OURS = "elastic"
"""The strategy the campaign is about (the targets and failure listings are its)."""
ORACLE = "oracle"
"""The ceiling (:mod:`sim.bench.oracle`): never a rival, so left out of :func:`compare`."""

Cell = tuple[str, int, float, str, str]
"""A cell of the grid: ``(mode, count, speed, arm, dynamics)``."""


def _pct(values: Sequence[float], p: float) -> float | None:
    return float(np.percentile(values, p)) if len(values) else None


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _total(records: Sequence[dict[str, Any]], key: str) -> int:
    return int(sum(r[key] for r in records))


def oracle_columns(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``{"success_vs_oracle": ...}`` of a group of episodes: its successes over the oracle's
    (``oracle_success``) on the episodes the oracle judged; null when it judged none or solved
    none."""
    judged = [r for r in records if oracle_fields(r)["oracle_success"] is not None]
    solved = sum(1 for r in judged if r["oracle_success"])
    wins = sum(1 for r in judged if r["success"])
    return {"success_vs_oracle": wins / solved if solved else None}


def aggregate(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Metrics of a group of episodes (one strategy, one cell or all cells)."""
    n = len(records)
    ok = [r for r in records if r["success"]]
    mins = [r["min_clearance"] for r in records if r["min_clearance"] is not None]
    ticks = [x for r in records for x in r["tick_ms"]]
    ticks_all = [x for r in records for x in r["tick_ms_all"]]
    times = [r["time_to_goal"] for r in ok]
    return {
        "episodes": n,
        "successes": len(ok),
        **rate_with_interval(len(ok), n),
        **oracle_columns(records),
        "contacts": _total(records, "contacts"),
        "contact_episodes": sum(1 for r in records if r["contacts"]),
        "goals_reached": _total(records, "goals_reached"),
        "time_to_goal": float(np.median(times)) if times else None,
        "path_length": _mean([r["path_length"] for r in ok]),
        "min_clearance": min(mins) if mins else None,
        "median_min_clearance": float(np.median(mins)) if mins else None,
        "strip_breaks": _total(records, "strip_breaks"),
        "fallbacks": _total(records, "fallbacks"),
        "fallback_failures": _total(records, "fallback_failures"),
        "holds": _total(records, "holds"),
        "tick_ms_p50": _pct(ticks, 50),
        "tick_ms_p99": _pct(ticks, 99),
        "tick_ms_p999": _pct(ticks, 99.9),
        "tick_ms_max": max(ticks) if ticks else None,
        "tick_ms_all_p50": _pct(ticks_all, 50),
        "tick_ms_all_p99": _pct(ticks_all, 99),
    }


def _outcomes(records: Sequence[dict[str, Any]]) -> dict[tuple, bool]:
    return {episode_key(r): bool(r["success"]) for r in records}


def _cell_fields(c: Cell) -> dict[str, Any]:
    return cell_fields(c)


def compare(
    by_strategy: dict[str, list[dict[str, Any]]], cells: Sequence[Cell]
) -> tuple[list[dict], dict[str, dict]]:
    """``(cells, paired)``: per cell the best strategy or a tie, and :data:`OURS` against every
    other strategy on the same episodes (``{"all": table, "cells": [table per cell]}``);
    :data:`ORACLE`, the ceiling, is in neither."""
    by_strategy = {s: rs for s, rs in by_strategy.items() if s != ORACLE}
    best = []
    for c in cells:
        outcomes = {
            s: _outcomes([r for r in rs if cell_key(r) == c]) for s, rs in by_strategy.items()
        }
        best.append(_cell_fields(c) | best_of({s: o for s, o in outcomes.items() if o}))
    ours = by_strategy.get(OURS)
    versus: dict[str, dict] = {}
    for s, rs in by_strategy.items():
        if ours is None or s == OURS:
            continue
        per_cell = []
        for c in cells:
            a = _outcomes([r for r in ours if cell_key(r) == c])
            b = _outcomes([r for r in rs if cell_key(r) == c])
            if a and b:
                per_cell.append(_cell_fields(c) | paired(a, b))
        versus[s] = {"all": paired(_outcomes(ours), _outcomes(rs)), "cells": per_cell}
    return best, versus


def split_errors(
    records: Sequence[dict[str, Any]],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """``(finished, errors)``: the episodes with a result, and the error records of those whose
    worker died on every attempt (``"error"`` key; no metrics, counted apart)."""
    return [r for r in records if "error" not in r], [r for r in records if "error" in r]


def summarise(records: Sequence[dict[str, Any]], strategies: Sequence[str]) -> dict[str, Any]:
    """``{"strategies": name -> metrics over all cells, "rows": per (strategy, cell) metrics,
    "cells": best or tie per cell, "paired": OURS against each other strategy}``."""
    by_strategy = {s: [r for r in records if r["strategy"] == s] for s in strategies}
    cells = sorted(
        {cell_key(r) for r in records},
        key=lambda c: (MODES.index(c[0]), *cell_order(c)),
    )
    rows = []
    for s in strategies:
        for c in cells:
            group = [r for r in by_strategy[s] if cell_key(r) == c]
            if group:
                rows.append({"strategy": s, **_cell_fields(c)} | aggregate(group))
    best, versus = compare(by_strategy, cells)
    return {
        "strategies": {s: aggregate(by_strategy[s]) for s in strategies},
        "rows": rows,
        "cells": best,
        "paired": versus,
    }


def failure_analysis(records: Sequence[dict[str, Any]], strategy: str = OURS) -> dict[str, Any]:
    """What ended ``strategy``'s failed episodes: contacts by controller mode, timeouts, reasons."""
    failed = [r for r in records if r["strategy"] == strategy and not r["success"]]
    contact_modes: Counter = Counter()
    reasons: Counter = Counter()
    for r in failed:
        contact_modes.update(r["contact_modes"])
    for r in records:
        if r["strategy"] == strategy:
            reasons.update(r["reasons"])
    return {
        "failed": len(failed),
        "with_contact": sum(1 for r in failed if r["contacts"]),
        "timeouts": sum(1 for r in failed if not r["contacts"]),
        "contacts_by_mode": dict(contact_modes.most_common()),
        "break_reasons": dict(reasons.most_common()),
    }


def strip_wall(obj: Any) -> Any:
    """``obj`` without its wall-clock keys (``wall*``, ``tick_ms*``), recursively."""
    if isinstance(obj, dict):
        return {
            k: strip_wall(v)
            for k, v in obj.items()
            if not (k.startswith("wall") or k.startswith("tick_ms"))
        }
    if isinstance(obj, list):
        return [strip_wall(v) for v in obj]
    return obj
