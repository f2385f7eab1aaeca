"""The tick benchmark's report: per-cell table, pooled planners, slopes, targets, profile, notes,
as plain text or Markdown."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.bench.report import TARGET_MARKS, format_markdown, format_plain, machine_line, verdict
from sim.bench.tick.analysis import TAIL_POINTS, pooled_planners
from sim.bench.tick.measure import LABELS


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x:.0f}"


def _ms(x: float | None) -> str:
    return "-" if x is None else f"{x / 1e3:.2f}"


def _slope(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


TABLE_HEAD = [
    "M",
    "N",
    "strip nodes",
    "strip p50 us",
    "strip p99 us",
    "strip ok %",
    "step nodes",
    "step p50 us",
    "step p99 us",
    "step cpu p50",
    "fallbacks",
    "global5 p50 ms",
    "ompl5 p50 ms",
    "ompl5/step",
]


def _row(cell: dict[str, Any]) -> list[str]:
    s, r, p = cell["strip"], cell["replanner"], cell["planners"]
    g = p.get("global_5", {}).get("p50_us")
    o = p.get("ompl_5", {}).get("p50_us")
    return [
        str(cell["obstacles"]),
        str(cell["nodes"]),
        f"{s['mean_nodes']:.1f}",
        _us(s["p50_us"]),
        _us(s["p99_us"]),
        f"{100 * s['ok_fraction']:.0f}",
        "-" if r["mean_nodes"] is None else f"{r['mean_nodes']:.1f}",
        _us(r["p50_us"]),
        _us(r["p99_us"]),
        _us(r.get("cpu_p50_us")),
        str(r["fallback_ticks"]),
        _ms(g),
        _ms(o),
        "-" if o is None or not r["p50_us"] else f"{o / r['p50_us']:.1f}",
    ]


def table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the main table (one row per cell)."""
    return TABLE_HEAD, [_row(cell) for cell in results["cells"].values()]


def planner_table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """From-scratch planners pooled over the cells of each obstacle count (all N)."""
    head = ["M", "planner", "runs", "failures", "p50 ms", "p99 ms", "cpu p50 ms"]
    rows = [
        [
            str(r["obstacles"]),
            LABELS[r["kind"]],
            str(r["runs"]),
            str(r["failures"]),
            f"{r['p50_ms']:.2f}",
            f"{r['p99_ms']:.2f}",
            f"{r['cpu_p50_ms']:.2f}",
        ]
        for r in pooled_planners(results)
    ]
    return head, rows


def _setup(results: dict[str, Any], markdown: bool) -> list[str]:
    cfg = results["config"]
    out = []
    if markdown:
        out += ["# Tick cost of the elastic strip and the replanning loop", ""]
        out += [f"Command: `{cfg.get('command', 'python -m sim.bench.tick')}`", ""]
    lengths = ", ".join(f"{x:g}" for x in cfg["arm"]["lengths"])
    return [
        *out,
        machine_line(results["machine"]),
        f"Arm PlanarArm(({lengths})), PARK {np.round(cfg['park'], 4).tolist()} -> GOAL "
        f"{np.round(cfg['goal'], 4).tolist()}; dt = {cfg['dt_s'] * 1e3:g} ms; {cfg['ticks']} "
        f"timed ticks per cell after {cfg['warmup']} untimed; circles at "
        f"{cfg['obstacle_speed']} units/s near the path; seed {cfg['seed']}; from-scratch plans "
        f"every {cfg['plan_every']} ticks. Times: wall (perf_counter_ns) unless 'cpu'.",
        f"Node count held by bubble_overlap = {cfg['bubble_overlap']:g} (no removal), max_nodes "
        f"= max(4 N, 40), replanner restarts at PARK below {cfg['restart_fraction']:g} N nodes; "
        "'nodes' columns are measured means.",
    ]


def _slope_lines(results: dict[str, Any], bullet: str) -> list[str]:
    out = []
    for what in ("strip", "replanner"):
        sl = results["slopes"][what]
        for axis in ("vs_nodes", "vs_obstacles"):
            key = "M" if axis == "vs_nodes" else "N"
            parts = [
                f"{key}={k}: tail {_slope(v['tail'])}, full {_slope(v['full'])}"
                for k, v in sl[axis].items()
            ]
            out.append(f"{bullet}{LABELS[what]} {axis.replace('_', ' ')}: " + "; ".join(parts))
    return out


def _profile(prof: dict[str, Any], h: str, fmt: Any) -> list[str]:
    rows = [
        [
            r["function"],
            f"{r['calls_per_tick']:.1f}",
            f"{r['own_us_per_tick']:.0f}",
            f"{r['cum_us_per_tick']:.0f}",
        ]
        for r in prof["top_own"]
    ]
    return [
        "",
        f"{h}Profile: Replanner.step, M={prof['obstacles']}, N={prof['nodes']}, "
        f"{prof['ticks']} ticks under cProfile (own time per tick)",
        "",
        fmt(["function", "calls/tick", "own us/tick", "cum us/tick"], rows),
    ]


def report_text(results: dict[str, Any], markdown: bool) -> str:
    """The report: set-up, main table, planners, slopes, targets, profile, notes."""
    fmt = format_markdown if markdown else format_plain
    h, bullet = ("## ", "- ") if markdown else ("", "")
    out = _setup(results, markdown)
    out += [
        "",
        f"{h}Per cell (strip: robot held at PARK; step: the arm follows the commands)",
        "",
        fmt(*table(results)),
        "",
        f"{h}From-scratch replanning q_now -> GOAL (pooled over the N cells of each M)",
        "",
        fmt(*planner_table(results)),
        "",
        f"{h}Log-log slopes of p50 (tail = largest {TAIL_POINTS} points; full = all)",
        "",
        *_slope_lines(results, bullet),
        "",
        f"{h}Targets",
        "",
    ]
    out += [
        bullet + verdict(t["holds"], t["name"], t["detail"], TARGET_MARKS)
        for t in results["targets"]
    ]
    if results.get("profile"):
        out += _profile(results["profile"], h, fmt)
    if results["notes"]:
        out += ["", f"{h}Notes", "", *(bullet + n for n in results["notes"])]
    return "\n".join(out) + "\n"
