"""``python -m sim.bench.paper``: the paper's Tables 1a, 1b, 2a and 2b, re-run beside its numbers.

Every planner of :mod:`sim.bench.paper.methods` plans PARK -> GOAL on the paper's four scenes at
its 13 resolutions (:mod:`sim.bench.paper.measure`); the paper's claims and the project's targets
are evaluated from the data (:mod:`sim.bench.paper.verdicts`). Reports go to
``<out-dir>/bench-paper.{md,json,png}`` and ``bench-paper-scenes.png`` (plots need matplotlib).
Exit status 0 after a run, 2 for bad usage.

Example::

    python -m sim.bench.paper --quick
    python -m sim.bench.paper --repeats 7 --clock cpu
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from bezier import paper
from elastic.errors import InputError
from sim.bench.cli import command_line, csv_type
from sim.bench.paper.measure import CLOCKS, QUICK_RESOLUTIONS, Raw, run
from sim.bench.paper.methods import LABELS
from sim.bench.paper.text import report_text
from sim.bench.report import write_json, write_text

PROG = "python -m sim.bench.paper"
REPEATS, QUICK_REPEATS = 5, 1
OMPL_TIME_LIMIT = 10.0  # s, OMPL's solve budget per plan


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument(
        "--repeats",
        type=int,
        default=None,
        help=f"runs per cell (default {REPEATS}; --quick {QUICK_REPEATS})",
    )
    ap.add_argument(
        "--resolutions",
        type=csv_type(int),
        default=None,
        help="comma-separated degrees, from the paper's tables (default: its 13, "
        f"{','.join(map(str, paper.RESOLUTIONS_DEG))}; --quick "
        f"{','.join(map(str, QUICK_RESOLUTIONS))})",
    )
    ap.add_argument(
        "--scenes",
        type=csv_type(str),
        default=tuple(paper.SCENARIOS),
        help=f"comma-separated names (default {','.join(paper.SCENARIOS)})",
    )
    ap.add_argument("--quick", action="store_true", help="1 repeat at 5 and 20 degrees")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL baselines")
    ap.add_argument(
        "--ompl-time-limit",
        type=float,
        default=OMPL_TIME_LIMIT,
        help=f"OMPL solve budget, s (default {OMPL_TIME_LIMIT:g})",
    )
    ap.add_argument(
        "--clock",
        choices=CLOCKS,
        default="wall",
        help="medians of wall time (perf_counter, default) or process CPU time (process_time)",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the matplotlib figures")
    ap.add_argument("--json", default=None, help="JSON path (default <out-dir>/bench-paper.json)")
    ap.add_argument("--out-dir", default="logs", help="report directory (default logs)")
    return ap


def _plots(results: dict[str, Any], raw: Raw, out_dir: Path) -> None:
    """The two figures, or a note in ``results`` when matplotlib is missing."""
    try:
        from sim.bench.report.plots import plot_paper_scenes, plot_paper_times

        plot_paper_times(results, out_dir / "bench-paper.png", LABELS)
        plot_paper_scenes(raw, out_dir / "bench-paper-scenes.png", LABELS)
    except ImportError as exc:
        results["notes"].append(f"plots skipped: {exc}")


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    repeats = (
        args.repeats if args.repeats is not None else (QUICK_REPEATS if args.quick else REPEATS)
    )
    resolutions = args.resolutions or (QUICK_RESOLUTIONS if args.quick else paper.RESOLUTIONS_DEG)
    if not (math.isfinite(args.ompl_time_limit) and args.ompl_time_limit > 0):
        parser.error(f"--ompl-time-limit must be > 0 s, got {args.ompl_time_limit}")

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    try:
        results, raw = run(
            args.scenes,
            resolutions,
            repeats,
            not args.no_ompl,
            args.ompl_time_limit,
            progress,
            args.clock,
        )
    except InputError as exc:
        parser.error(str(exc))
    results["config"]["command"] = command_line(PROG, argv)
    out_dir = Path(args.out_dir)
    if not args.no_plots:
        _plots(results, raw, out_dir)
    json_path = write_json(Path(args.json) if args.json else out_dir / "bench-paper.json", results)
    md_path = write_text(out_dir / "bench-paper.md", report_text(results, markdown=True))
    print(report_text(results, markdown=False))
    print(f"wrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
