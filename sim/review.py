"""``python -m sim.review RECORDING.rrd``: look at a recorded run again.

- no option: open it in the native Rerun viewer with the project's blueprint (saved as an
  ``.rbl`` in a temporary folder); without a display it says to use ``--web`` or
  ``--screenshot`` instead;
- ``--web``: serve it with the web viewer on 127.0.0.1 (``--bind`` to change) and print the
  address (Ctrl-C stops);
- ``--screenshot OUT.png [--at SIM_SECONDS]``: render the viewer headless to a PNG in the system's
  Chromium (:mod:`sim.screenshot`; needs the ``review`` extra and Debian's ``chromium``);
- ``--summary``: print what the recording holds without a viewer: duration, ticks, the event
  log (strip breaks, fallbacks, contacts...) and the minimum clearance over time.

A recording without its footer (a run that was killed) or cut short is read as far as it goes
(:mod:`sim.recording`). Exit status: 0 done, 1 the viewer or the browser failed, 2 bad usage or
an unreadable file (one line on stderr), 130 Ctrl-C.

Example::

    python -m sim.dynamic --obstacles moving --duration 10
    python -m sim.review logs/dynamic-moving.rrd --summary
    python -m sim.review logs/dynamic-moving.rrd --screenshot docs/moving.png --at 8
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

from elastic.errors import ElasticError, InputError
from sim.browser import BrowserNotFoundError, MissingLibraryError
from sim.cli import EXIT_INTERRUPTED, EXIT_USAGE, Output, Parser
from sim.recording import open_recording, read_recording, save_blueprint
from sim.screenshot import screenshot, served_files
from sim.viewer import (
    DEFAULT_BIND,
    DEFAULT_GRPC_PORT,
    DEFAULT_WEB_PORT,
    NoDisplayError,
    WebViewer,
    open_native,
)

PROG = "python -m sim.review"


def native(path: Path) -> int:
    """The native viewer with the project's blueprint (blocks until it is closed)."""
    with open_recording(path) as rf, tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        bp = save_blueprint(rf.application_id, Path(tmp) / "review.rbl")
        return open_native([rf.readable, bp])


def serve(path: Path, at: float | None, bind: str, web_port: int, grpc_port: int) -> int:
    """``--web``: serve until Ctrl-C (0), or until the viewer exits by itself (1)."""
    with open_recording(path) as rf, tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        files = served_files(rf, at, Path(tmp), follow=False)
        with WebViewer(files, bind=bind, web_port=web_port, grpc_port=grpc_port) as server:
            print(f"web viewer: {server.url}  (bound to {server.bind}; Ctrl-C stops)", flush=True)
            if server.wait_for_interrupt():
                print("Ctrl-C received: stopping the web viewer.", flush=True)
                return 0
            print("".join(server.log)[-1500:], file=sys.stderr)
            return 1


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("recording", help="the .rrd file (e.g. logs/dynamic-moving.rrd)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--web", action="store_true", help="serve with the web viewer (default: the native one)"
    )
    mode.add_argument(
        "--screenshot", metavar="OUT.png", help="render headless to a PNG (default: no picture)"
    )
    mode.add_argument("--summary", action="store_true", help="print what the recording holds")
    p.add_argument(
        "--at",
        type=float,
        metavar="SIM_SECONDS",
        help="--web, --screenshot: show the state at this time (default: the end of the run)",
    )
    p.add_argument("--size", default="1600x900", help="--screenshot: picture size WxH")
    p.add_argument("--timeout", type=float, default=120.0, help="--screenshot: give up after (s)")
    p.add_argument("--bind", default=DEFAULT_BIND, metavar="ADDRESS", help="--web: listen on")
    p.add_argument("--web-port", type=int, default=DEFAULT_WEB_PORT, help="--web: HTTP port, 0 any")
    p.add_argument("--grpc-port", type=int, default=DEFAULT_GRPC_PORT, help="--web: gRPC port")
    return p


def _screenshot(args: argparse.Namespace, parser: argparse.ArgumentParser, say: Output) -> int:
    m = re.fullmatch(r"(\d+)x(\d+)", args.size)
    if not m:
        parser.error(f"--size must look like 1600x900, got {args.size!r}")
    shot = screenshot(
        args.recording, args.screenshot, at=args.at, width=int(m.group(1)),
        height=int(m.group(2)), timeout=args.timeout,
    )  # fmt: skip
    say(
        f"wrote {shot.path} ({shot.pixels.shape[1]}x{shot.pixels.shape[0]}; arm "
        f"{shot.arm_pixels} px, moving obstacles {shot.obstacle_pixels} px; rendered "
        f"after {shot.seconds_to_render:.1f} s, {shot.seconds_total:.1f} s in all, "
        f"{shot.captures} captures)"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (exit statuses in the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    path = Path(args.recording)
    say = Output()
    if args.at is not None and not args.screenshot and not args.web:
        parser.error("--at goes with --screenshot or --web")
    try:
        if args.summary:
            for line in read_recording(path).lines():
                say(line)
            return 0
        if args.screenshot:
            return _screenshot(args, parser, say)
        if args.web:
            return serve(path, args.at, args.bind, args.web_port, args.grpc_port)
        return native(path)
    except NoDisplayError as exc:
        return _usage(f"{exc}: use --web to open it in a browser, or --screenshot OUT.png")
    except (BrowserNotFoundError, MissingLibraryError, InputError) as exc:
        return _usage(str(exc))
    except ElasticError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1


def _usage(message: str) -> int:
    """Bad usage or an unreadable file: one line on stderr, exit status 2."""
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None
