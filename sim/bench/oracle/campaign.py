"""The oracle in the campaign: its fields on every episode record, and the oracle section of the
report.

The ``oracle`` strategy runs once per layout (one job per episode config, like every strategy).
:func:`attach` copies its verdict onto every record of the same layout
(:func:`sim.bench.campaign.schema.episode_key`: ``mode, count, speed, seed``), the schema's
:data:`~sim.bench.campaign.schema.ORACLE_KEYS`:

- ``oracle_feasible``: the optimistic bound arrived (False: no controller within the speed limit
  can succeed);
- ``oracle_success``: the witness's replay reached both goals without a contact;
- ``oracle_time``: the replay's ``time_to_goal`` (s, both legs summed) when it succeeded, else
  None.

:func:`summarise` then gives, per strategy overall and per cell (:data:`Cell`):

- ``success_vs_oracle``: the strategy's successes over the oracle's, on the same layouts
  (:func:`sim.bench.campaign.aggregate.oracle_columns`, which also fills it into the campaign's
  per-strategy and per-cell metrics);
- avoidable contacts: contacts (touches, and episodes with one) in episodes the oracle solved;
- ``infeasible_share``: the share of the strategy's failures that the bound calls infeasible;
- the time to goal over the oracle's, in the episodes both solve: median and p90 of the ratio;
- ``beyond_witness``: successes in episodes the oracle's witness did not solve (the witness is
  padded: these say how conservative it is).

The consistency check: no strategy succeeds in an episode the bound calls infeasible. A
violation means the bound is wrong (or the strategy broke what the bound assumes of every
controller: joints within the speed limit, ``|q_cmd - q_now|_inf <= v dt`` each tick, whose
largest value each record has as ``joint_speed_max``; and the goal test ``|q - goal|_inf <
GOAL_TOLERANCE``); the report says so first.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from sim.bench.campaign.aggregate import ORACLE, OURS, Cell, oracle_columns
from sim.bench.campaign.jobs import reproduce
from sim.bench.campaign.schema import (
    DEFAULT_DYNAMICS,
    ORACLE_KEYS,
    arm_of,
    cell_fields,
    cell_key,
    cell_order,
    dynamics_of,
    episode_key,
    mode_label,
)
from sim.latency import PROGRAM_LATENCY

SHARE_OF_ORACLE = 0.95  # target: elastic's success >= this fraction of the oracle's, overall
AVOIDABLE_FREE_SPEED = 2.0  # target: no avoidable contact at speeds up to this (units/s)
TIME_RATIO_P50, TIME_RATIO_P90 = 1.1, 1.5  # target: elastic's time to goal / the oracle's


def attach(records: Sequence[dict[str, Any]]) -> None:
    """Set the schema's :data:`~sim.bench.campaign.schema.ORACLE_KEYS` on every record from its
    layout's ``oracle`` record (None without one). The oracle is velocity-limited: it runs
    without rate limits, and a record under acceleration or jerk limits gets the oracle of its
    layout without them (its bound still holds, limits only restrict; its success is then a
    ceiling the limited arm may not reach: the report states the gap)."""
    oracle = {episode_key(r): r for r in records if r["strategy"] == ORACLE}
    for r in records:
        o = oracle.get(episode_key({**r, "dynamics": DEFAULT_DYNAMICS}))
        if o is None:
            r.update(dict.fromkeys(ORACLE_KEYS))
            continue
        r["oracle_feasible"] = bool(o["oracle_feasible"])
        r["oracle_success"] = bool(o["success"])
        r["oracle_time"] = o["time_to_goal"] if o["success"] else None


def _ratio(a: float, b: float | None) -> float | None:
    return a / b if b else None


def _pct(values: Sequence[float], p: float) -> float | None:
    return float(np.percentile(values, p)) if len(values) else None


def metrics(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The oracle metrics of one strategy's records (one cell, or all cells)."""
    judged = [r for r in records if r.get("oracle_success") is not None]
    solved = [r for r in judged if r["oracle_success"]]
    failed = [r for r in judged if not r["success"]]
    both = [r for r in solved if r["success"]]
    ratios = [r["time_to_goal"] / r["oracle_time"] for r in both if r["oracle_time"]]
    infeasible = [r for r in failed if r["oracle_feasible"] is False]
    return {
        "episodes": len(judged),
        "successes": sum(1 for r in judged if r["success"]),
        "oracle_successes": len(solved),
        **oracle_columns(judged),
        "avoidable_contacts": sum(r["contacts"] for r in solved),
        "avoidable_contact_episodes": sum(1 for r in solved if r["contacts"]),
        "failures": len(failed),
        "infeasible_failures": len(infeasible),
        "infeasible_share": _ratio(len(infeasible), len(failed)),
        "time_ratio_n": len(ratios),
        "time_ratio_p50": _pct(ratios, 50),
        "time_ratio_p90": _pct(ratios, 90),
        "time_ratio_max": max(ratios) if ratios else None,
        "beyond_witness": sum(1 for r in judged if r["success"] and not r["oracle_success"]),
    }


