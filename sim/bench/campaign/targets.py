"""The campaign's targets, computed from its metrics (reported, not enforced).

1. ``elastic`` has the highest success rate of all strategies at every cell where any strategy
   succeeds (ties allowed).
2. ``elastic`` has zero contacts at speeds <= :data:`CONTACT_FREE_SPEED` with <=
   :data:`CONTACT_FREE_COUNT` obstacles.
3. (wall clock, :func:`wall_targets`) ``elastic`` tick p99 <= replan-ompl tick p99 /
   :data:`TICK_RATIO`.
4. (wall clock) the tick budget: ``elastic``'s ``Replanner.step`` p99.9 under
   :data:`BUDGET_P999_MS` and max under :data:`BUDGET_MAX_MS`, fallbacks included.

Each target is ``{"name", "holds" (bool, or None when not measurable), "detail", "misses"}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sim.bench.campaign.aggregate import OURS, Cell, cell_of

CONTACT_FREE_SPEED = 2.0  # target: no contact for elastic at speeds up to this ...
CONTACT_FREE_COUNT = 6  # ... with up to this many obstacles
TICK_RATIO = 10.0  # target: elastic tick p99 <= replan-ompl tick p99 / TICK_RATIO
BUDGET_P999_MS = 2.0  # target: elastic tick p99.9 below this (ms) ...
BUDGET_MAX_MS = 5.0  # ... and its longest tick below this (ms)


def check_targets(summary: dict[str, Any], records: Sequence[dict[str, Any]]) -> list[dict]:
    """Targets 1 and 2 (deterministic: they depend on the seeds only)."""
    rows = summary["rows"]
    ours = {cell_of(r): r for r in rows if r["strategy"] == OURS}
    if not ours:
        return [{"name": "elastic best and contact-free", "holds": None, "detail": "not run"}]
    return [_best_everywhere(ours, rows), _contact_free(records)]


def _deficit(c: Cell, row: dict[str, Any], rows: Sequence[dict[str, Any]]) -> dict | None:
    """How far ``elastic`` (``row``) trails the best other strategy in cell ``c``, or None."""
    others = [r for r in rows if r["strategy"] != OURS and cell_of(r) == c]
    best = max(others, key=lambda r: r["success_rate"], default=None)
    if best is None or best["success_rate"] <= row["success_rate"]:
        return None
    return {
        "mode": c[0],
        "n_obstacles": c[1],
        "speed": c[2],
        "elastic": row["success_rate"],
        "best": best["strategy"],
        "best_rate": best["success_rate"],
        "deficit": best["success_rate"] - row["success_rate"],
    }


def _best_everywhere(ours: dict[Cell, dict], rows: Sequence[dict[str, Any]]) -> dict:
    misses = [m for c, row in ours.items() if (m := _deficit(c, row, rows)) is not None]
    compared = sum(1 for c in ours if any(r["strategy"] != OURS and cell_of(r) == c for r in rows))
    return {
        "name": "elastic has the highest success rate at every difficulty",
        "holds": (not misses) if compared else None,
        "detail": f"{len(ours) - len(misses)} of {len(ours)} cells"
        if compared
        else "no other strategy ran",
        "misses": misses,
    }


def _contact_free(records: Sequence[dict[str, Any]]) -> dict:
    covered = [
        r
        for r in records
        if r["strategy"] == OURS
        and r["speed"] <= CONTACT_FREE_SPEED
        and r["n_obstacles"] <= CONTACT_FREE_COUNT
    ]
    bad = [r for r in covered if r["contacts"]]
    return {
        "name": f"elastic: zero contacts at speed <= {CONTACT_FREE_SPEED:g} with <= "
        f"{CONTACT_FREE_COUNT} obstacles",
        "holds": (not bad) if covered else None,
        "detail": f"{len(bad)} of {len(covered)} episodes with contacts "
        f"({sum(r['contacts'] for r in bad)} touches)",
        "misses": [episode_ref(r) for r in bad],
    }


def wall_targets(summary: dict[str, Any]) -> list[dict]:
    """Targets 3 and 4 (they depend on the wall clock)."""
    s = summary["strategies"]
    ours, ompl = s.get(OURS), s.get("replan-ompl")
    name = f"elastic tick p99 <= replan-ompl tick p99 / {TICK_RATIO:g}"
    if not ours or not ompl or ours["tick_ms_p99"] is None or ompl["tick_ms_p99"] is None:
        ratio_target = {"name": name, "holds": None, "detail": "replan-ompl or elastic not run"}
    else:
        ratio = ompl["tick_ms_p99"] / ours["tick_ms_p99"]
        ratio_target = {
            "name": name,
            "holds": ratio >= TICK_RATIO,
            "detail": f"elastic p99 {ours['tick_ms_p99']:.2f} ms, replan-ompl p99 "
            f"{ompl['tick_ms_p99']:.2f} ms: ratio {ratio:.1f}",
            "ratio": ratio,
        }
    return [ratio_target, _budget(ours)]


def _budget(ours: dict[str, Any] | None) -> dict:
    """Target 4: the tick budget of ``elastic`` (every tick, fallbacks included)."""
    name = (
        f"elastic tick (Replanner.step) p99.9 < {BUDGET_P999_MS:g} ms and max < "
        f"{BUDGET_MAX_MS:g} ms"
    )
    if not ours or ours["tick_ms_p999"] is None:
        return {"name": name, "holds": None, "detail": "elastic not run"}
    p999, top = ours["tick_ms_p999"], ours["tick_ms_max"]
    return {
        "name": name,
        "holds": p999 < BUDGET_P999_MS and top < BUDGET_MAX_MS,
        "detail": f"p99.9 {p999:.2f} ms, max {top:.2f} ms",
    }


def episode_ref(r: dict[str, Any]) -> dict[str, Any]:
    """The keys of an episode record that identify it and say how it went."""
    return {
        "mode": r["mode"],
        "n_obstacles": r["n_obstacles"],
        "speed": r["speed"],
        "seed": r["seed"],
        "contacts": r["contacts"],
        "goals_reached": r["goals_reached"],
        "first_contact": r["first_contact"],
    }
