"""``python -m sim.dynamic``: the paper's arm shuttles between PARK and GOAL among moving obstacles.

Each leg is planned by the Bezier planner, deformed by the elastic strip as obstacles move, and
rescued by the global C-space planner when the strip breaks; pymunk is the ground truth for
contacts. The loop itself is :func:`sim.episode.run_episode` (shared with the benchmark); this
module is the command line: options, progress bar, summary table, JSON summary, exit status.

By default the run is saved to ``logs/dynamic.rrd`` (open it with ``rerun logs/dynamic.rrd``);
``--spawn``, ``--connect`` and ``--serve`` stream to a viewer instead, and then the loop is paced
to real time (``--realtime`` forces pacing without a viewer). With ``--serve`` the web viewer
stays up after the run until Ctrl-C.

Exit status: 0 when the arm never touched an obstacle, 1 when pymunk reported a contact (also
after Ctrl-C, which ends the run early with the recording flushed and the summary printed), 2 for
bad usage (one line on stderr).

Example::

    python -m sim.dynamic --obstacles moving --n 6 --speed 2 --duration 20
    rerun logs/dynamic.rrd
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from elastic.errors import ElasticError, InputError
from sim.episode import EpisodeConfig, make_arm, make_world, run_episode
from sim.progress import ProgressBar
from sim.results import EpisodeResult
from sim.scenarios import MODES
from sim.sinks import Sinks, add_recording_args, open_sinks, wants_viewer

PROG = "python -m sim.dynamic"
DEFAULT_SAVE = "logs/dynamic.rrd"
_DEFAULTS = EpisodeConfig()


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr (no usage block), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The command line (the recording options come from :func:`sim.sinks.add_recording_args`)."""
    d = _DEFAULTS
    p = _Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--obstacles", choices=MODES, default=d.mode, help="obstacle mode")
    p.add_argument(
        "--n",
        "--obstacle-count",
        dest="n_obstacles",
        type=int,
        default=d.n_obstacles,
        help=f"number of obstacles (default {d.n_obstacles})",
    )
    p.add_argument("--speed", type=float, default=d.speed, help="obstacle speed (units/s)")
    p.add_argument("--polygons", type=float, default=d.polygons, help="fraction of polygons")
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the obstacle layout")
    p.add_argument("--duration", type=float, default=d.duration, help="simulated seconds")
    p.add_argument("--rate", type=float, default=d.rate, help="control rate (Hz)")
    p.add_argument("--max-joint-speed", type=float, default=d.max_joint_speed, help="rad/s")
    p.add_argument("--link-radius", type=float, default=d.link_radius, help="link half-width")
    p.add_argument(
        "--resolution", type=float, default=d.resolution_deg, help="planner resolution (deg)"
    )
    p.add_argument("--legs", type=int, default=d.legs, help="legs to run (0: until --duration)")
    p.add_argument("--dwell", type=float, default=d.dwell, help="rest at a goal (s)")
    p.add_argument("--summary", metavar="PATH", help="write the summary as JSON to PATH")
    p.add_argument(
        "--realtime", action="store_true", help="pace to the wall clock (automatic with a viewer)"
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    add_recording_args(p, DEFAULT_SAVE)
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
        link_radius=args.link_radius,
        resolution_deg=args.resolution,
        legs=args.legs,
        dwell=args.dwell,
    )


_FLAGS = {  # EpisodeConfig field -> command-line flag, for error messages
    "n_obstacles": "--n",
    "resolution_deg": "--resolution",
    "max_joint_speed": "--max-joint-speed",
    "link_radius": "--link-radius",
    "mode": "--obstacles",
    "duration * rate": "--duration * --rate",
}


def _flag_message(message: str) -> str:
    """An EpisodeConfig message with the field name at its start spelled as the flag."""
    for field, flag in _FLAGS.items():
        if message.startswith(field + " "):
            return flag + message[len(field) :]
    head = message.split(" ", 1)[0]
    if head in {"speed", "polygons", "seed", "duration", "rate", "legs", "dwell"}:
        return "--" + message
    return message


def summary_lines(result: EpisodeResult, sinks: Sinks | None = None) -> list[str]:
    """The end-of-run table."""
    c, r = result.config, result
    ms = (r.tick_ms_percentile(50), r.tick_ms_percentile(99))
    mx = float(r.tick_ms.max()) if len(r.tick_ms) else math.nan
    rows = [
        ("legs completed", f"{r.goals_reached} (of {r.legs} started)"),
        ("contacts (pymunk)", f"{r.contacts}"),
        ("min clearance", f"{r.min_clearance:.3f}"),
        ("strip breaks", f"{r.strip_breaks}"),
        ("fallbacks", f"{r.fallbacks} planned, {r.fallback_failures} failed"),
        ("evasions / holds", f"{r.evasions} / {r.holds}"),
        ("tick time", f"p50 {ms[0]:.2f} ms, p99 {ms[1]:.2f} ms, max {mx:.2f} ms"),
        ("simulated / wall", f"{r.sim_seconds:.2f} s / {r.wall_seconds:.2f} s"),
        ("real-time factor", f"{r.realtime_factor:.1f}x"),
    ]
    if sinks is None or sinks.recorder.rec is None:
        rows.append(("recording", "none (--no-record)"))
    elif sinks.path is not None:
        rows.append(("recording", f"{sinks.path}  (open it: rerun {sinks.path})"))
    else:
        rows.append(("recording", "streamed to the viewer only (add --save PATH to keep it)"))
    if sinks is not None and sinks.web_url is not None:
        rows.append(("web viewer", sinks.web_url))
    head = (
        f"{PROG}: {c.mode}, {c.n_obstacles} obstacles at {c.speed:g} units/s, seed {c.seed}, "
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


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 without contact, 1 with one, 2 for bad usage (see the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        make_world(config)  # the layout can be impossible (too many obstacles): fail before I/O
    except InputError as exc:
        parser.error(_flag_message(str(exc)))
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = ProgressBar(sys.stderr) if show else None
    try:
        sinks = open_sinks(args, make_arm(config), name="dynamic", default_save=DEFAULT_SAVE)
    except ElasticError as exc:  # a bad --connect URL, --serve without the viewer binary...
        parser.error(str(exc))
    if sinks.path is not None:
        print(f"recording to {sinks.path}", flush=True)
    if sinks.web_url is not None:
        print(f"web viewer: {sinks.web_url}", flush=True)
    recorder = sinks.recorder
    try:
        result = run_episode(
            config, recorder=recorder, progress=bar, realtime=args.realtime or wants_viewer(args)
        )
    finally:
        if bar is not None:
            bar.close()
        _sink_call(recorder.flush)
    try:
        for line in summary_lines(result, sinks):
            print(line)
        if args.summary:
            path = Path(args.summary)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(summary_json(result, sinks), indent=2) + "\n")
            print(f"summary written to {path}")
        sys.stdout.flush()
        if sinks.viewer is not None:
            print(f"web viewer still serving at {sinks.web_url} (Ctrl-C to stop)", flush=True)
            if sinks.viewer.wait_for_interrupt():
                print("Ctrl-C received: stopping the web viewer.", flush=True)
    finally:
        _sink_call(sinks.close)
    return 1 if result.contacts else 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:  # outside the loop (setup, teardown): no summary to print
        print(f"{PROG}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
