"""``python -m sim.bench.oracle``: the oracle of one campaign episode, or a campaign's misses.

One episode of the campaign (its shuttle PARK -> GOAL -> PARK, its defaults but for the layout
and the duration): the bound's verdict, the witness's
arrivals, its replay in the real world (recorded like ``python -m sim.dynamic``'s runs, by default
to ``logs/oracle-<mode>.rrd``), the oracle's cost, and the ``sim.dynamic`` command that runs the
same episode with the elastic controller. With ``--missed CAMPAIGN.json``: every episode of that
campaign the oracle solved and ``--strategy`` (default elastic) did not, one ``sim.dynamic``
command per line, the oracle's times beside it.

Exit status: 0, or 2 for bad usage (one line on stderr).

Example::

    python -m sim.bench.oracle --obstacles crossing --n 6 --speed 2 --seed 1
    python -m sim.review logs/oracle-crossing.rrd
    python -m sim.bench.oracle --missed logs/bench-campaign.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from elastic.errors import ElasticError, InputError
from sim.bench.campaign.aggregate import OURS
from sim.bench.campaign.jobs import DURATION, LEGS, reproduce
from sim.bench.oracle.campaign import missed
from sim.bench.oracle.player import OracleFactory
from sim.bench.oracle.solve import OracleParams
from sim.cli import EXIT_OK, Output, Parser
from sim.episode import EpisodeConfig, make_arm, make_world, run_episode
from sim.latency import PROGRAM_LATENCY, check_latency
from sim.scenarios import MODES
from sim.sinks import add_recording_args, open_sinks

PROG = "python -m sim.bench.oracle"
_D = EpisodeConfig()


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    p = Parser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--missed", type=Path, metavar="JSON", help="a campaign's JSON: list misses")
    p.add_argument("--strategy", default=OURS, help="with --missed: whose misses")
    p.add_argument("--obstacles", choices=MODES, default=_D.mode, help="obstacle mode")
    p.add_argument("--n", dest="n_obstacles", type=int, default=_D.n_obstacles, help="obstacles")
    p.add_argument("--speed", type=float, default=_D.speed, help="obstacle speed (units/s)")
    p.add_argument("--seed", type=int, default=_D.seed, help="seed of the obstacle layout")
    p.add_argument("--duration", type=float, default=DURATION, help="simulated seconds")
    p.add_argument("--cells-per-tick", type=int, default=1, help="lattice cells per tick")
    add_recording_args(p, "logs/oracle-<mode>.rrd")
    return p


def _config(args: argparse.Namespace) -> EpisodeConfig:
    """The campaign's episode (its defaults but for the layout and the duration)."""
    return EpisodeConfig(
        mode=args.obstacles, n_obstacles=args.n_obstacles, speed=args.speed, seed=args.seed,
        duration=args.duration, legs=LEGS, strategy="oracle",
    )  # fmt: skip


def _missed(args: argparse.Namespace, parser: argparse.ArgumentParser, say: Output) -> int:
    try:
        doc: dict[str, Any] = json.loads(args.missed.read_text())
        rows, duration = doc["episodes"], float(doc["meta"]["duration"])
        latency = check_latency(doc.get("latency", PROGRAM_LATENCY))
        if rows and "oracle_success" not in rows[0]:
            raise KeyError("oracle_success")
    except (OSError, ValueError, KeyError, TypeError, InputError) as exc:
        parser.error(f"--missed {args.missed}: not a campaign JSON with oracle fields ({exc})")
    bad = missed(rows, args.strategy)
    say(f"{PROG}: {len(bad)} episodes the oracle solved and {args.strategy} did not")
    for r in bad:
        why = f"{r['contacts']} contacts" if r["contacts"] else "timeout"
        say(f"{reproduce(r, duration, latency)}  # {why}; oracle {r['oracle_time']:.2f} s")
    return EXIT_OK


def _describe(factory: OracleFactory, config: EpisodeConfig) -> list[tuple[str, str]]:
    s = factory.solution
    assert s is not None
    dt = config.dt
    if s.witness is None:
        witness = "none"
    else:
        a, f = s.witness.arrivals
        witness = f"arrives at ticks {a} and {f} ({a * dt:.2f} s, then {f * dt:.2f} s)"
    bound = "feasible" if s.feasible else "INFEASIBLE: no controller within the speed limit"
    if s.bound_ticks is not None:
        bound += f" (earliest arrivals at ticks {s.bound_ticks[0]}, {s.bound_ticks[1]})"
    return [
        ("bound", bound),
        ("witness", witness),
        ("cost", f"{s.seconds:.2f} s; lattice cell {s.lattice.h:.4g} rad; cells tested "
                 f"{s.cells[0]:,} (bound), {s.cells[1]:,} (witness)"),
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 after a run, 2 for bad usage."""
    parser = build_parser()
    args = parser.parse_args(argv)
    say = Output()
    if args.missed is not None:
        return _missed(args, parser, say)
    try:
        config = _config(args)
        make_world(config)
        params = OracleParams(cells_per_tick=args.cells_per_tick)
        sinks = open_sinks(
            args, make_arm(config), name="oracle", default_save=f"logs/oracle-{config.mode}.rrd"
        )
    except (InputError, ElasticError) as exc:
        parser.error(str(exc))
    factory = OracleFactory(params)
    try:
        res = run_episode(config, controller_factory=factory, recorder=sinks.recorder)
    finally:
        sinks.close()
    ok = res.goals_reached >= LEGS and res.contacts == 0
    replay = (
        f"success: both goals, no contact, min clearance {res.min_clearance:.3f}, time to goal "
        + " + ".join(f"{t:.2f}" for t in res.time_to_goal)
        + " s"
        if ok
        else f"failed: {res.goals_reached} goals, {res.contacts} contacts"
    )
    say(
        f"{PROG}: {config.mode}, {config.n_obstacles} obstacles at {config.speed:g} units/s, "
        f"seed {config.seed}, {config.duration:g} s"
    )
    rows = [*_describe(factory, config), ("replay", replay)]
    r = {"mode": config.mode, "count": config.n_obstacles, "speed": config.speed}
    rows.append(("elastic", reproduce(r | {"seed": config.seed}, config.duration)))
    if sinks.path is not None:
        rows.append(("recording", f"{sinks.path} (python -m sim.review {sinks.path})"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        say(f"  {k:<{width}}  {v}")
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
