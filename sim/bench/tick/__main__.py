"""``python -m sim.bench.tick``: tick cost of the elastic strip and the replanning loop.

Times ``ElasticStrip.update`` and ``Replanner.step`` over a grid of strip sizes x obstacle counts
beside from-scratch replanning (GlobalPlanner, OMPL RRTConnect) on the same scenes
(:mod:`sim.bench.tick.measure`), fits the scaling and checks the targets
(:mod:`sim.bench.tick.analysis`); profiles one cell when a target misses. Reports:
``<out-dir>/bench-tick.{md,json,png}``. Exit status 0 after a run, 2 for bad usage.

Example::

    python -m sim.bench.tick --quick
    python -m sim.bench.tick --nodes 10,20 --obstacles 4 --ticks 100
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from sim.bench.cli import command_line, csv_type
from sim.bench.report import write_json, write_text
from sim.bench.tick.analysis import P99_TARGET_US, analyse, pooled_planners
from sim.bench.tick.measure import (
    LABELS,
    NODES,
    OBSTACLES,
    PAPER_ROW,
    PLAN_SAMPLES,
    PROFILE_TICKS,
    QUICK_NODES,
    QUICK_OBSTACLES,
    QUICK_TICKS,
    TICKS,
    profile_cell,
    run,
)
from sim.bench.tick.text import report_text

PROG = "python -m sim.bench.tick"


def _text(values: tuple[int, ...]) -> str:
    return ",".join(map(str, values))


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument(
        "--quick",
        action="store_true",
        help=f"small grid (N {_text(QUICK_NODES)}; M {_text(QUICK_OBSTACLES)}), "
        f"{QUICK_TICKS} ticks",
    )
    ap.add_argument(
        "--ticks", type=int, default=None, help=f"timed ticks per cell (default {TICKS})"
    )
    ap.add_argument("--seed", type=int, default=0, help="scene and OMPL seed (default 0)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL baselines")
    ap.add_argument("--out-dir", default="logs", help="where the reports go (default logs)")
    ap.add_argument("--json", default=None, help="JSON path (default <out-dir>/bench-tick.json)")
    ap.add_argument(
        "--nodes",
        type=csv_type(int),
        default=None,
        help=f"comma-separated strip sizes, >= 2 (default {_text(NODES)})",
    )
    ap.add_argument(
        "--obstacles",
        type=csv_type(int),
        default=None,
        help=f"comma-separated obstacle counts, >= 1 (default {_text(OBSTACLES)})",
    )
    ap.add_argument("--dt-ms", type=float, default=1.0, help="control period, ms (default 1)")
    ap.add_argument(
        "--plan-every",
        type=int,
        default=None,
        help=f"ticks between from-scratch plans (default ticks // {PLAN_SAMPLES})",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the matplotlib figure")
    ap.add_argument("--no-profile", action="store_true", help="do not profile when a target misses")
    return ap


def _settings(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict[str, Any]:
    """The grid and timing the arguments ask for, checked (exits 2 when bad)."""
    ticks = args.ticks if args.ticks is not None else (QUICK_TICKS if args.quick else TICKS)
    nodes = args.nodes or (QUICK_NODES if args.quick else NODES)
    obstacles = args.obstacles or (QUICK_OBSTACLES if args.quick else OBSTACLES)
    if ticks < 1 or (args.plan_every is not None and args.plan_every < 1) or args.seed < 0:
        parser.error("--ticks and --plan-every must be >= 1, --seed >= 0")
    if not (math.isfinite(args.dt_ms) and args.dt_ms > 0):
        parser.error(f"--dt-ms must be > 0, got {args.dt_ms}")
    if min(nodes) < 2 or min(obstacles) < 1:
        parser.error(f"--nodes must be >= 2 and --obstacles >= 1, got {nodes}, {obstacles}")
    return {
        "ticks": ticks,
        "nodes": nodes,
        "obstacles": obstacles,
        "dt_s": args.dt_ms / 1e3,
        "plan_every": args.plan_every or max(1, ticks // PLAN_SAMPLES),
    }


def _profile_if_missed(results: dict[str, Any], settings: dict[str, Any], seed: int) -> None:
    """Profile one cell (N = 50 and the paper's row where run) when a target misses."""
    if not any(t["holds"] is False for t in results["targets"]):
        return
    nodes, obstacles = settings["nodes"], settings["obstacles"]
    n_prof = 50 if 50 in nodes else nodes[len(nodes) // 2]
    m_prof = PAPER_ROW if PAPER_ROW in obstacles else obstacles[-1]
    results["profile"] = profile_cell(m_prof, n_prof, PROFILE_TICKS, settings["dt_s"], seed)


def _plot(results: dict[str, Any], png: Path) -> Path | None:
    try:
        from sim.bench.report.plots import plot_tick_costs

        return plot_tick_costs(results, png, LABELS, pooled_planners(results), P99_TARGET_US)
    except ImportError as exc:
        results["notes"].append(f"plot skipped: {exc}")
        return None


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    settings = _settings(args, parser)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    results = run(
        settings["nodes"],
        settings["obstacles"],
        settings["ticks"],
        settings["dt_s"],
        args.seed,
        not args.no_ompl,
        settings["plan_every"],
        progress,
    )
    analyse(results)
    results["config"]["command"] = command_line(PROG, argv)
    if not args.no_profile:
        _profile_if_missed(results, settings, args.seed)
    out_dir = Path(args.out_dir)
    png = None if args.no_plots else _plot(results, out_dir / "bench-tick.png")
    json_path = write_json(Path(args.json) if args.json else out_dir / "bench-tick.json", results)
    md = write_text(out_dir / "bench-tick.md", report_text(results, markdown=True))
    print(report_text(results, markdown=False))
    print(f"wrote {json_path} and {md}" + ("" if png is None else f" (plot {png})"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
