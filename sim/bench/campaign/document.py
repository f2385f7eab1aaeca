"""The campaign's report: the JSON document (:func:`build_report`) and its Markdown
(:func:`markdown`), with the tables the command line prints.

The JSON holds ``latency`` (the latency model the episodes ran under, :mod:`sim.latency`:
"measured", "none" or seconds), ``meta`` (the grid and settings), ``strategies`` and ``rows``
(metrics over all cells and per cell, each rate with its 95 % Wilson interval and its
``success_vs_oracle``), ``cells`` (per cell the best strategy or a tie, with the leader's McNemar
p against each other strategy), ``paired`` (``elastic`` against each other strategy on the same
episodes: the 2x2 table and McNemar's exact p, over all cells and per cell), ``targets``,
``failures``, ``oracle`` (the ceiling's section, :mod:`sim.bench.oracle.campaign`), ``episodes``
(one row per episode with its layout's ``oracle_*`` fields, so every number above can be
recomputed), ``wall_targets`` and ``wall_clock`` (run time and provenance: the command line,
the machine and its load, the commit). The keys tools read, and what they mean:
:mod:`sim.bench.campaign.schema`. The oracle is the ceiling, never a rival:
it is left out of the best-in-cell rule, the targets' comparisons and the paired tables, and is
reported in its own section. Under latency "none" or a fixed charge, everything except the
wall-clock keys (``wall*``, ``tick_ms*``) is a deterministic function of the seeds; under
"measured" the machine's speed decides when each command takes effect, so every result depends
on it (the oracle's verdicts do not: they are computed from the seeds alone).
When the fabrics strategy ran, ``fabrics`` holds its section
(:func:`sim.bench.strategies.fabrics_report.section`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from sim.bench.campaign.aggregate import ORACLE, OURS, failure_analysis, split_errors, summarise
from sim.bench.campaign.jobs import LEGS, reproduce
from sim.bench.campaign.schema import cell_fields, cell_key, episode_row, mode_label
from sim.bench.campaign.stats import ALPHA
from sim.bench.campaign.targets import check_targets, wall_targets
from sim.bench.oracle import campaign as oracle
from sim.bench.report import TARGET_MARKS, machine_info, machine_line, verdict
from sim.bench.strategies import fabrics_report
from sim.latency import latency_label


def build_report(
    records: list[dict[str, Any]],
    strategies: Sequence[str],
    meta: dict[str, Any],
    wall_seconds: float,
    command: str | None = None,
) -> dict[str, Any]:
    """The JSON document (see the module docstring for what is deterministic). Error records
    (the worker died on every attempt) are left out of the metrics and listed in ``errors``,
    counted per strategy in ``strategies -> name -> errors``. ``command`` (the command line
    that ran the campaign) is kept in ``wall_clock`` with the machine, not in ``meta``: it is
    not part of the campaign's identity (a resume may spell the same arguments otherwise)."""
    records, errors = split_errors(records)
    oracle.attach(records)
    summary = summarise(records, strategies)
    for s, m in summary["strategies"].items():
        m["errors"] = sum(1 for e in errors if e["strategy"] == s)
    ceiling = oracle.summarise(records, strategies)
    episodes = [episode_row(r) for r in records]
    for e in episodes:
        if "diagnostics" in e:  # without the per-tick lists
            e["diagnostics"] = fabrics_report.compact(e["diagnostics"])
    report = {
        "latency": meta["latency"],
        "meta": meta,
        "strategies": summary["strategies"],
        "rows": summary["rows"],
        "cells": summary["cells"],
        "paired": summary["paired"],
        "targets": check_targets(summary, records) + oracle.targets(ceiling, records),
        "failures": {s: failure_analysis(records, s) for s in strategies},
        "oracle": ceiling,
        "episodes": episodes,
        "errors": errors,
        "wall_targets": wall_targets(summary),
        "wall_clock": {"seconds": wall_seconds, "command": command, **machine_info()},
    }
    fabrics = fabrics_report.section(records)
    if fabrics is not None:
        report[fabrics_report.NAME] = fabrics
    return report


def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def _pc(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f}%"


def _rate(m: dict[str, Any]) -> str:
    """``"65% [57-72]"``: a success rate and its 95 % Wilson interval."""
    if m["success_rate"] is None:
        return "-"
    lo, hi = m["success_ci"]
    return f"{_pc(m['success_rate'])} [{100 * lo:.0f}-{100 * hi:.0f}]"


def _p(p: float) -> str:
    return f"{p:.2g}" if p >= 1e-3 else f"{p:.0e}"


