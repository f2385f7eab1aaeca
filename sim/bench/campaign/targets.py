"""The campaign's targets, computed from its metrics (reported, not enforced).

1. No strategy is better than ``elastic`` at any cell: better means more successes with McNemar's
   exact p < :data:`~sim.bench.campaign.stats.ALPHA` on the cell's episodes (the best-in-cell
   rule of :mod:`sim.bench.campaign.stats`). The detail counts the cells where ``elastic`` is the
   best, tied (the leader or not significantly behind it) and behind, and how many of the ties
   it trails on raw rate. The ``oracle``, the ceiling, is no rival: it is left out of the
   best-in-cell rule (:func:`sim.bench.campaign.aggregate.compare`).
2. ``elastic`` has zero contacts at speeds <= :data:`CONTACT_FREE_SPEED` with <=
   :data:`CONTACT_FREE_COUNT` obstacles; and no joint-limit violation or self-collision on any
   arm (ticks that ended outside the limits, or with two links touching); and no command asking
   for more than the arm's acceleration or jerk limits (:mod:`sim.rate_limits`; records with the
   counts only).
3. (wall clock, :func:`wall_targets`) ``elastic`` tick p99 <= replan-ompl tick p99 /
   :data:`TICK_RATIO`.
4. (wall clock) the tick budget: ``elastic``'s ``Replanner.step`` p99.9 under
   :data:`BUDGET_P999_MS` and max under :data:`BUDGET_MAX_MS`, fallbacks included.

Each target is ``{"name", "holds" (bool, or None when not measurable), "detail", "misses"}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sim.bench.campaign.aggregate import OURS
from sim.bench.campaign.schema import arm_of, cell_key, dynamics_of
from sim.bench.campaign.stats import ALPHA

CONTACT_FREE_SPEED = 2.0  # target: no contact for elastic at speeds up to this ...
CONTACT_FREE_COUNT = 6  # ... with up to this many obstacles
TICK_RATIO = 10.0  # target: elastic tick p99 <= replan-ompl tick p99 / TICK_RATIO
BUDGET_P999_MS = 2.0  # target: elastic tick p99.9 below this (ms) ...
BUDGET_MAX_MS = 5.0  # ... and its longest tick below this (ms)


def check_targets(summary: dict[str, Any], records: Sequence[dict[str, Any]]) -> list[dict]:
    """Targets 1 and 2 (deterministic: they depend on the seeds only)."""
    rows = summary["rows"]
    if not any(r["strategy"] == OURS for r in rows):
        return [{"name": "elastic best and contact-free", "holds": None, "detail": "not run"}]
    own = [_own_body(records)]
    if any("accel_violations" in r for r in records if r["strategy"] == OURS):
        own.append(_rates(records))
    return [_never_beaten(summary["cells"], rows), _contact_free(records), *own]


def _standing(cell: dict[str, Any]) -> str:
    """Where ``elastic`` stands in a cell of ``summary["cells"]``: best, tie, behind, or absent."""
    if cell["best"] == OURS:
        return "best"
    if OURS in cell["tie"]:
        return "tie"
    return "behind" if OURS in cell["p"] else "absent"


def _never_beaten(cells: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]]) -> dict:
    rate = {(r["strategy"], cell_key(r)): r["success_rate"] for r in rows}
    standing = {cell_key(c): _standing(c) for c in cells}
    compared = [c for c in cells if _standing(c) != "absent" and c["p"]]
    misses = [
        {
            "mode": c["mode"],
            "arm": arm_of(c),
            "dynamics": dynamics_of(c),
            "count": c["count"],
            "speed": c["speed"],
            "elastic": rate[(OURS, cell_key(c))],
            "best": c["leader"],
            "best_rate": rate[(c["leader"], cell_key(c))],
            "p": c["p"][OURS],
        }
        for c in compared
        if standing[cell_key(c)] == "behind"
    ]
    ties = [c for c in compared if standing[cell_key(c)] == "tie"]
    trailing = sum(1 for c in ties if c["leader"] != OURS and rate[(OURS, cell_key(c))]
                   < rate[(c["leader"], cell_key(c))])  # fmt: skip
    best = sum(1 for c in compared if standing[cell_key(c)] == "best")
    return {
        "name": f"no strategy beats elastic in any cell (McNemar exact p < {ALPHA:g})",
        "holds": (not misses) if compared else None,
        "detail": f"of {len(compared)} cells: elastic best in {best}, tied in {len(ties)} "
        f"({trailing} of them trailing the leader's rate, not significantly), behind in "
        f"{len(misses)}"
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
        and r["count"] <= CONTACT_FREE_COUNT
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


def _own_body(records: Sequence[dict[str, Any]]) -> dict:
    ours = [r for r in records if r["strategy"] == OURS and "limit_violations" in r]
    bad = [r for r in ours if r["limit_violations"] or r.get("self_collisions")]
    limits = sum(r["limit_violations"] for r in ours)
    own = sum(r.get("self_collisions", 0) for r in ours)
    return {
        "name": "elastic: no joint-limit violation and no self-collision",
        "holds": (not bad) if ours else None,
        "detail": f"{limits} limit-violating and {own} self-colliding ticks in {len(bad)} of "
        f"{len(ours)} episodes",
        "misses": [episode_ref(r) for r in bad],
    }


def _rates(records: Sequence[dict[str, Any]]) -> dict:
    ours = [r for r in records if r["strategy"] == OURS and "accel_violations" in r]
    bad = [r for r in ours if r["accel_violations"] or r["jerk_violations"]]
    acc = sum(r["accel_violations"] for r in ours)
    jerk = sum(r["jerk_violations"] for r in ours)
    return {
        "name": "elastic: no acceleration or jerk violation",
        "holds": not bad,
        "detail": f"{acc} accel- and {jerk} jerk-violating commands in {len(bad)} of "
        f"{len(ours)} episodes",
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
        "arm": arm_of(r),
        "dynamics": dynamics_of(r),
        "count": r["count"],
        "speed": r["speed"],
        "seed": r["seed"],
        "contacts": r["contacts"],
        "goals_reached": r["goals_reached"],
        "first_contact": r["first_contact"],
    }
