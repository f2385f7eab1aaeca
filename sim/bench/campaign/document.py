"""The campaign's report: the JSON document (:func:`build_report`) and its Markdown
(:func:`markdown`), with the tables the command line prints.

The JSON holds ``meta`` (the grid and settings), ``strategies`` and ``rows`` (metrics over all
cells and per cell), ``targets``, ``failures``, ``episodes`` (one record per episode, without
tick times), ``wall_targets``, ``wall_clock`` (run time and provenance) and, when the fabrics
strategy ran, ``fabrics`` (:func:`sim.bench.strategies.fabrics_report.section`). Everything except
the wall-clock keys (``wall*``, ``tick_ms*``) is a deterministic function of the seeds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from sim.bench.campaign.aggregate import OURS, cell_of, failure_analysis, summarise
from sim.bench.campaign.jobs import LEGS
from sim.bench.campaign.targets import check_targets, wall_targets
from sim.bench.report import TARGET_MARKS, machine_info, machine_line, verdict
from sim.bench.strategies import fabrics_report


def build_report(
    records: list[dict[str, Any]],
    strategies: Sequence[str],
    meta: dict[str, Any],
    wall_seconds: float,
) -> dict[str, Any]:
    """The JSON document (see the module docstring for what is deterministic)."""
    summary = summarise(records, strategies)
    episodes = [
        {k: v for k, v in r.items() if k not in ("tick_ms", "tick_ms_all")} for r in records
    ]
    for e in episodes:
        if "diagnostics" in e:  # without the per-tick lists
            e["diagnostics"] = fabrics_report.compact(e["diagnostics"])
    report = {
        "meta": meta,
        "strategies": summary["strategies"],
        "rows": summary["rows"],
        "targets": check_targets(summary, records),
        "failures": {s: failure_analysis(records, s) for s in strategies},
        "episodes": episodes,
        "wall_targets": wall_targets(summary),
        "wall_clock": {"seconds": wall_seconds, **machine_info()},
    }
    fabrics = fabrics_report.section(records)
    if fabrics is not None:
        report[fabrics_report.NAME] = fabrics
    return report


def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def _pc(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f}%"


def strategy_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table of the per-strategy metrics over all cells."""
    head = (
        "| strategy | episodes | success | contacts (episodes) | time to goal s | path rad | "
        "min clear (median) | breaks | fallbacks (failed) | holds | tick ms p50 | tick ms p99 |"
    )
    lines = [head, "|" + "---|" * 12]
    for name, m in summary["strategies"].items():
        lines.append(
            f"| {name} | {m['episodes']} | {_pc(m['success_rate'])} | {m['contacts']} "
            f"({m['contact_episodes']}) | {_f(m['time_to_goal'])} | {_f(m['path_length'])} | "
            f"{_f(m['min_clearance'])} ({_f(m['median_min_clearance'])}) | {m['strip_breaks']} | "
            f"{m['fallbacks']} ({m['fallback_failures']}) | {m['holds']} | "
            f"{_f(m['tick_ms_p50'], '.3f')} | {_f(m['tick_ms_p99'], '.3f')} |"
        )
    return lines


