"""From the campaign's episode records to its metrics: per strategy, per cell, failures.

Per group of episodes (:func:`aggregate`): success rate, contacts (touches, and episodes with
one), time to goal (mean over completed legs), path length (mean executed joint-space length of
the successful episodes, rad), minimum clearance (smallest over the episodes, and the median of
the episodes' minima), strip breaks, fallbacks, holds, and the control tick's wall time p50,
p99, p99.9 and max.
For the replanning baselines the tick time is that of the ticks that planned (``tick_ms``), all
ticks are in ``tick_ms_all``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.scenarios import MODES

OURS = "elastic"
"""The strategy the campaign is about (the targets and failure listings are its)."""

Cell = tuple[str, int, float]
"""A cell of the grid: ``(mode, n_obstacles, speed)``."""


def _pct(values: Sequence[float], p: float) -> float | None:
    return float(np.percentile(values, p)) if len(values) else None


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _total(records: Sequence[dict[str, Any]], key: str) -> int:
    return int(sum(r[key] for r in records))


def aggregate(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Metrics of a group of episodes (one strategy, one cell or all cells)."""
    n = len(records)
    ok = [r for r in records if r["success"]]
    mins = [r["min_clearance"] for r in records if r["min_clearance"] is not None]
    ticks = [x for r in records for x in r["tick_ms"]]
    ticks_all = [x for r in records for x in r["tick_ms_all"]]
    return {
        "episodes": n,
        "successes": len(ok),
        "success_rate": len(ok) / n if n else None,
        "contacts": _total(records, "contacts"),
        "contact_episodes": sum(1 for r in records if r["contacts"]),
        "goals_reached": _total(records, "goals_reached"),
        "time_to_goal": _mean([t for r in records for t in r["time_to_goal"]]),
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


def split_errors(
    records: Sequence[dict[str, Any]],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """``(finished, errors)``: the episodes with a result, and the error records of those whose
    worker died on every attempt (``"error"`` key; no metrics, counted apart)."""
    return [r for r in records if "error" not in r], [r for r in records if "error" in r]


def cell_of(r: dict[str, Any]) -> Cell:
    """The grid cell of a record or a row."""
    return (r["mode"], r["n_obstacles"], r["speed"])


def summarise(records: Sequence[dict[str, Any]], strategies: Sequence[str]) -> dict[str, Any]:
    """``{"strategies": name -> metrics over all cells, "rows": per (strategy, cell) metrics}``."""
    by_strategy = {s: [r for r in records if r["strategy"] == s] for s in strategies}
    cells = sorted({cell_of(r) for r in records}, key=lambda c: (MODES.index(c[0]), c[1], c[2]))
    rows = []
    for s in strategies:
        for c in cells:
            group = [r for r in by_strategy[s] if cell_of(r) == c]
            if group:
                row = {"strategy": s, "mode": c[0], "n_obstacles": c[1], "speed": c[2]}
                rows.append(row | aggregate(group))
    return {"strategies": {s: aggregate(by_strategy[s]) for s in strategies}, "rows": rows}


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
