"""Where a run's recording goes, chosen on the command line: a file, a viewer, both or nothing.

:func:`add_recording_args` adds ``--save PATH --spawn --connect [URL] --serve --bind ADDRESS
--no-record`` to a parser (like ``rr.script_add_args``, but the default, with no viewer asked,
is saving to a file); :func:`open_sinks` checks them (before anything runs: a path that cannot
be written, a URL that is not a Rerun one) and returns the :class:`Sinks`: the recorder, the
file and the web viewer. Nothing here prints: the program says where to look.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import rerun as rr

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from sim.record import Recorder
from sim.schema import default_blueprint
from sim.viewer import (
    DEFAULT_BIND,
    DEFAULT_GRPC_PORT,
    DEFAULT_WEB_PORT,
    WebViewer,
    check_bind,
    spawn_native,
)

DEFAULT_CONNECT = f"rerun+http://127.0.0.1:{DEFAULT_GRPC_PORT}/proxy"
URL_SCHEMES = ("rerun", "rerun+http", "rerun+https")


def add_recording_args(parser: argparse.ArgumentParser, default_save: str) -> None:
    """Add the recording options; ``default_save`` is the file written when no viewer is asked
    for (shown in ``--help``)."""
    g = parser.add_argument_group("recording (Rerun)")
    g.add_argument(
        "--save",
        metavar="PATH",
        help=f"save to this .rrd (default without a viewer: {default_save}; with one: no file)",
    )
    viewer = g.add_mutually_exclusive_group()
    viewer.add_argument(
        "--spawn",
        action="store_true",
        help=f"open a native Rerun viewer (gRPC {DEFAULT_GRPC_PORT}); default: off",
    )
    viewer.add_argument(
        "--connect",
        nargs="?",
        const="",
        metavar="URL",
        default=None,
        help=f"stream to a running viewer (default: off; URL default {DEFAULT_CONNECT})",
    )
    viewer.add_argument(
        "--serve",
        action="store_true",
        help=f"host a web viewer on port {DEFAULT_WEB_PORT} (gRPC {DEFAULT_GRPC_PORT}); "
        "default: off",
    )
    g.add_argument(
        "--bind",
        default=DEFAULT_BIND,
        metavar="ADDRESS",
        help=f"--serve, --spawn: the address to listen on (default: {DEFAULT_BIND}, this machine "
        "only)",
    )
    g.add_argument("--no-record", action="store_true", help="record nothing (default: off)")


def wants_viewer(args: argparse.Namespace) -> bool:
    """A viewer was asked for (``--spawn``, ``--connect`` or ``--serve``)."""
    return bool(args.spawn or args.connect is not None or args.serve)


def check_writable(path: str | Path, flag: str) -> Path:
    """``path`` as a Path once it is known that a file can be written there (its folder is
    created); :class:`InputError` naming ``flag`` otherwise. Nothing is left behind."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{flag} {p} is a directory, not a file")
    for folder in p.parents:
        if folder.exists():
            if not folder.is_dir():
                raise InputError(f"{flag} {p} cannot be written: {folder} is a file, not a folder")
            break
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        existed = p.exists()
        with p.open("ab"):
            pass
        if not existed:
            p.unlink()
    except OSError as exc:
        raise InputError(f"{flag} {p} cannot be written: {exc.strerror or exc}") from None
    return p


def check_url(url: str) -> str:
    """``url`` if it is a Rerun gRPC address (``rerun+http://HOST:PORT/proxy`` and the like),
    else :class:`InputError`."""
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in URL_SCHEMES or not parts.hostname or port is None:
        raise InputError(
            f"--connect needs a Rerun URL like {DEFAULT_CONNECT} (scheme "
            f"{', '.join(s + '://' for s in URL_SCHEMES)}, a host and a port), got {url!r}"
        )
    return url


@dataclass
class Sinks:
    """A run's recorder and what it writes to.

    Attributes:
        recorder: the recorder (disabled with ``--no-record``).
        path: the ``.rrd`` being written, or None.
        viewer: the web viewer started by ``--serve``, or None.
    """

    recorder: Recorder
    path: Path | None = None
    viewer: WebViewer | None = None

    @property
    def web_url(self) -> str | None:
        """The web viewer's address (``--serve``), or None."""
        return None if self.viewer is None else self.viewer.url

    def close(self) -> None:
        """Close the recorder (the file gets its footer), then stop the web viewer."""
        try:
            self.recorder.close()
        finally:
            if self.viewer is not None:
                self.viewer.close()


FILE_BATCHES = {"batch_frames": 60, "scalar_batch": 400}
"""Recorder batch sizes when only a file is written: 2 s of geometry at 30 Hz, 4 s of scalars at
100 Hz per ``send_columns`` call (a call costs about as much as its rows: a quarter as many calls
cost about a third of the time). A live viewer keeps the Recorder's defaults (0.5 s, 1 s)."""


def open_sinks(
    args: argparse.Namespace,
    arm: PlanarArm,
    *,
    name: str,
    default_save: str | Path,
    **recorder_kwargs: Any,
) -> Sinks:
    """The sinks chosen by :func:`add_recording_args`' options.

    Args:
        args: the parsed options.
        arm: the arm to record.
        name: the application id is ``elastic_<name>``.
        default_save: the file written when neither ``--save`` nor a viewer is given.
        **recorder_kwargs: passed to :class:`Recorder`.

    Raises:
        InputError: a ``--save`` path that cannot be written, a bad ``--connect`` URL or
            ``--bind`` address.
        ViewerError: ``--serve`` could not start the web viewer; NoDisplayError: ``--spawn``
            without a display.
    """
    if args.no_record:
        return Sinks(Recorder(None, arm, **recorder_kwargs))
    path = args.save
    if path is None and not wants_viewer(args):
        path = default_save
    if not wants_viewer(args):  # nobody watches live: fewer, larger batches (each send costs)
        recorder_kwargs = {**FILE_BATCHES, **recorder_kwargs}
    file = None if path is None else check_writable(path, "--save")
    connect = None if args.connect is None else check_url(args.connect or DEFAULT_CONNECT)
    bind = check_bind(args.bind)
    rec = rr.RecordingStream(f"elastic_{name}", send_properties=True)
    sinks: list[rr.FileSink | rr.GrpcSink] = [] if file is None else [rr.FileSink(str(file))]
    viewer = None
    if args.spawn:
        connect = spawn_native(bind=bind, grpc_port=DEFAULT_GRPC_PORT)
    elif args.serve:
        viewer = WebViewer(bind=bind, web_port=DEFAULT_WEB_PORT, grpc_port=DEFAULT_GRPC_PORT)
        connect = viewer.proxy_url
    try:
        if connect is not None:
            sinks.append(rr.GrpcSink(connect))
        rec.set_sinks(*sinks, default_blueprint=default_blueprint())
    except RuntimeError as exc:  # rerun's own check of the URL or the file
        if viewer is not None:
            viewer.close()
        raise InputError(f"cannot record to {connect or file}: {exc}") from None
    return Sinks(Recorder(rec, arm, **recorder_kwargs), file, viewer)