def violations(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records of successes in episodes the bound calls infeasible (each one means the bound is
    wrong)."""
    return [r for r in records if r["success"] and r.get("oracle_feasible") is False]


def _oracle_totals(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """How the oracle itself did: feasible, witnessed, replayed, its cost (wall clock)."""
    own = [r for r in records if r["strategy"] == ORACLE]
    secs = [r["wall_oracle_seconds"] for r in own if r.get("wall_oracle_seconds") is not None]
    return {
        "layouts": len(own),
        "feasible": sum(1 for r in own if r["oracle_feasible"]),
        "witnessed": sum(1 for r in own if r.get("oracle_witness")),
        "solved": sum(1 for r in own if r["success"]),
        "replay_failures": sum(1 for r in own if r.get("oracle_witness") and not r["success"]),
        "wall_seconds_total": float(sum(secs)),
        "wall_seconds_p50": _pct(secs, 50),
        "wall_seconds_p90": _pct(secs, 90),
        "wall_seconds_max": max(secs) if secs else None,
    }


def summarise(records: Sequence[dict[str, Any]], strategies: Sequence[str]) -> dict[str, Any]:
    """``{"oracle", "strategies", "rows", "violations"}``: the oracle's own totals, per strategy
    :func:`metrics` over all cells and per cell, and the consistency check's violations (records
    after :func:`attach`)."""
    cells = sorted({cell_key(r) for r in records}, key=lambda c: (c[0], *cell_order(c)))
    by = {s: [r for r in records if r["strategy"] == s] for s in strategies}
    rows = [
        {"strategy": s} | cell_fields(c) | metrics([r for r in by[s] if cell_key(r) == c])
        for s in strategies
        for c in cells
        if any(cell_key(r) == c for r in by[s])
    ]
    bad = violations(records)  # with each one's fastest joint motion: the limit was assumed
    return {
        "ran": any(r["strategy"] == ORACLE for r in records),
        "oracle": _oracle_totals(records),
        "strategies": {s: metrics(by[s]) for s in strategies},
        "rows": rows,
        "violations": [_ref(r) | {"joint_speed_max": r.get("joint_speed_max")} for r in bad],
        "consistent": not bad,
    }


def _ref(r: dict[str, Any]) -> dict[str, Any]:
    keys = ("strategy", "mode", "count", "speed", "seed", "contacts", "goals_reached")
    return {k: r[k] for k in keys} | {"arm": arm_of(r), "dynamics": dynamics_of(r)}


def missed(records: Sequence[dict[str, Any]], strategy: str = OURS) -> list[dict[str, Any]]:
    """``strategy``'s records of episodes the oracle solved and it did not."""
    return [
        r for r in records if r["strategy"] == strategy and r["oracle_success"] and not r["success"]
    ]


