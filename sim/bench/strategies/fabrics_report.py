"""The fabrics strategy in the campaign's report: its pathologies per episode and its costs.

:meth:`FabricsController.diagnostics <sim.bench.strategies.fabrics_peer.FabricsController.
diagnostics>` of an episode's controllers (one per leg), merged by the campaign
(``record["diagnostics"]``), become:

- per episode (:func:`compact`): the counts (``zero_actions``, ``zeroed_large`` above 1e6,
  ``zeroed_small`` below 1e-6, ``nonfinite``, ``clamp_ticks``, ``ticks``), ``max_action`` and
  the tick costs' p50/p99;
- over the campaign (:func:`section`): the same counts summed, how many contact and
  contact-free episodes had actions zeroed for being too large, and the costs: ``compute_action``
  in the worker per tick, the round trip seen by the controller (request, compute, answer), the
  round trip's overhead (round trip minus compute, per tick), overall and per obstacle count,
  and the start (process, imports and build) and the build alone (per obstacle count).

Keys starting with ``wall`` or ``tick_ms`` are wall-clock (the campaign strips them when it
compares runs); everything else is a deterministic function of the seeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

NAME = "fabrics"
COUNTS = ("ticks", "zero_actions", "zeroed_large", "zeroed_small", "nonfinite", "clamp_ticks")
COSTS = ("tick_ms_compute", "tick_ms_round_trip", "tick_ms_overhead")


def _pct(values: Sequence[float], p: float) -> float | None:
    return float(np.percentile(values, p)) if len(values) else None


def _overhead(d: dict[str, Any]) -> list[float]:
    rt, comp = d.get("tick_ms_round_trip", []), d.get("tick_ms_compute", [])
    return (np.asarray(rt) - np.asarray(comp)).tolist() if len(rt) == len(comp) else []


def compact(d: dict[str, Any]) -> dict[str, Any]:
    """One episode's merged diagnostics without the per-tick lists: counts, ``max_action``,
    p50/p99 of the tick costs, the start and build times (s, one per leg)."""
    out = {k: v for k, v in d.items() if not isinstance(v, list) or k.startswith("wall")}
    costs = {"tick_ms_overhead": _overhead(d), **{k: d.get(k, []) for k in COSTS[:2]}}
    for key, values in costs.items():
        out.pop(key, None)
        out[f"{key}_p50"], out[f"{key}_p99"] = _pct(values, 50), _pct(values, 99)
    return out


def _tick_costs(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """p50/p99 of :data:`COSTS` over the ticks of ``records``."""
    lists: dict[str, list[float]] = {k: [] for k in COSTS}
    for r in records:
        d = r["diagnostics"]
        lists["tick_ms_compute"] += d.get("tick_ms_compute", [])
        lists["tick_ms_round_trip"] += d.get("tick_ms_round_trip", [])
        lists["tick_ms_overhead"] += _overhead(d)
    out: dict[str, Any] = {}
    for key, values in lists.items():
        out[f"{key}_p50"], out[f"{key}_p99"] = _pct(values, 50), _pct(values, 99)
    return out


def _costs(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The tick costs overall and per obstacle count, the build and start times."""
    counts = sorted({int(r["count"]) for r in records})
    by_count = {n: [r for r in records if r["count"] == n] for n in counts}
    builds = {n: [b for r in g for b in r["diagnostics"].get("wall_build_seconds", [])]
              for n, g in by_count.items()}  # fmt: skip
    starts = [t for r in records for t in r["diagnostics"].get("wall_start_seconds", [])]
    return {
        **_tick_costs(records),
        "tick_ms_by_obstacles": {str(n): _tick_costs(g) for n, g in by_count.items()},
        "wall_build_seconds": {
            str(n): {"median": _pct(v, 50), "max": max(v)} for n, v in builds.items() if v
        },
        "wall_start_seconds_median": _pct(starts, 50),
    }


