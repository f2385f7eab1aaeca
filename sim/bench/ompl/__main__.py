"""``python -m sim.bench.ompl``: OMPL with the fastest honest checks, its planners, beside Bezier.

Two tables at the resolution (default 1 deg), PARK -> GOAL on the paper's four scenes and seeded
random queries among circles and polygons whose straight line is blocked
(:mod:`sim.bench.ompl.measure`), median time per plan over the repeats (``--clock``: process CPU
or wall), and each method's median over Bezier's measured in the same run:

1. checks: OMPL RRT-Connect + simplify with each validity check OMPL's Python bindings allow
   (:mod:`sim.bench.ompl.checks`), the old batched-kernel callback among them;
2. planners: the OMPL planners a user would pick, with and without simplification, each with
   OmplPlanner's default check; with the joint-space length of their paths over Bezier's (the
   median over the queries of the ratio of the medians).

Writes ``<out-dir>/bench-ompl.md`` and ``.json``; exit status 0 after a run, 2 for bad usage.

Example::

    python -m sim.bench.ompl --repeats 7 --clock cpu
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from sim.bench.cli import command_line, publish
from sim.bench.ompl.measure import REFERENCE, median_over, run
from sim.bench.report import format_markdown, machine_line

PROG = "python -m sim.bench.ompl"
CHECK_LABELS = {
    "kernel": "batched kernel per state, discrete motions (the old callback)",
    "discrete": "closed form per state, OMPL's discrete motions",
    "batched": "closed form per state, one kernel call per motion",
    "certify": "closed form per state, numpy certify_path per motion",
    "certified": "closed form per state, scalar bubble certificate per motion (default)",
}


def _ms(seconds: float) -> str:
    return "-" if not math.isfinite(seconds) else f"{1e3 * seconds:.2f}"


def _row(res: dict[str, Any], key: str, clock: str) -> tuple[list[str], list[str], int, int]:
    """Median ms per paper scene and over the blocked queries; ratios to Bezier; successes, runs."""
    cells, ref = res["cells"][key], res["cells"][REFERENCE]
    field = f"{clock}_median_s"
    paper = [s for s in res["scenes"] if not s.startswith("b")]
    rand = [s for s in res["scenes"] if s.startswith("b")]
    times = [cells[s][field] for s in paper]
    ratios = [t / ref[s][field] for s, t in zip(paper, times, strict=True)]
    if rand:
        times.append(median_over(cells, rand, field))
        ratios.append(
            median_over({s: {"r": cells[s][field] / ref[s][field]} for s in rand}, rand, "r")
        )
    ok = sum(c["successes"] for c in cells.values())
    return (
        [_ms(t) for t in times],
        [f"{r:.2f}" for r in ratios],
        ok,
        sum(c["runs"] for c in cells.values()),
    )


def _failures(res: dict[str, Any]) -> list[str]:
    """One line per method and query that failed some run, with the errors' first words."""
    lines = [
        f"- {key} on {query}: {cell['runs'] - cell['successes']} of {cell['runs']} runs failed "
        f"({'; '.join(cell['errors'])})"
        for key, cells in res["cells"].items()
        for query, cell in cells.items()
        if cell["successes"] < cell["runs"]
    ]
    return ["## Failures", "", *lines, ""] if lines else []


def _path_ratio(res: dict[str, Any], key: str) -> float:
    """The median over the queries of ``key``'s median path length over Bezier's."""
    cells, ref = res["cells"][key], res["cells"][REFERENCE]
    ratios = {
        s: {"r": cells[s]["path_rad_median"] / ref[s]["path_rad_median"]}
        for s in res["scenes"]
        if cells[s]["path_rad_median"] and ref[s]["path_rad_median"]
    }
    return median_over(ratios, list(ratios), "r")


def report(res: dict[str, Any], clock: str) -> str:
    """The Markdown report: the checks table and the planners table."""
    paper = [s for s in res["scenes"] if not s.startswith("b")]
    cols = paper + ([f"blocked ({res['blocked_queries']})"] if res["blocked_queries"] else [])
    head = ["method", *[f"{c} ms" for c in cols], *[f"{c} / Bezier" for c in cols], "successes"]
    bez, _, ok, n = _row(res, REFERENCE, clock)
    rows = [["Bezier (ours)", *bez, *["1" for _ in cols], f"{ok}/{n}"]]
    for check in res["checks"]:
        ms, ratio, ok, n = _row(res, f"check:{check}", clock)
        rows.append([CHECK_LABELS[check], *ms, *ratio, f"{ok}/{n}"])
    planner_rows = []
    for name, simplify, key in res["planner_rows"]:
        ms, ratio, ok, n = _row(res, key, clock)
        label = f"{name}{' + simplify' if simplify else ''}"
        path = _path_ratio(res, key)
        planner_rows.append([label, *ms, *ratio, f"{path:.2f}", f"{ok}/{n}"])
    clock_name = "process CPU" if clock == "cpu" else "wall"
    lines = [
        f"# OMPL beside Bezier at {res['resolution_deg']:g} deg ({res['repeats']} repeats, "
        f"median {clock_name} ms per plan)",
        "",
        f"Command: `{res.get('command', PROG)}`",
        "",
        machine_line(res["machine"]),
        "",
        "## Validity checks (OMPL RRTConnect + simplify)",
        "",
        format_markdown(head, rows),
        "",
        "## Planners (OmplPlanner's default check; discrete motions for the KPIECE family)",
        "",
        format_markdown([*head[:-1], "path / Bezier", "successes"], planner_rows),
        "",
        "Path / Bezier: joint-space length, the median over the queries of the ratio of the "
        "medians. Blocked: random queries whose straight line collides, the median over the "
        "queries of each query's median (times and ratios). A failed run (no plan within the "
        "time limit, or a path that fails certify_path) counts with its time.",
        "",
        *_failures(res),
    ]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7, help="runs per method and scene (default 7)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall", help="(default wall)")
    ap.add_argument(
        "--resolution", type=float, default=1.0, help="planning resolution, deg (default 1)"
    )
    ap.add_argument(
        "--blocked", type=int, default=12, help="random queries, straight line blocked (default 12)"
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of the random queries (default 0)")
    ap.add_argument(
        "--time-limit", type=float, default=5.0, help="OMPL's solve budget, s (default 5)"
    )
    ap.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory (logs)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.blocked < 0 or args.seed < 0:
        parser.error("--repeats must be >= 1, --blocked and --seed >= 0")
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        parser.error(f"--time-limit must be > 0 s, got {args.time_limit}")
    from elastic.errors import InputError
    from elastic.planners.ompl_planner import OmplUnavailableError

    try:
        res = run(
            args.repeats,
            args.resolution,
            args.blocked,
            args.seed,
            args.time_limit,
            progress=lambda line: print(line, file=sys.stderr),
        )
    except OmplUnavailableError as exc:
        parser.error(str(exc))
    except InputError as exc:  # the planners validate the resolution
        parser.error(str(exc))
    res["command"] = command_line(PROG, argv)
    res["clock"] = args.clock
    publish(args.out_dir, "bench-ompl", report(res, args.clock), res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