def targets(oracle: dict[str, Any], records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The issue's goals for the replanner against the ceiling (reported, not enforced)."""
    m = oracle["strategies"].get(OURS)
    if not oracle["ran"] or m is None:
        return [{"name": "elastic against the oracle", "holds": None, "detail": "not run"}]
    share = m["success_vs_oracle"]
    slow = [r for r in missed(records) if r["contacts"] and r["speed"] <= AVOIDABLE_FREE_SPEED]
    p50, p90 = m["time_ratio_p50"], m["time_ratio_p90"]
    return [
        {
            "name": f"elastic succeeds >= {SHARE_OF_ORACLE:g} as often as the oracle",
            "holds": None if share is None else share >= SHARE_OF_ORACLE,
            "detail": f"{m['successes']} vs {m['oracle_successes']} episodes"
            + ("" if share is None else f" ({share:.2f})"),
        },
        {
            "name": f"elastic: no avoidable contact at speed <= {AVOIDABLE_FREE_SPEED:g}",
            "holds": not slow,
            "detail": f"{len(slow)} episodes the oracle solved end in a contact "
            f"({sum(r['contacts'] for r in slow)} touches)",
            "misses": [_ref(r) | {"first_contact": r.get("first_contact")} for r in slow],
        },
        {
            "name": f"elastic's time to goal <= {TIME_RATIO_P50:g}x the oracle's at the median, "
            f"<= {TIME_RATIO_P90:g}x at p90",
            "holds": None if p50 is None else (p50 <= TIME_RATIO_P50 and p90 <= TIME_RATIO_P90),
            "detail": "no episode both solve"
            if p50 is None
            else f"median {p50:.2f}x, p90 {p90:.2f}x over {m['time_ratio_n']} episodes",
        },
    ]


def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def strategy_lines(oracle: dict[str, Any]) -> list[str]:
    """Markdown table: every strategy against the oracle, all cells."""
    lines = [
        "| strategy | success / oracle | avoidable contacts (episodes) | failures infeasible | "
        "time / oracle p50 | p90 | max (n) | solved beyond the witness |",
        "|" + "---|" * 8,
    ]
    for name, m in oracle["strategies"].items():
        lines.append(
            f"| {name} | {m['successes']}/{m['oracle_successes']} "
            f"({_f(m['success_vs_oracle'])}) | {m['avoidable_contacts']} "
            f"({m['avoidable_contact_episodes']}) | {m['infeasible_failures']}/{m['failures']} "
            f"({_f(m['infeasible_share'])}) | {_f(m['time_ratio_p50'])} | "
            f"{_f(m['time_ratio_p90'])} | {_f(m['time_ratio_max'])} ({m['time_ratio_n']}) | "
            f"{m['beyond_witness']} |"
        )
    return lines


def cell_lines(oracle: dict[str, Any]) -> list[str]:
    """Markdown table per cell: the oracle's verdicts, each strategy's success / oracle and
    avoidable-contact episodes."""
    names = [s for s in oracle["strategies"] if s != ORACLE]
    cells: dict[Cell, dict[str, dict[str, Any]]] = {}
    for r in oracle["rows"]:
        cells.setdefault(cell_key(r), {})[r["strategy"]] = r
    lines = [
        "| mode | n | speed | oracle solved / feasible / episodes | " + " | ".join(names) + " |",
        "|" + "---|" * (4 + len(names)),
    ]
    for c, by in cells.items():
        o = by.get(ORACLE) or next(iter(by.values()))
        feasible = o["episodes"] - o["infeasible_failures"] if ORACLE in by else None
        head = f"{o['oracle_successes']} / {_f(feasible, 'd')} / {o['episodes']}"
        vals = [
            "-"
            if (m := by.get(s)) is None
            else f"{_f(m['success_vs_oracle'])} ({m['avoidable_contact_episodes']})"
            for s in names
        ]
        label = mode_label(cell_fields(c))
        lines.append(f"| {label} | {c[1]} | {c[2]:g} | {head} | " + " | ".join(vals) + " |")
    return lines


def markdown(report: dict[str, Any], limit: int = 40) -> list[str]:
    """The oracle section of ``bench-campaign.md``."""
    oracle = report["oracle"]
    lines = ["", "## The ceiling: the oracle", ""]
    if not oracle["ran"]:
        return [*lines, "The oracle did not run (`--strategies` without `oracle`)."]
    if not oracle["consistent"]:
        lines += [
            f"**BOUND VIOLATED: {len(oracle['violations'])} successes in episodes the bound "
            "calls infeasible: the bound is wrong, or the strategy broke the joint speed limit "
            "or the goal test the bound assumes.** "
            + "; ".join(
                f"{v['strategy']} {mode_label(v)} n={v['count']} v={v['speed']:g} "
                f"seed={v['seed']} (fastest joint {_f(v['joint_speed_max'])} rad/s)"
                for v in oracle["violations"][:10]
            ),
            "",
        ]
    t = oracle["oracle"]
    lines += [
        f"Per layout the oracle records the obstacles' motion without the arm, sweeps the "
        f"joint lattice tick by tick (one cell per tick at the speed limit) and replays the "
        f"earliest padded witness in the real world. Of {t['layouts']} layouts the bound calls "
        f"{t['feasible']} feasible; {t['witnessed']} have a witness, {t['solved']} replayed "
        f"without contact ({t['replay_failures']} replays failed). Consistency (no success where "
        f"the bound says infeasible): {'holds' if oracle['consistent'] else 'VIOLATED'}. Cost: "
        f"{t['wall_seconds_total']:.0f} s in all, median {_f(t['wall_seconds_p50'])} s, p90 "
        f"{_f(t['wall_seconds_p90'])} s, max {_f(t['wall_seconds_max'])} s per layout.",
        "",
        "Time ratios: a strategy's time to goal (both legs) over the oracle's, in the episodes "
        "both solve.",
        "",
        *strategy_lines(oracle),
        "",
        "### Per cell: success / oracle (avoidable-contact episodes)",
        "",
        *cell_lines(oracle),
    ]
    return lines + missed_lines(report, limit=limit)


def verdict_note(r: dict[str, Any]) -> str:
    """``"; oracle: ..."``: what the oracle said of a record's layout (empty without it)."""
    if r.get("oracle_feasible") is None:
        return ""
    if r["oracle_success"]:
        return f"; oracle: solved ({r['oracle_time']:.2f} s)"
    return "; oracle: infeasible" if not r["oracle_feasible"] else "; oracle: feasible, unsolved"


def missed_lines(report: dict[str, Any], strategy: str = OURS, limit: int = 40) -> list[str]:
    """The episodes the oracle solved and ``strategy`` did not, each with the ``sim.dynamic``
    command that replays it."""
    bad = missed(report["episodes"], strategy)
    if not bad:
        return []
    latency = report.get("latency", PROGRAM_LATENCY)
    lines = ["", f"### Solved by the oracle, not by `{strategy}` (replay with sim.dynamic)", ""]
    for r in bad[:limit]:
        why = f"{r['contacts']} contacts" if r["contacts"] else "timeout"
        lines.append(
            f"- `{reproduce(r, report['meta']['duration'], latency)}`: {why}, goals "
            f"{r['goals_reached']}, "
            f"oracle time {r['oracle_time']:.2f} s"
        )
    if len(bad) > limit:
        lines.append(f"- ... {len(bad) - limit} more in the JSON")
    return lines