def strategy_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table of the per-strategy metrics over all cells."""
    head = (
        "| strategy | episodes | success [95% CI] | contacts (episodes) | time to goal s | "
        "path rad | min clear (median) | breaks | fallbacks (failed) | holds | tick ms p50 | "
        "tick ms p99 | tick ms p99.9 | tick ms max |"
    )
    lines = [head, "|" + "---|" * 14]
    for name, m in summary["strategies"].items():
        lines.append(
            f"| {name} | {m['episodes']} | {_rate(m)} | {m['contacts']} "
            f"({m['contact_episodes']}) | {_f(m['time_to_goal'])} | {_f(m['path_length'])} | "
            f"{_f(m['min_clearance'])} ({_f(m['median_min_clearance'])}) | {m['strip_breaks']} | "
            f"{m['fallbacks']} ({m['fallback_failures']}) | {m['holds']} | "
            f"{_f(m['tick_ms_p50'], '.3f')} | {_f(m['tick_ms_p99'], '.3f')} | "
            f"{_f(m['tick_ms_p999'], '.3f')} | {_f(m['tick_ms_max'], '.3f')} |"
        )
    return lines


def _verdict(c: dict[str, Any]) -> str:
    if c["best"] is not None:
        return f"**{c['best']}**"
    if len(c["tie"]) <= 1:
        return "-"
    need = c["episodes_needed"]
    return "tie: " + ", ".join(c["tie"]) + ("" if need is None else f" (~{need} to separate)")


def cell_table(summary: dict[str, Any]) -> list[str]:
    """Markdown table: success rate [95% CI] (contact episodes) per cell and strategy, and the
    best strategy (bold) or the tie, by the best-in-cell rule."""
    names = list(summary["strategies"])
    by: dict[tuple, dict[str, dict]] = {}
    for r in summary["rows"]:
        by.setdefault(cell_key(r), {})[r["strategy"]] = r
    head = [f"{s} (ceiling)" if s == ORACLE else s for s in names]
    lines = [
        "| mode | n | speed | " + " | ".join(head) + " | best |",
        "|" + "---|" * (4 + len(names)),
    ]
    for c in summary["cells"]:
        rows = by[cell_key(c)]
        vals = []
        for s in names:
            r = rows.get(s)
            text = "-" if r is None else f"{_rate(r)} ({r['contact_episodes']})"
            vals.append(f"**{text}**" if s == c["best"] else text)
        lines.append(
            f"| {mode_label(c)} | {c['count']} | {c['speed']:g} | " + " | ".join(vals)
            + f" | {_verdict(c)} |"
        )  # fmt: skip
    return lines


def resolution_line(cells: Sequence[dict[str, Any]], episodes: int) -> str:
    """One line: how many cells have a best strategy, and the episodes per cell the ties would
    need at the differences seen (:func:`sim.bench.campaign.stats.best_of`)."""
    contested = [c for c in cells if c["rival"] is not None]
    best = sum(1 for c in contested if c["best"] is not None)
    need = sorted(c["episodes_needed"] for c in contested if c["best"] is None
                  and c["episodes_needed"] is not None)  # fmt: skip
    line = f"A best strategy in {best} of {len(contested)} cells at {episodes} episodes per cell"
    if not need:
        return line + "."
    mid = round(statistics.median(need))
    return (
        f"{line}; {len(need)} of the ties show a difference, which would take a median of "
        f"{mid} episodes per cell ({need[0]}-{need[-1]}) to confirm with 80% power "
        f"({len(contested) - best - len(need)} ties show none)."
    )


def paired_table(summary: dict[str, Any]) -> list[str]:
    """Markdown tables: ``elastic`` against each strategy on the same episodes (McNemar exact),
    over all cells, then the discordant pairs and p per cell."""
    versus = summary["paired"]
    if not versus:
        return [f"(`{OURS}` and at least one other strategy, besides `{ORACLE}`, must run.)"]
    lines = [
        f"| {OURS} vs | pairs | both succeed | only {OURS} | only the other | neither | "
        "McNemar p |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for s, t in versus.items():
        a = t["all"]
        lines.append(
            f"| {s} | {a['pairs']} | {a['both']} | {a['first_only']} | {a['second_only']} | "
            f"{a['neither']} | {_p(a['p'])} |"
        )
    names = list(versus)
    lines += [
        "",
        f"Per cell: episodes only {OURS} solved / only the other solved (p); * marks p < "
        f"{ALPHA:g}.",
        "",
        "| mode | n | speed | " + " | ".join(names) + " |",
        "|" + "---|" * (3 + len(names)),
    ]
    per_cell: dict[tuple, dict[str, dict]] = {}
    for s, t in versus.items():
        for c in t["cells"]:
            per_cell.setdefault(cell_key(c), {})[s] = c
    for key, tables in per_cell.items():
        label = mode_label(cell_fields(key))
        vals = []
        for s in names:
            c = tables.get(s)
            star = "*" if c is not None and c["p"] < ALPHA else ""
            vals.append("-" if c is None else f"{c['first_only']}/{c['second_only']} "
                        f"({_p(c['p'])}){star}")  # fmt: skip
        lines.append(f"| {label} | {key[1]} | {key[2]:g} | " + " | ".join(vals) + " |")
    return lines


def _miss_line(m: dict[str, Any]) -> str:
    if "best_rate" in m:
        return (
            f"    - {mode_label(m)} n={m['count']} v={m['speed']:g}: elastic "
            f"{_pc(m['elastic'])} < {m['best']} {_pc(m['best_rate'])} (p = {_p(m['p'])})"
        )
    fc = m["first_contact"] or {}
    return (
        f"    - {mode_label(m)} n={m['count']} v={m['speed']:g} seed={m['seed']}: "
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


def _arm_lines(meta: dict[str, Any]) -> list[str]:
    """Which arms ran, and which have the oracle's ceiling (none beyond two links): the
    modes of the other arms' cells carry the arm's name."""
    arms = meta.get("arms", ["paper"])
    if arms == ["paper"]:
        return []
    line = f"Arms: {', '.join(arms)} (side by side in every cell table)."
    if meta.get("no_ceiling"):
        line += (
            f" The oracle's ceiling exists for the paper's 2-link arm only: "
            f"{', '.join(meta['no_ceiling'])} have no reference here, so their success is not "
            "measured against a ceiling."
        )
    return [line, ""]


def _dynamics_lines(meta: dict[str, Any]) -> list[str]:
    """Which rate limits ran (:mod:`sim.bench.campaign.dynamics`), and the oracle's ceiling
    for them: the velocity-limited one."""
    dynamics = meta.get("dynamics", ["none"])
    if dynamics == ["none"]:
        return []
    return [
        f"Dynamics: {', '.join(dynamics)} (the arm's acceleration and jerk limits; side by side "
        "in every cell table). The oracle is velocity-limited: under rate limits its successes "
        "are a ceiling the limited arm may not reach, so success_vs_oracle there includes the "
        "gap the limits make.",
        "",
    ]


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
        *_arm_lines(meta),
        *_dynamics_lines(meta),
        f"Latency: {latency_label(report['latency'])} (sim.latency: a step's computation is "
        "charged in simulated time, the arm holding while it lasts"
        + (
            "; measured on this machine, so its speed and load enter every result)."
            if report["latency"] == "measured"
            else ")."
        ),
        "",
        f"Wall time {wall['seconds']:.0f} s, {meta['workers']} worker(s) ({meta['executor']}).",
        "",
        *([f"Command: `{wall['command']}`", ""] if wall.get("command") else []),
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
    if report.get("errors"):
        lines += ["", _errors_line(report["errors"])]
    return lines


def _errors_line(errors: Sequence[dict[str, Any]]) -> str:
    listed = ", ".join(
        f"{e['strategy']} {mode_label(e)} n={e['count']} v={e['speed']:g} seed={e['seed']}"
        for e in errors[:12]
    )
    more = f" and {len(errors) - 12} more in the JSON" if len(errors) > 12 else ""
    return (
        f"Errors: {len(errors)} episode(s) have no result (their worker died on every "
        f"attempt) and are left out of every metric: {listed}{more}"
    )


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
                f"- `{reproduce(r, report['meta']['duration'], report['latency'])}`: {why}, goals "
                f"{r['goals_reached']}/{LEGS}, min clearance {_f(r['min_clearance'])}, holds "
                f"{r['holds']}, breaks {r['strip_breaks']}, fallbacks {r['fallbacks']}"
                + oracle.verdict_note(r)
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
        "## Success rate per cell [95% CI] (episodes with a contact)",
        "",
        f"Best (bold): the leader beats every other strategy of the cell on the same seeds, "
        f"McNemar's exact p < {ALPHA:g}; otherwise a tie between the leader and the strategies "
        "it does not beat, with the episodes per cell that would separate the leader from its "
        "closest rival with 80% power if the differences seen here were real (Connor 1987). "
        f"The `{ORACLE}` column is the ceiling, never a rival: it is left out of the rule.",
        "",
        *cell_table(report),
        "",
        resolution_line(report["cells"], report["meta"]["episodes"]),
    ]
    lines += ["", f"## {OURS} against each strategy on the same episodes", ""]
    lines += paired_table(report)
    lines += ["", "## Targets", "", *target_lines(report["targets"] + report["wall_targets"])]
    if "oracle" in report:
        lines += oracle.markdown(report)
    lines += fabrics_report.markdown(report)
    lines += _failures(report)
    if report.get("plots"):
        lines += ["", "## Plots", ""] + [
            f"![{Path(p).stem}]({Path(p).name})" for p in report["plots"]
        ]
    return "\n".join(lines) + "\n"