def cell_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table: success rate (contact episodes) per cell and strategy, best in bold."""
    names = list(summary["strategies"])
    cells: dict[tuple, dict[str, dict]] = {}
    for r in summary["rows"]:
        cells.setdefault(cell_of(r), {})[r["strategy"]] = r
    lines = [
        "| mode | n | speed | " + " | ".join(names) + " |",
        "|" + "---|" * (3 + len(names)),
    ]
    for c, by in cells.items():
        best = max((r["success_rate"] for r in by.values()), default=0.0)
        vals = []
        for s in names:
            r = by.get(s)
            if r is None:
                vals.append("-")
                continue
            text = f"{_pc(r['success_rate'])} ({r['contact_episodes']})"
            vals.append(f"**{text}**" if best > 0 and r["success_rate"] == best else text)
        lines.append(f"| {c[0]} | {c[1]} | {c[2]:g} | " + " | ".join(vals) + " |")
    return lines


def _miss_line(m: dict[str, Any]) -> str:
    if "deficit" in m:
        return (
            f"    - {m['mode']} n={m['n_obstacles']} v={m['speed']:g}: elastic "
            f"{_pc(m['elastic'])} < {m['best']} {_pc(m['best_rate'])}"
        )
    fc = m["first_contact"] or {}
    return (
        f"    - {m['mode']} n={m['n_obstacles']} v={m['speed']:g} seed={m['seed']}: "
        f"{m['contacts']} contacts, first at t={fc.get('time', math.nan):.2f} s "
        f"(link {fc.get('link')}, obstacle {fc.get('obstacle')}, controller "
        f"{fc.get('controller_mode')}), goals {m['goals_reached']}/{LEGS}"
    )


def target_lines(targets: Iterable[dict]) -> list[str]:
    """One line per target, with (up to 12 of) its misses."""
    lines = []
    for t in targets:
        lines.append("- " + verdict(t["holds"], t["name"], t["detail"], TARGET_MARKS))
        misses = t.get("misses", [])
        lines += [_miss_line(m) for m in misses[:12]]
        if len(misses) > 12:
            lines.append(f"    - ... {len(misses) - 12} more in the JSON")
    return lines


def reproduce(r: dict[str, Any], duration: float) -> str:
    """The ``sim.dynamic`` command line that replays the ``elastic`` episode of record ``r``."""
    return (
        f"python -m sim.dynamic --obstacles {r['mode']} --n {r['n_obstacles']} "
        f"--speed {r['speed']:g} --seed {r['seed']} --legs {LEGS} --duration {duration:g}"
    )


def _header(report: dict[str, Any]) -> list[str]:
    meta, wall = report["meta"], report["wall_clock"]
    lines = [
        "# Campaign benchmark (`python -m sim.bench`)",
        "",
        f"Grid: modes {', '.join(meta['modes'])}; obstacles {meta['counts']}; speeds "
        f"{meta['speeds']} units/s; {meta['episodes']} episodes per cell (seeds {meta['seed']}.."
        f"{meta['seed'] + meta['episodes'] - 1}). Episode: {LEGS} legs PARK -> GOAL -> PARK within "
        f"{meta['duration']:g} s at {meta['rate']:g} Hz; success = both goals reached and no "
        "contact (pymunk). Replanning baselines plan every "
        + ", ".join(f"{k} {v * 1e3:g} ms" for k, v in meta["control_intervals"].items())
        + " (their tick times are the planning ticks).",
        "",
        f"Wall time {wall['seconds']:.0f} s, {meta['workers']} worker(s) ({meta['executor']}).",
        "",
        machine_line(wall),
    ]
    if meta["infeasible"]:
        lines += [
            "",
            "Not run (no layout could be generated): "
            + ", ".join(meta["infeasible"])
            + f" ({next(iter(meta['infeasible'].values()))})",
        ]
    if meta["skipped"]:
        lines += ["", "Skipped: " + "; ".join(f"{k} ({v})" for k, v in meta["skipped"].items())]
    return lines


def _failures(report: dict[str, Any]) -> list[str]:
    lines = ["", "## What ended the failed episodes", ""]
    for s, f in report["failures"].items():
        lines.append(
            f"- {s}: {f['failed']} failed ({f['with_contact']} with contact, {f['timeouts']} "
            f"timed out); contacts by controller mode {f['contacts_by_mode']}; breaks "
            f"{f['break_reasons']}"
        )
    bad = [r for r in report["episodes"] if r["strategy"] == OURS and not r["success"]]
    if bad:
        lines += ["", f"## Failed `{OURS}` episodes (replay with sim.dynamic)", ""]
        for r in bad[:40]:
            why = f"{r['contacts']} contacts" if r["contacts"] else "timeout"
            lines.append(
                f"- `{reproduce(r, report['meta']['duration'])}`: {why}, goals "
                f"{r['goals_reached']}/{LEGS}, min clearance {_f(r['min_clearance'])}, holds "
                f"{r['holds']}, breaks {r['strip_breaks']}, fallbacks {r['fallbacks']}"
            )
        if len(bad) > 40:
            lines.append(f"- ... {len(bad) - 40} more in the JSON")
    return lines


def markdown(report: dict[str, Any]) -> str:
    """``bench-campaign.md``."""
    lines = _header(report)
    lines += ["", "## Per strategy (all cells)", "", *strategy_table(report)]
    lines += [
        "",
        "## Success rate per cell (episodes with a contact); best in bold",
        "",
        *cell_table(report),
    ]
    lines += ["", "## Targets", "", *target_lines(report["targets"] + report["wall_targets"])]
    lines += fabrics_report.markdown(report)
    lines += _failures(report)
    if report.get("plots"):
        lines += ["", "## Plots", ""] + [
            f"![{Path(p).stem}]({Path(p).name})" for p in report["plots"]
        ]
    return "\n".join(lines) + "\n"
