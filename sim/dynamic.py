"""``python -m sim.dynamic``: the arm shuttles between PARK and GOAL among moving obstacles.

Each leg is planned by the Bezier planner, deformed by the elastic strip as obstacles move, and
rescued by the global C-space planner when the strip breaks; pymunk is the ground truth for
contacts. The loop itself is :func:`sim.episode.run_episode` (shared with the benchmark); this
module is the command line: options, progress bar, summary table, JSON summary, exit status.

By default the run is saved to ``logs/dynamic-<mode>.rrd`` (look at it with ``python -m
sim.review logs/dynamic-<mode>.rrd``); ``--spawn``, ``--connect`` and ``--serve`` stream to a
viewer instead, and then the loop is paced to real time (``--realtime`` forces pacing without a
viewer). With ``--serve`` the web viewer stays up after the run until Ctrl-C.

Exit status: 0 when the arm never touched an obstacle, 1 when pymunk reported a contact, 2 for
bad usage (one line on stderr; paths and URLs are checked before the run), 130 after Ctrl-C (the
run ends early: the recording is closed and the summary printed and written, both marked
interrupted), 143 after SIGTERM (the recording is closed and a web viewer stopped, no summary).
Output into a pipe that closes early (``| head``) ends quietly.

The arm is the paper's 2-link arm by default; ``--arm 3link``, ``5link`` or ``7link`` take the
other presets (joint limits, tapering links, self-collision; :data:`elastic.geometry.arm.PRESETS`),
``--arm 8,6,4`` any lengths, with ``--link-radius`` and ``--limits`` overriding the arm's own
(:mod:`sim.arms`). The summary counts the ticks the arm spent outside its limits.

Example::

    python -m sim.dynamic --obstacles moving --n 6 --speed 2 --duration 20
    python -m sim.dynamic --arm 3link --limits=-3.1:3.1,-2:2,-2:2
    python -m sim.review logs/dynamic-moving.rrd
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from elastic import jit
from elastic.errors import ElasticError, InputError
from elastic.geometry.arm import PRESETS
from elastic.validate import RESOLUTION_DEG_RANGE
from sim.arms import DEFAULT_RADIUS, parse_limits, parse_radius
from sim.cli import EXIT_CONTACT, EXIT_INTERRUPTED, EXIT_OK, Output, Parser
from sim.episode import (
    MAX_RATE,
    MAX_SPEED,
    EpisodeConfig,
    make_arm,
    make_world,
    run_episode,
)
from sim.latency import PROGRAM_LATENCY, latency_label, parse_latency
from sim.progress import ProgressBar
from sim.results import EpisodeResult
from sim.scenarios import MODES
from sim.sinks import Sinks, add_recording_args, check_writable, open_sinks, wants_viewer
from sim.viewer import NoDisplayError

PROG = "python -m sim.dynamic"
_DEFAULTS = EpisodeConfig()


def default_save(mode: str) -> str:
    """The recording's path when neither ``--save`` nor a viewer is given."""
    return f"logs/dynamic-{mode}.rrd"