def section(records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The campaign's ``fabrics`` section, or None when no fabrics episode ran."""
    mine = [r for r in records if r["strategy"] == NAME and "diagnostics" in r]
    if not mine:
        return None
    totals = {k: int(sum(r["diagnostics"].get(k, 0) for r in mine)) for k in COUNTS}
    contact = [r for r in mine if r["contacts"]]
    free = [r for r in mine if not r["contacts"]]
    return {
        "episodes": len(mine),
        **totals,
        "max_action": max(r["diagnostics"].get("max_action", 0.0) for r in mine),
        "contact_episodes": len(contact),
        "contact_episodes_zeroed_large": sum(
            1 for r in contact if r["diagnostics"]["zeroed_large"]
        ),
        "free_episodes": len(free),
        "free_episodes_zeroed_large": sum(1 for r in free if r["diagnostics"]["zeroed_large"]),
        **_costs(mine),
    }


def _f(v: float | None, fmt: str = ".3f") -> str:
    return "-" if v is None else format(v, fmt)


def _episode_rows(episodes: Sequence[dict[str, Any]]) -> list[str]:
    """Table rows of the fabrics episodes with a contact or an anomalous action."""
    rows = []
    for r in episodes:
        d = r.get("diagnostics")
        if r["strategy"] != NAME or d is None:
            continue
        if not (r["contacts"] or d["zeroed_large"] or d["nonfinite"]):
            continue
        rows.append(
            f"| {r['mode']} | {r['count']} | {r['speed']:g} | {r['seed']} | {r['contacts']} "
            f"| {r['goals_reached']} | {d['zeroed_large']} | {d['zeroed_small']} | "
            f"{d['nonfinite']} | {d['max_action']:.3g} | {d['clamp_ticks']} | {d['ticks']} |"
        )
    return rows


def markdown(report: dict[str, Any]) -> list[str]:
    """The report's fabrics section (empty when no fabrics episode ran)."""
    s = report.get(NAME)
    if not s:
        return []
    lines = [
        "",
        "## fabrics: pathologies and cost",
        "",
        f"Over {s['episodes']} episodes ({s['ticks']} ticks): {s['zero_actions']} actions came "
        f"back exactly zero ({s['zeroed_large']} above 1e6, {s['zeroed_small']} below 1e-6), "
        f"{s['nonfinite']} not finite; largest magnitude {s['max_action']:.3g} rad/s^2; the joint "
        f"speed clamp was active in {s['clamp_ticks']} ticks. Actions zeroed for being too large: "
        f"in {s['contact_episodes_zeroed_large']} of the {s['contact_episodes']} episodes with a "
        f"contact, {s['free_episodes_zeroed_large']} of the {s['free_episodes']} without.",
        "",
        f"Cost per tick: compute_action p50 {_f(s['tick_ms_compute_p50'])} ms, p99 "
        f"{_f(s['tick_ms_compute_p99'])} ms (in the worker); round trip p50 "
        f"{_f(s['tick_ms_round_trip_p50'])} ms, p99 {_f(s['tick_ms_round_trip_p99'])} ms; its "
        f"overhead (round trip minus compute) p50 {_f(s['tick_ms_overhead_p50'])} ms, p99 "
        f"{_f(s['tick_ms_overhead_p99'])} ms. The strategy table's tick times are the whole "
        "step, round trip included: what the world waits for. A worker starts (process, "
        f"imports, build) in {_f(s['wall_start_seconds_median'], '.2f')} s (median), once per "
        "leg, before the leg's first tick.",
    ]
    lines += ["", "| obstacles | compute_action p50 / p99 ms | round trip p50 / p99 ms | "
              "build s (median, max) |", "|---|---|---|---|"]  # fmt: skip
    for n, c in s["tick_ms_by_obstacles"].items():
        b = s["wall_build_seconds"].get(n, {})
        lines.append(
            f"| {n} | {_f(c['tick_ms_compute_p50'])} / {_f(c['tick_ms_compute_p99'])} | "
            f"{_f(c['tick_ms_round_trip_p50'])} / {_f(c['tick_ms_round_trip_p99'])} | "
            f"{_f(b.get('median'), '.2f')}, {_f(b.get('max'), '.2f')} |"
        )
    rows = _episode_rows(report["episodes"])
    if rows:
        lines += [
            "",
            "Episodes with a contact or an anomalous action:",
            "",
            "| mode | n | speed | seed | contacts | goals | zeroed > 1e6 | zeroed < 1e-6 | "
            "non-finite | max action | clamp ticks | ticks |",
            "|" + "---|" * 12,
            *rows,
        ]
    return lines
