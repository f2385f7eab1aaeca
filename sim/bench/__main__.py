"""``python -m sim.bench``: the campaign benchmark (does the elastic strip beat the alternatives?).

Seeded episodes of the demo's loop over a grid of obstacle mode x count x speed, for every
strategy (:mod:`sim.bench.campaign`, :mod:`sim.bench.strategies`). Writes
``<out-dir>/bench-campaign.md``, ``.json`` and plots (``bench-campaign-success.png``,
``bench-campaign-ticks.png``; matplotlib, imported only then) and prints the tables and the
targets. Exit status 0 after a run (targets are reported, not enforced), 2 for bad usage.

Example::

    python -m sim.bench --quick
    python -m sim.bench --episodes 4 --strategies elastic,open-loop --workers 2
    python -m sim.bench --dask local:2 --out-dir logs/run1 --resume
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, TextIO

from elastic.errors import InputError
from elastic.geometry.arm import PRESETS
from sim.bench.campaign import (
    DURATION,
    EXECUTORS,
    LEGS,
    Job,
    build_report,
    episode_configs,
    feasible,
    markdown,
)
from sim.bench.campaign.aggregate import ORACLE, split_errors
from sim.bench.campaign.document import cell_table, paired_table, strategy_table, target_lines
from sim.bench.campaign.dynamics import dynamics_name
from sim.bench.campaign.execution import add_execution_arguments, execute
from sim.bench.campaign.jobs import (
    DEFAULT_COUNTS,
    DEFAULT_MODES,
    DEFAULT_SPEEDS,
    QUICK_COUNTS,
    QUICK_MODES,
    QUICK_SPEEDS,
)
from sim.bench.cli import command_line, csv_type
from sim.bench.oracle import campaign as oracle
from sim.bench.oracle.occupancy import ORACLE_LINKS
from sim.bench.report import write_json, write_text
from sim.bench.strategies import STRATEGIES, available, control_interval
from sim.cli import EXIT_INTERRUPTED
from sim.episode import EpisodeConfig
from sim.latency import PROGRAM_LATENCY, parse_latency
from sim.scenarios import MODES


def _csv_text(values: tuple) -> str:
    return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    p = argparse.ArgumentParser(
        prog="python -m sim.bench", description=(__doc__ or "").split("\n\n")[0]
    )
    p.add_argument(
        "--episodes", type=int, default=3, help="episodes per cell (default 3; --quick 2)"
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the first episode of every cell (default 0)"
    )
    p.add_argument(
        "--strategies",
        type=csv_type(str),
        default=STRATEGIES,
        help=f"comma-separated, from {_csv_text(STRATEGIES)} (default all)",
    )
    p.add_argument("--quick", action="store_true", help="a small grid for a first look")
    grid = (
        ("--modes", str, "obstacle modes", DEFAULT_MODES, QUICK_MODES),
        ("--counts", int, "obstacle counts", DEFAULT_COUNTS, QUICK_COUNTS),
        ("--speeds", float, "obstacle speeds (units/s)", DEFAULT_SPEEDS, QUICK_SPEEDS),
    )
    for flag, kind, what, default, quick in grid:
        p.add_argument(
            flag,
            type=csv_type(kind),
            default=None,
            help=f"{what}, comma-separated (default {_csv_text(default)}; "
            f"--quick {_csv_text(quick)})",
        )
    p.add_argument(
        "--arms",
        type=csv_type(str),
        default=("paper",),
        help=f"robots, comma-separated presets from {_csv_text(tuple(PRESETS))} (default paper); "
        "every cell runs on each, side by side in the report; the oracle's ceiling exists for the "
        "paper's 2-link arm only",
    )
    p.add_argument(
        "--dynamics",
        type=csv_type(str),
        default=None,
        help="the arm's rate limits, comma-separated: none, accelA, jerkJ or accelA-jerkJ "
        "(rad/s^2, rad/s^3; e.g. none,accel2,accel2-jerk20); every cell runs under each, side by "
        "side in the report (default: --max-joint-accel/--max-joint-jerk, or none)",
    )
    p.add_argument(
        "--max-joint-accel",
        type=float,
        metavar="A",
        default=None,
        help="every episode's joint acceleration limit (rad/s^2; default none)",
    )
    p.add_argument(
        "--max-joint-jerk",
        type=float,
        metavar="J",
        default=None,
        help="every episode's joint jerk limit (rad/s^3; default none)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=DURATION,
        help=f"simulated s per episode (default {DURATION:g})",
    )
    p.add_argument(
        "--latency",
        default=PROGRAM_LATENCY,
        help="what a controller's computation costs in simulated time: 'measured' (its wall "
        "time), 'none' (the world waits; deterministic) or a fixed number of seconds per tick "
        f"(default {PROGRAM_LATENCY})",
    )
    p.add_argument(
        "--json", type=Path, default=None, help="JSON path (default <out-dir>/bench-campaign.json)"
    )
    p.add_argument(
        "--out-dir", type=Path, default=Path("logs"), help="report directory (default logs)"
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="process",
        help="where episodes run (default process)",
    )
    p.add_argument("--workers", type=int, default=None, help="processes (default: the CPU count)")
    p.add_argument("--no-plots", action="store_true", help="skip the matplotlib plots")
    add_execution_arguments(p)
    return p


@dataclass(frozen=True)
class Grid:
    """The campaign's grid: obstacle modes x counts x speeds, ``episodes`` seeds per cell."""

    modes: tuple[str, ...]
    counts: tuple[int, ...]
    speeds: tuple[float, ...]
    episodes: int
    arms: tuple[str, ...] = ("paper",)
    dynamics: tuple[str, ...] | None = None  # None: the one of --max-joint-accel/--max-joint-jerk