def build_parser() -> argparse.ArgumentParser:
    """The command line (the recording options come from :func:`sim.sinks.add_recording_args`)."""
    d = _DEFAULTS
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--obstacles", choices=MODES, default=d.mode, help="obstacle mode")
    p.add_argument("--n", "--obstacle-count", dest="n_obstacles", type=int,
                   default=d.n_obstacles, help="number of obstacles")  # fmt: skip
    p.add_argument(
        "--speed",
        type=float,
        default=d.speed,
        help=f"obstacle speed (units/s, at most {MAX_SPEED:g})",
    )
    p.add_argument("--polygons", type=float, default=d.polygons, help="fraction of polygons")
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the obstacle layout")
    p.add_argument("--duration", type=float, default=d.duration, help="simulated seconds")
    p.add_argument(
        "--rate", type=float, default=d.rate, help=f"control rate (Hz, at most {MAX_RATE:g})"
    )
    p.add_argument(
        "--max-joint-speed", type=float, default=d.max_joint_speed, help="joint speed limit (rad/s)"
    )
    p.add_argument(
        "--max-joint-accel",
        type=float,
        metavar="A",
        help="joint acceleration limit (rad/s^2; default: none)",
    )
    p.add_argument(
        "--max-joint-jerk",
        type=float,
        metavar="J",
        help="joint jerk limit (rad/s^3; default: none)",
    )
    p.add_argument(
        "--arm",
        default=d.arm,
        help=f"the robot: a preset ({', '.join(PRESETS)}) or link lengths L1,L2,... (default "
        f"{d.arm})",
    )
    p.add_argument(
        "--link-radius",
        metavar="R[,R2,...]",
        help=f"link half-width, one or one per link (default: the preset's; {DEFAULT_RADIUS:g} "
        "for paper and for lengths)",
    )
    p.add_argument(
        "--limits",
        metavar="LO:HI,...",
        help="joint limits in rad, one lo:hi per joint (':' for an unlimited one; default: the "
        "preset's, none for paper and for lengths)",
    )
    lo, hi = RESOLUTION_DEG_RANGE
    p.add_argument(
        "--resolution",
        type=float,
        default=d.resolution_deg,
        help=f"planner resolution (degrees, {lo:g} to {hi:g})",
    )
    p.add_argument("--legs", type=int, default=d.legs, help="legs to run (0: until --duration)")
    p.add_argument("--dwell", type=float, default=d.dwell, help="rest at a goal (s)")
    p.add_argument(
        "--latency",
        default=PROGRAM_LATENCY,
        help="what the controller's computation costs in simulated time: 'measured' (its wall "
        "time), 'none' (the world waits) or a fixed number of seconds per tick",
    )
    p.add_argument(
        "--summary", metavar="PATH", help="write the summary as JSON to PATH (default: none)"
    )
    p.add_argument(
        "--realtime", action="store_true", help="pace to the wall clock (automatic with a viewer)"
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    add_recording_args(p, default_save("<mode>"))
    return p


def config_from_args(args: argparse.Namespace) -> EpisodeConfig:
    """The :class:`EpisodeConfig` of parsed arguments (raises InputError for bad values)."""
    return EpisodeConfig(
        mode=args.obstacles,
        n_obstacles=args.n_obstacles,
        speed=args.speed,
        polygons=args.polygons,
        seed=args.seed,
        duration=args.duration,
        rate=args.rate,
        max_joint_speed=args.max_joint_speed,
        max_joint_accel=args.max_joint_accel,
        max_joint_jerk=args.max_joint_jerk,
        link_radius=None if args.link_radius is None else parse_radius(args.link_radius),
        arm=args.arm,
        joint_limits=None if args.limits is None else parse_limits(args.limits),
        resolution_deg=args.resolution,
        legs=args.legs,
        dwell=args.dwell,
        latency=parse_latency(args.latency),
    )


_FLAGS = {  # EpisodeConfig field -> command-line flag, for error messages
    "n_obstacles": "--n",
    "resolution_deg": "--resolution",
    "max_joint_speed": "--max-joint-speed",
    "max_joint_accel": "--max-joint-accel",
    "max_joint_jerk": "--max-joint-jerk",
    "link_radius": "--link-radius",
    "joint_limits": "--limits",
    "arm": "--arm",
    "mode": "--obstacles",
    "duration * rate": "--duration * --rate",
}


def _flag_message(message: str) -> str:
    """An EpisodeConfig message with the field name at its start spelled as the flag."""
    for field, flag in _FLAGS.items():
        if message.startswith(field + " "):
            return flag + message[len(field) :]
    head = message.split(" ", 1)[0]
    if head in {"speed", "polygons", "seed", "duration", "rate", "legs", "dwell", "latency"}:
        return "--" + message
    return message


def summary_lines(result: EpisodeResult, sinks: Sinks | None = None) -> list[str]:
    """The end-of-run table."""
    c, r = result.config, result
    ms = (r.tick_ms_percentile(50), r.tick_ms_percentile(99), r.tick_ms_percentile(99.9))
    mx = float(r.tick_ms.max()) if len(r.tick_ms) else math.nan
    rows = [
        ("legs completed", f"{r.goals_reached} (of {r.legs} started)"),
        ("contacts (pymunk)", f"{r.contacts}"),
        ("min clearance", f"{r.min_clearance:.3f}"),
        ("strip breaks", f"{r.strip_breaks}"),
        ("fallbacks", f"{r.fallbacks} planned, {r.fallback_failures} failed"),
        ("evasions / holds", f"{r.evasions} / {r.holds}"),
    ]
    if make_arm(c).has_limits:
        rows.append(("joint-limit violations", f"{r.limit_violations} ticks"))
        rows.append(("self-collisions", f"{r.self_collisions} ticks"))
    if make_arm(c).rate_limited:
        counts = f"{r.accel_violations} accel, {r.jerk_violations} jerk"
        rows.append(("rate-limit violations", f"{counts} (commands)"))
    waits = r.event_counts.get("goal_occupied", 0)
    if waits:
        times = "once" if waits == 1 else f"{waits} times"
        rows.append(("goal occupied, waiting", f"{times}: the arm waited for it to clear"))
    rows += [
        (
            "tick time",
            f"p50 {ms[0]:.2f} ms, p99 {ms[1]:.2f} ms, p99.9 {ms[2]:.2f} ms, max {mx:.2f} ms",
        ),
        ("latency", f"{latency_label(c.latency)}: the arm held {r.latency_ticks} ticks for it"),
        ("simulated / wall", f"{r.sim_seconds:.2f} s / {r.wall_seconds:.2f} s"),
        ("real-time factor", f"{r.realtime_factor:.1f}x"),
    ]
    if sinks is None or sinks.recorder.rec is None:
        rows.append(("recording", "none (--no-record)"))
    elif sinks.path is not None:
        rows.append(("recording", f"{sinks.path}"))
    else:
        rows.append(("recording", "streamed to the viewer only (add --save PATH to keep it)"))
    if sinks is not None and sinks.web_url is not None:
        rows.append(("web viewer", sinks.web_url))
    arm = "" if c.arm == "paper" else f"arm {c.arm}, "
    head = (
        f"{PROG}: {arm}{c.mode}, {c.n_obstacles} obstacles at {c.speed:g} units/s, seed {c.seed}, "
        f"{c.rate:g} Hz, {r.ticks} ticks" + ("  [interrupted by Ctrl-C]" if r.interrupted else "")
    )
    width = max(len(k) for k, _ in rows)
    return [head, *(f"  {k:<{width}}  {v}" for k, v in rows)]


def summary_json(result: EpisodeResult, sinks: Sinks | None) -> dict[str, Any]:
    """``result.to_json()`` plus ``recording`` (the .rrd path or None) and ``web_viewer``."""
    out = result.to_json()
    out["recording"] = None if sinks is None or sinks.path is None else str(sinks.path)
    out["web_viewer"] = None if sinks is None else sinks.web_url
    return out


def _sink_call(fn: Callable[[], None]) -> None:
    """Flush or close the recorder; a sink that went away (a viewer closed, or killed by the same
    Ctrl-C) is reported in one line instead of a traceback."""
    try:
        fn()
    except RuntimeError as exc:
        print(f"{PROG}: recording sink failed: {exc}", file=sys.stderr)


def _prepare(
    args: argparse.Namespace, parser: argparse.ArgumentParser
) -> tuple[EpisodeConfig, Sinks]:
    """Everything checked before the run: the configuration, the layout, the output paths and
    the sinks (bad usage exits 2 with one line)."""
    try:
        config = config_from_args(args)
        make_world(config)  # the layout can be impossible (too many obstacles): fail before I/O
        jit.warm_up()  # the compiled kernels, before the run starts (once per process)
        if args.summary:
            check_writable(args.summary, "--summary")
    except InputError as exc:
        parser.error(_flag_message(str(exc)))
    try:
        sinks = open_sinks(
            args, make_arm(config), name="dynamic", default_save=default_save(config.mode)
        )
    except NoDisplayError as exc:
        parser.error(f"{exc}: use --serve for a web viewer, or look at the recording later with "
                     "python -m sim.review")  # fmt: skip
    except ElasticError as exc:  # an unwritable --save, a bad --connect URL, no viewer binary
        parser.error(str(exc))
    return config, sinks


def _report(result: EpisodeResult, sinks: Sinks, summary: str | None, say: Output) -> None:
    """The table, the JSON summary, and last, how to look at the recording."""
    for line in summary_lines(result, sinks):
        say(line)
    if summary:
        path = Path(summary)
        path.write_text(json.dumps(summary_json(result, sinks), indent=2) + "\n")
        say(f"summary written to {path}")
    if sinks.path is not None:
        say(f"review it: python -m sim.review {sinks.path}")


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 without contact, 1 with one, 2 for bad usage, 130 after Ctrl-C."""
    parser = build_parser()
    args = parser.parse_args(argv)
    config, sinks = _prepare(args, parser)
    say = Output()
    if sinks.path is not None:
        say(f"recording to {sinks.path}")
    if sinks.web_url is not None:
        say(f"web viewer: {sinks.web_url}")
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = ProgressBar(sys.stderr) if show else None
    try:  # whatever happens, the file gets its footer and the web viewer stops
        try:
            result = run_episode(
                config,
                recorder=sinks.recorder,
                progress=bar,
                realtime=args.realtime or wants_viewer(args),
            )
        finally:
            if bar is not None:
                bar.close()
            _sink_call(sinks.recorder.flush)
        _report(result, sinks, args.summary, say)
        if sinks.viewer is not None and not result.interrupted:
            say(f"web viewer still serving at {sinks.web_url} (Ctrl-C to stop)")
            if sinks.viewer.wait_for_interrupt():
                say("Ctrl-C received: stopping the web viewer.")
    finally:
        _sink_call(sinks.close)
    if result.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_CONTACT if result.contacts else EXIT_OK


def _terminated(signum: int, frame: object) -> None:
    """SIGTERM: leave through the cleanup of :func:`main` (file closed, viewer stopped)."""
    raise SystemExit(128 + signum)


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, _terminated)
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:  # outside the loop (setup, teardown): no summary to print
        print(f"{PROG}: interrupted", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None
