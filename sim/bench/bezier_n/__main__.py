"""``python -m sim.bench.bezier_n``: the n-link Bezier planner beside OMPL RRT-Connect.

Issue 12's target: the n-link ``BezierPlanner`` at 5 deg with 4 obstacles, median at most 1/10
of OMPL RRT-Connect with the fair callback on the same queries; issue 20's: at most 1/3. Seeded
queries per arm (3-, 5- and 7-link, :mod:`sim.bench.bezier_n.measure`), both planners on every
query in every repeat, the median wall time per query and per method side by side. Writes
``<out-dir>/bench-bezier-n.md`` and ``.json``; exit status 0 after a run (the targets are
reported, not enforced), 2 for bad usage.

Example::

    python -m sim.bench.bezier_n --repeats 5 --queries 10
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from sim.bench.bezier_n.measure import ARMS, METHODS, run, summary
from sim.bench.cli import command_line, csv_type, publish
from sim.bench.report import format_markdown, machine_line, verdict

PROG = "python -m sim.bench.bezier_n"
TARGETS: tuple[tuple[float, str], ...] = ((0.1, "1/10 (issue 12)"), (1 / 3, "1/3 (issue 20)"))
"""Bezier's median over OMPL's, at most: ``(bound, as the report says it)``."""


def _ms(seconds: float) -> str:
    return "-" if not math.isfinite(seconds) else f"{1e3 * seconds:.2f}"


def report(res: dict[str, Any]) -> str:
    """The Markdown report: one row per arm, the per-query table, the verdicts, the failures."""
    head = ["arm", "queries", "Bezier ms", "OMPL ms", "Bezier / OMPL", "Bezier ok", "OMPL ok"]
    rows, verdicts, detail, failures = [], [], [], []
    for name, arm in res["arms"].items():
        s = summary(arm)
        b, o = s["bezier"], s["ompl"]
        rows.append([
            f"{name} {tuple(arm['lengths'])}", str(arm["queries"]), _ms(b["median_s"]),
            _ms(o["median_s"]), f"{s['ratio']:.3f}", f"{b['successes']}/{b['runs']}",
            f"{o['successes']}/{o['runs']}",
        ])  # fmt: skip
        for bound, said in TARGETS:
            holds = None if not math.isfinite(s["ratio"]) else s["ratio"] <= bound
            verdicts.append(verdict(
                holds, f"{name}: Bezier median <= {said} of OMPL's",
                f"{s['ratio']:.3f} (median over the queries of Bezier's median over OMPL's)",
            ))  # fmt: skip
        for i in range(arm["queries"]):
            cb, co = arm["cells"]["bezier"][i], arm["cells"]["ompl"][i]
            detail.append([
                name, str(i), _ms(cb["median_s"]), _ms(co["median_s"]),
                f"{cb['median_s'] / co['median_s']:.3f}", f"{sum(cb['ok'])}/{len(cb['ok'])}",
                f"{sum(co['ok'])}/{len(co['ok'])}",
            ])  # fmt: skip
            for m in METHODS:
                cell = arm["cells"][m][i]
                if cell["errors"]:
                    failures.append(f"- {name} query {i}, {m}: {'; '.join(cell['errors'])}")
    lines = [
        f"# n-link Bezier beside OMPL RRT-Connect at {res['resolution_deg']:g} deg, "
        f"{res['obstacles']} discs ({res['repeats']} repeats, median wall ms per plan)",
        "",
        f"Command: `{res.get('command', PROG)}`",
        "",
        machine_line(res["machine"]),
        "",
        format_markdown(head, rows),
        "",
        *verdicts,
        "",
        "Bezier / OMPL: the median over the queries of the ratio of the per-query medians. "
        "Times: the median over the queries of each query's median over the repeats; a failed "
        "run counts with its time. Queries: seeded, the straight joint line blocked, solvable "
        f"by OMPL within {res['solvable_limit_s']:g} s (the filter can only favour OMPL). OMPL: "
        f"RRT-Connect + simplify, the fair callback, {res['time_limit_s']:g} s budget.",
        "",
        "## Per query",
        "",
        format_markdown(
            ["arm", "query", "Bezier ms", "OMPL ms", "ratio", "Bezier ok", "OMPL ok"], detail
        ),
        "",
    ]
    if failures:
        lines += ["## Failures", "", *failures, ""]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument(
        "--arms", type=csv_type(str), default=tuple(ARMS), help="(default 3link,5link,7link)"
    )
    ap.add_argument("--repeats", type=int, default=5, help="runs per method and query (default 5)")
    ap.add_argument("--queries", type=int, default=10, help="queries per arm (default 10)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the queries (default 0)")
    ap.add_argument("--resolution", type=float, default=5.0, help="deg (default 5)")
    ap.add_argument("--time-limit", type=float, default=5.0, help="OMPL's budget, s (default 5)")
    ap.add_argument(
        "--solvable-limit", type=float, default=5.0,
        help="OMPL's budget when choosing the queries, s (default 5)",
    )  # fmt: skip
    ap.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory (logs)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.queries < 1 or args.seed < 0:
        parser.error("--repeats and --queries must be >= 1, --seed >= 0")
    for flag, v in (("--time-limit", args.time_limit), ("--solvable-limit", args.solvable_limit)):
        if not (math.isfinite(v) and v > 0):
            parser.error(f"{flag} must be > 0 s, got {v}")
    unknown = [a for a in args.arms if a not in ARMS]
    if unknown:
        parser.error(f"unknown arm {unknown[0]!r}; valid: {', '.join(ARMS)}")
    from elastic.errors import InputError
    from elastic.planners.ompl_planner import OmplUnavailableError

    try:
        res = run(
            tuple(args.arms), args.repeats, args.queries, args.seed, args.resolution,
            args.time_limit, args.solvable_limit,
            progress=lambda line: print(line, file=sys.stderr),
        )  # fmt: skip
    except (OmplUnavailableError, InputError) as exc:
        parser.error(str(exc))
    res["command"] = command_line(PROG, argv)
    publish(args.out_dir, "bench-bezier-n", report(res), res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