def _grid(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Grid:
    """The grid the arguments ask for (``--quick`` defaults), checked; exits 2 when bad."""
    quick_episodes = args.quick and args.episodes == parser.get_default("episodes")
    grid = Grid(
        modes=args.modes or (QUICK_MODES if args.quick else DEFAULT_MODES),
        counts=args.counts or (QUICK_COUNTS if args.quick else DEFAULT_COUNTS),
        speeds=args.speeds or (QUICK_SPEEDS if args.quick else DEFAULT_SPEEDS),
        episodes=2 if quick_episodes else args.episodes,
        arms=tuple(args.arms),
        dynamics=None if args.dynamics is None else tuple(args.dynamics),
    )
    if grid.dynamics is not None and (args.max_joint_accel or args.max_joint_jerk) is not None:
        parser.error(
            "--dynamics sets the rate limits: give it or --max-joint-accel/-jerk, not both"
        )
    bad_arms = [a for a in grid.arms if a not in PRESETS]
    if bad_arms:
        parser.error(f"unknown arms {','.join(bad_arms)}; valid: {','.join(PRESETS)}")
    unknown = [s for s in args.strategies if s not in STRATEGIES]
    if unknown:
        parser.error(f"unknown strategies {','.join(unknown)}; valid: {','.join(STRATEGIES)}")
    bad_modes = [m for m in grid.modes if m not in MODES]
    if bad_modes:
        parser.error(f"unknown modes {','.join(bad_modes)}; valid: {','.join(MODES)}")
    if grid.episodes < 1 or args.seed < 0 or (args.workers is not None and args.workers < 1):
        parser.error("--episodes and --workers must be >= 1, --seed >= 0")
    counts_ok = all(n >= 0 for n in grid.counts)
    if not (counts_ok and all(v > 0 for v in grid.speeds) and args.duration > 0):
        parser.error("--counts must be >= 0, --speeds and --duration > 0")
    return grid


def _jobs(
    args: argparse.Namespace, parser: argparse.ArgumentParser, grid: Grid
) -> tuple[list[Job], dict[str, Any]]:
    """The jobs of the campaign and its ``meta`` (the grid, settings, what was not run)."""
    skipped = {s: why for s in args.strategies if (why := available(s)) is not None}
    strategies = [s for s in args.strategies if s not in skipped]
    if not strategies:
        parser.error("no strategy can run here: " + "; ".join(skipped.values()))
    try:
        latency = parse_latency(args.latency)
    except InputError as exc:
        parser.error(f"--{exc}")
    try:
        base = EpisodeConfig(
            duration=float(args.duration), legs=LEGS, latency=latency,
            max_joint_accel=args.max_joint_accel, max_joint_jerk=args.max_joint_jerk,
        )  # fmt: skip
    except InputError as exc:
        parser.error(f"--{str(exc).replace('_', '-', 2)}")
    dynamics = grid.dynamics or (dynamics_name(base),)
    try:
        configs = episode_configs(
            grid.modes, grid.counts, grid.speeds, grid.episodes, args.seed, base, grid.arms,
            dynamics,
        )  # fmt: skip
    except InputError as exc:
        parser.error(str(exc))
    configs, infeasible = feasible(configs)
    if not configs:
        parser.error("no episode of the grid can be built: " + "; ".join(infeasible.values()))
    no_ceiling = [a for a in grid.arms if PRESETS[a].n != ORACLE_LINKS]
    # The oracle is velocity-limited: once per layout, without rate limits (oracle.attach).
    unlimited = list(dict.fromkeys(replace(c, max_joint_accel=None, max_joint_jerk=None)
                                   for c in configs))  # fmt: skip
    pairs = [
        (s, c)
        for s in strategies
        for c in ([u for u in unlimited if u.arm not in no_ceiling] if s == ORACLE else configs)
    ]
    jobs = [Job(i, s, c) for i, (s, c) in enumerate(pairs)]
    meta = {
        "modes": list(grid.modes),
        "counts": list(grid.counts),
        "speeds": list(grid.speeds),
        "arms": list(grid.arms),
        "dynamics": list(dynamics),
        "no_ceiling": no_ceiling if ORACLE in strategies else [],
        "episodes": grid.episodes,
        "seed": args.seed,
        "duration": float(args.duration),
        "legs": LEGS,
        "latency": latency,
        "rate": base.rate,
        "episode_config": asdict(base),
        "strategies": strategies,
        "skipped": skipped,
        "infeasible": infeasible,
        "control_intervals": {s: iv for s in strategies if (iv := control_interval(s)) is not None},
        "success": f"goals_reached == {LEGS} and contacts == 0",
        "wall_clock_keys": "every key starting with 'wall' or 'tick_ms'",
        "executor": args.executor,
        "workers": 1 if args.executor == "serial" else (args.workers or os.cpu_count() or 1),
    }
    return jobs, meta


def _plots(report: dict[str, Any], records: list[dict[str, Any]], out_dir: Path) -> None:
    """Draw the plots into ``out_dir`` and list them in ``report["plots"]`` (skipped, with a
    line on stderr, without matplotlib)."""
    try:
        from sim.bench.report.plots import plot_campaign_success, plot_campaign_ticks

        report["plots"] = [
            str(plot_campaign_success(report, out_dir / "bench-campaign-success.png")),
            str(
                plot_campaign_ticks(
                    records, report["meta"]["strategies"], out_dir / "bench-campaign-ticks.png"
                )
            ),
        ]
    except ImportError as exc:
        print(f"plots skipped: {exc}", file=sys.stderr)


def _print_tables(report: dict[str, Any], out: TextIO) -> None:
    print("## Per strategy (all cells)", file=out)
    print("\n".join(strategy_table(report)), file=out)
    print("\n## Success rate per cell [95% CI] (episodes with a contact)", file=out)
    print("\n".join(cell_table(report)), file=out)
    print("\n## elastic against each strategy on the same episodes (McNemar exact)", file=out)
    print("\n".join(paired_table(report)), file=out)
    print("\n## Targets", file=out)
    print("\n".join(target_lines(report["targets"] + report["wall_targets"])), file=out)
    if report["oracle"]["ran"]:
        print("\n## Against the oracle (all cells)", file=out)
        print("\n".join(oracle.strategy_lines(report["oracle"])), file=out)


def main(argv: list[str] | None = None, stream: TextIO | None = None) -> int:
    """Entry point: 0 after a run (targets are reported, not enforced), 2 for bad usage."""
    out = sys.stdout if stream is None else stream
    parser = build_parser()
    args = parser.parse_args(argv)
    jobs, meta = _jobs(args, parser, _grid(args, parser))
    t0 = time.perf_counter()
    records = execute(args, jobs, meta, parser.prog)
    wall = time.perf_counter() - t0
    report = build_report(records, meta["strategies"], meta, wall, command_line(parser.prog, argv))
    if not report["oracle"]["consistent"]:
        print(
            f"sim.bench: BOUND VIOLATED: {len(report['oracle']['violations'])} successes in "
            "episodes the oracle's bound calls infeasible (see the report)",
            file=sys.stderr,
        )
    if not args.no_plots:
        _plots(report, split_errors(records)[0], args.out_dir)
    json_path = write_json(args.json or args.out_dir / "bench-campaign.json", report)
    md_path = write_text(args.out_dir / "bench-campaign.md", markdown(report))
    _print_tables(report, out)
    print(
        f"\nwrote {md_path}, {json_path}" + "".join(f", {p}" for p in report.get("plots", [])),
        file=out,
    )
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:  # the workers' episodes stop and close their controllers too
        print("python -m sim.bench: interrupted, no report written", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None
