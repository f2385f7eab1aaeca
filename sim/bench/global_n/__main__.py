"""``python -m sim.bench.global_n``: the n-link GlobalPlanner beside OMPL RRT-Connect.

Prints a table per arm (successes, median plan time over every query, the ratio to OMPL's median
in the same run, median path length over the queries every planner solved) and writes
``<out-dir>/bench-global-n.md`` and ``.json``. Exit status 0 after a run, 2 for bad usage.

Example::

    python -m sim.bench.global_n --queries 10 --arms 3link,5link
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from elastic.planners.ompl_planner import ompl_version
from sim.bench.cli import command_line, csv_type
from sim.bench.global_n.measure import DEFAULT_ARMS, PLANNERS, arm_named, run
from sim.bench.report import (
    format_markdown,
    format_plain,
    machine_info,
    machine_line,
    write_json,
    write_text,
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sim.bench.global_n", description=__doc__)
    p.add_argument("--arms", type=csv_type(str), default=("3link", "4link", "5link"))
    p.add_argument("--queries", type=int, default=20, help="queries per arm (default 20)")
    p.add_argument("--res", type=float, default=5.0, help="resolution, degrees (default 5)")
    p.add_argument("--planners", type=csv_type(str), default=PLANNERS)
    p.add_argument("--time-limit", type=float, default=2.0, help="OMPL's budget, s (default 2)")
    p.add_argument("--out-dir", type=Path, default=Path("logs"))
    return p


def _table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    head = ["planner", "solved", "median ms", "p90 ms", "x OMPL", "median length (rad)"]
    both = np.all([results[n]["ok"] for n in results], axis=0)
    ompl = float(np.median(results["ompl"]["times"])) if "ompl" in results else float("nan")
    rows = []
    for name, r in results.items():
        t = np.array(r["times"]) * 1e3
        lengths = np.array([x for x, b in zip(r["length"], both, strict=True) if b], dtype=float)
        ratio = np.median(t) / (ompl * 1e3) if np.isfinite(ompl) else float("nan")
        rows.append([
            name,
            f"{sum(r['ok'])}/{len(t)}",
            f"{np.median(t):.1f}",
            f"{np.percentile(t, 90):.1f}",
            f"{ratio:.2f}",
            f"{np.median(lengths):.2f}" if lengths.size else "-",
        ])  # fmt: skip
    return head, rows


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    parser = _parser()
    for name in args.arms:
        if name not in DEFAULT_ARMS:
            parser.error(f"unknown arm {name!r}; valid: {', '.join(DEFAULT_ARMS)}")
    for name in args.planners:
        if name not in PLANNERS:
            parser.error(f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}")
    if args.queries < 1:
        parser.error("--queries must be >= 1")
    if not 0.5 <= args.res <= 90.0:
        parser.error("--res must be in [0.5, 90] degrees")
    if not args.time_limit > 0:
        parser.error("--time-limit must be > 0")
    if "ompl" in args.planners and ompl_version() is None:
        parser.error("the ompl planner needs the ompl package: pip install -e '.[bench]'")
    info = machine_info()
    doc: dict[str, Any] = {
        "machine": info,
        "command": command_line("python -m sim.bench.global_n", argv),
        "arms": {},
    }
    md = ["# The GlobalPlanner for n links beside OMPL RRT-Connect", "", machine_line(info), ""]
    md += [f"Command: `{doc['command']}`", ""]
    for name in args.arms:
        arm = arm_named(name)
        results = run(arm, args.queries, args.res, args.planners, args.time_limit,
                      lambda m: print(m, file=sys.stderr))  # fmt: skip
        doc["arms"][name] = {"arm": repr(arm), **results}
        head, rows = _table(results)
        print(f"\n{name}: {arm!r}, {args.queries} queries, {args.res:g} deg")
        print(format_plain(head, rows))
        md += [f"## {name}: `{arm!r}`, {args.queries} queries at {args.res:g} deg", ""]
        md += [format_markdown(head, rows), ""]
    out = args.out_dir
    write_json(out / "bench-global-n.json", doc)
    path = write_text(out / "bench-global-n.md", "\n".join(md))
    print(f"\nreport: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
