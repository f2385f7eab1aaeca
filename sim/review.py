"""``python -m sim.review RECORDING.rrd``: look at a recorded run again.

- no option: open it in the native Rerun viewer with the project's blueprint
  (:func:`sim.record.default_blueprint`, saved as an ``.rbl`` beside a temporary copy);
- ``--web``: serve it with the web viewer on 127.0.0.1 and print the address (Ctrl-C stops);
- ``--screenshot OUT.png [--at SIM_SECONDS]``: render the viewer headless to a PNG through the
  web viewer in headless Chromium (Debian's ``chromium``; see :mod:`sim.browser`);
- ``--summary``: print what the recording holds without a viewer: duration, ticks, the event
  log (strip breaks, fallbacks, contacts...) and the minimum clearance over time.

How ``--at T`` works: Rerun 0.41's blueprint cannot place the time cursor and its ``#when=``
URL fragment is not read for a proxied recording, so the recording is cut at ``sim_time <= T``
(static data kept, :func:`trim_recording`) and served with a blueprint whose time panel
*follows* the newest data: the view shows the state at ``T`` and the plots up to ``T``. Without
``--at`` the whole run is shown, at its end.

When is the page rendered? The viewer draws into one WebGL canvas (software SwiftShader here,
~15-30 s to load), so readiness is judged on pictures: a capture counts as rendered when the 2D
view holds at least ``min_arm_pixels`` pixels of the arm's colour, and the screenshot is taken
once two consecutive captures are identical (the viewer has settled).

Example::

    python -m sim.dynamic --obstacles moving --duration 10 --save logs/moving.rrd
    python -m sim.review logs/moving.rrd --summary
    python -m sim.review logs/moving.rrd --screenshot docs/moving.png --at 8
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray
from rerun.chunk import Chunk, RrdReader

from elastic.errors import ElasticError, InputError
from sim.browser import BrowserError, BrowserNotFoundError, Chromium, decode_png, find_chromium
from sim.schema import ARM_COLOR, MOVING_COLOR, default_blueprint, event_kind
from sim.viewer import WebViewer
from sim.viewer import open_native as run_native_viewer

PROG = "python -m sim.review"


# ---------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class LoggedEvent:
    """One ``events`` TextLog row: sim time (s), level (``INFO``...), kind (from ``[kind]``)."""

    time: float
    level: str
    kind: str
    text: str


@dataclass
class RecordingSummary:
    """What a recording holds (times in s of ``sim_time``, clearances in length units)."""

    path: Path
    application_id: str
    recording_id: str
    duration: float = 0.0
    ticks: int = 0
    events: list[LoggedEvent] = field(default_factory=list)
    clearance_time: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    clearance: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    entities: list[str] = field(default_factory=list)

    @property
    def counts(self) -> Counter[str]:
        """Events per kind."""
        return Counter(e.kind for e in self.events)

    def clearance_bins(self, bins: int = 10) -> list[tuple[float, float, float]]:
        """``(t0, t1, min clearance)`` over ``bins`` equal spans of the run (empty ones skipped)."""
        if not len(self.clearance):
            return []
        end = max(self.duration, float(self.clearance_time.max()))
        edges = np.linspace(0.0, end if end > 0 else 1.0, bins + 1)
        which = np.clip(np.searchsorted(edges, self.clearance_time, side="right") - 1, 0, bins - 1)
        out = []
        for b in range(bins):
            sel = which == b
            if sel.any():
                out.append((float(edges[b]), float(edges[b + 1]), float(self.clearance[sel].min())))
        return out

    def lines(self, bins: int = 10, max_events: int = 40) -> list[str]:
        """The human-readable summary printed by ``--summary``."""
        c = self.counts
        out = [
            f"{self.path}: application {self.application_id}, recording {self.recording_id}",
            f"duration {self.duration:.3f} s simulated, {self.ticks} ticks, "
            f"{len(self.entities)} entities",
            f"events {len(self.events)}: strip breaks {c['strip_broken']}, fallbacks planned "
            f"{c['fallback_planned']}, failed {c['fallback_failed']}, contacts {c['contact']}, "
            f"holds {c['hold']}, evasions {c['evade']}, goals reached {c['goal_reached']}",
        ]
        if len(self.clearance):
            i = int(np.argmin(self.clearance))
            out.append(
                f"min clearance {self.clearance[i]:.3f} at t = {self.clearance_time[i]:.3f} s "
                f"(over {len(self.clearance)} samples)"
            )
            for t0, t1, m in self.clearance_bins(bins):
                bar = "#" * max(0, min(40, round(4 * m))) if math.isfinite(m) else ""
                flag = "  <- penetration" if m < 0 else ""
                out.append(f"  t {t0:7.2f} - {t1:7.2f} s  min clearance {m:8.3f} {bar}{flag}")
        else:
            out.append("min clearance: not recorded")
        if self.events:
            out.append("event log:")
            shown = self.events if len(self.events) <= max_events else self.events[:max_events]
            for e in shown:
                out.append(f"  {e.time:8.3f} s  {e.level:<5}  {e.text}")
            if len(self.events) > max_events:
                out.append(f"  ... {len(self.events) - max_events} more events")
        return out


def _seconds(column: pa.Array) -> NDArray[np.float64]:
    """A ``duration[ns]`` index column as float seconds."""
    return np.asarray(pc.cast(column, pa.int64()), dtype=np.float64) * 1e-9


def _one_per_row(column: pa.Array) -> list[Any]:
    """The first value of each row of a list column (None for an empty row)."""
    return [v[0] if v else None for v in column.to_pylist()]


def _open(path: str | Path) -> tuple[RrdReader, Any]:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no recording at {p} (expected an .rrd file written by sim.record)")
    try:
        reader = RrdReader(str(p))
        recordings = reader.recordings()
    except Exception as exc:  # rerun raises plain exceptions for a bad file
        raise InputError(f"{p} is not a readable Rerun recording: {exc}") from exc
    if not recordings:
        raise InputError(f"{p} holds no recording (only blueprints?)")
    return reader, recordings[0]


def read_recording(path: str | Path) -> RecordingSummary:
    """Read a recording's duration, ticks, events and clearance back from the ``.rrd``.

    ``duration`` is the largest ``sim_time`` of any row; ``ticks`` the number of distinct
    ``tick`` values of the ``metrics/*`` scalars (logged once per control tick).
    """
    reader, rec = _open(path)
    out = RecordingSummary(Path(path), rec.application_id, rec.recording_id)
    ticks: list[NDArray[np.int64]] = []
    clear_t: list[NDArray[np.float64]] = []
    clear_v: list[NDArray[np.float64]] = []
    entities: set[str] = set()
    for ch in reader.store().stream():
        entities.add(ch.entity_path)
        if ch.is_static or "sim_time" not in ch.timeline_names:
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        t = _seconds(rb.column("sim_time"))
        if len(t):
            out.duration = max(out.duration, float(t.max()))
        entity = ch.entity_path
        if entity.startswith("/metrics/") and "tick" in names:
            ticks.append(np.asarray(rb.column("tick"), dtype=np.int64))
        if entity == "/metrics/min_clearance" and "Scalars:scalars" in names:
            v = np.array(
                [np.nan if x is None else x for x in _one_per_row(rb.column("Scalars:scalars"))],
                dtype=float,
            )
            clear_t.append(t)
            clear_v.append(v)
        if entity == "/events" and "TextLog:text" in names:
            texts = _one_per_row(rb.column("TextLog:text"))
            levels = (
                _one_per_row(rb.column("TextLog:level"))
                if "TextLog:level" in names
                else [None] * len(texts)
            )
            for ti, text, level in zip(t, texts, levels, strict=True):
                if text is None:
                    continue
                kind = event_kind(text)
                out.events.append(LoggedEvent(float(ti), level or "INFO", kind, text))
    out.entities = sorted(e for e in entities if not e.startswith("/__"))
    if ticks:
        out.ticks = len(np.unique(np.concatenate(ticks)))
    if clear_t:
        ct, cv = np.concatenate(clear_t), np.concatenate(clear_v)
        order = np.argsort(ct, kind="stable")
        keep = np.isfinite(cv[order])
        out.clearance_time, out.clearance = ct[order][keep], cv[order][keep]
    out.events.sort(key=lambda e: e.time)
    return out


def trim_recording(path: str | Path, until: float, out: str | Path) -> Path:
    """Write the part of a recording with ``sim_time <= until`` (s) to ``out``; static data and
    rows without a ``sim_time`` are kept. Same application and recording id as the input."""
    if not math.isfinite(until) or until < 0:
        raise InputError(f"the time to cut at must be a finite number of seconds >= 0, got {until}")
    reader, rec = _open(path)
    limit = pa.scalar(round(until * 1e9), pa.duration("ns"))

    def cut(ch: Chunk) -> list[Chunk]:
        if ch.is_static or "sim_time" not in ch.timeline_names:
            return [ch]
        rb = ch.to_record_batch()
        keep = pc.less_equal(rb.column("sim_time"), limit)
        if pc.all(keep).as_py():
            return [ch]
        rb = rb.filter(keep)
        return Chunk.from_record_batch(rb) if rb.num_rows else []

    out = Path(out)
    reader.store().stream().flat_map(cut).write_rrd(
        str(out), application_id=rec.application_id, recording_id=rec.recording_id
    )
    return out


def save_blueprint(application_id: str, out: str | Path, *, follow: bool = False) -> Path:
    """The project's blueprint as an ``.rbl`` for ``application_id`` (the viewer applies a
    blueprint to recordings of the same application). ``follow``: the time panel, collapsed to
    one line, follows the newest data (the cursor rests at the end), as for a picture."""
    out = Path(out)
    default_blueprint(follow=follow).save(application_id, str(out))
    return out


# ---------------------------------------------------------------------------------- pictures
@dataclass
class Screenshot:
    """What :func:`screenshot` did: the PNG, its pixels, and how long each stage took (s)."""

    path: Path
    pixels: NDArray[np.uint8]
    arm_pixels: int
    obstacle_pixels: int
    captures: int
    seconds_to_render: float  # until the settled, rendered capture
    seconds_total: float  # including writing the file


def color_pixels(pixels: NDArray[np.uint8], rgb: Sequence[int], tol: int = 0) -> int:
    """How many pixels are within ``tol`` (per channel) of the colour ``rgb``."""
    d = np.abs(pixels[..., :3].astype(np.int16) - np.asarray(rgb[:3], dtype=np.int16))
    return int((d.max(axis=-1) <= tol).sum())


def _prepare(path: Path, at: float | None, workdir: Path) -> list[Path]:
    """The files to serve: the recording (cut at ``at``) and the following blueprint."""
    _, rec = _open(path)
    files = [path]
    if at is not None:
        files = [trim_recording(path, at, workdir / "at.rrd")]
    files.append(save_blueprint(rec.application_id, workdir / "review.rbl", follow=True))
    return files


def screenshot(
    path: str | Path,
    out: str | Path,
    *,
    at: float | None = None,
    width: int = 1600,
    height: int = 900,
    timeout: float = 120.0,
    settle: float = 1.0,
    min_arm_pixels: int = 50,
    chromium: str | None = None,
) -> Screenshot:
    """Render the recording in the web viewer in headless Chromium and write a PNG.

    Args:
        path: the ``.rrd``.
        out: the PNG to write.
        at: show the state at this ``sim_time`` (s); default: the end of the run.
        width, height: the page in pixels.
        timeout: give up (:class:`sim.browser.BrowserError`) after this many seconds.
        settle: seconds between two captures.
        min_arm_pixels: a capture counts as rendered with at least this many arm-coloured pixels.
        chromium: the browser executable (default: ``chromium`` on PATH).
    """
    t_start = time.monotonic()
    path = Path(path)
    chromium = find_chromium(chromium)  # before anything starts: no browser, no server
    if at is not None and (not math.isfinite(at) or at < 0):
        raise InputError(f"--at must be a finite number of seconds >= 0, got {at}")
    with tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        files = _prepare(path, at, Path(tmp))
        with WebViewer(files) as server, Chromium(chromium, width=width, height=height) as page:
            page.navigate(server.url)
            previous: bytes | None = None
            captures, arm, rendered_at = 0, 0, None
            while True:
                time.sleep(settle)
                png = page.screenshot()
                captures += 1
                if png == previous:  # settled: decode only now (a decode costs ~1 s)
                    pixels = decode_png(png)
                    arm = color_pixels(pixels, ARM_COLOR)
                    if arm >= min_arm_pixels:
                        rendered_at = time.monotonic()
                        break
                previous = png
                if time.monotonic() - t_start > timeout:
                    raise BrowserError(
                        f"the viewer did not render {path} within {timeout:.0f} s ({captures} "
                        f"captures; the last settled one had {arm} arm-coloured pixels, fewer "
                        f"than {min_arm_pixels}: still loading, or a blank page)"
                    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(png)
    now = time.monotonic()
    return Screenshot(
        out, pixels, arm, color_pixels(pixels, MOVING_COLOR), captures,
        rendered_at - t_start, now - t_start,
    )  # fmt: skip


def open_native(path: Path) -> int:
    """The native viewer with the project's blueprint (blocks until it is closed)."""
    _, rec = _open(path)
    with tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        bp = save_blueprint(rec.application_id, Path(tmp) / "review.rbl")
        return run_native_viewer([path, bp])


def serve(path: Path, at: float | None, web_port: int, grpc_port: int) -> int:
    """``--web``: serve until Ctrl-C."""
    with tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        _, rec = _open(path)
        files = [path] if at is None else [trim_recording(path, at, Path(tmp) / "at.rrd")]
        files.append(save_blueprint(rec.application_id, Path(tmp) / "review.rbl"))
        with WebViewer(files, web_port=web_port, grpc_port=grpc_port) as server:
            print(f"web viewer: {server.url}  (bound to 127.0.0.1; Ctrl-C stops)", flush=True)
            try:
                while server.proc.poll() is None:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                print("Ctrl-C received: stopping the web viewer.", flush=True)
                return 0
            print("".join(server.log)[-1500:], file=sys.stderr)
            return 1


# ---------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("recording", help="the .rrd file (e.g. logs/dynamic.rrd)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--web", action="store_true", help="serve with the web viewer on 127.0.0.1")
    mode.add_argument("--screenshot", metavar="OUT.png", help="render headless to a PNG")
    mode.add_argument("--summary", action="store_true", help="print what the recording holds")
    p.add_argument("--at", type=float, metavar="SIM_SECONDS", help="show the state at this time")
    p.add_argument("--size", default="1600x900", help="screenshot size WxH (default 1600x900)")
    p.add_argument("--timeout", type=float, default=120.0, help="screenshot timeout (s)")
    p.add_argument("--web-port", type=int, default=9090, help="--web: HTTP port (0: any)")
    p.add_argument("--grpc-port", type=int, default=9876, help="--web: gRPC port (0: any)")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    path = Path(args.recording)
    try:
        if args.at is not None and not args.screenshot and not args.web:
            parser.error("--at goes with --screenshot or --web")
        if args.summary:
            for line in read_recording(path).lines():
                print(line)
            return 0
        if args.screenshot:
            m = re.fullmatch(r"(\d+)x(\d+)", args.size)
            if not m:
                parser.error(f"--size must look like 1600x900, got {args.size!r}")
            shot = screenshot(
                path, args.screenshot, at=args.at, width=int(m.group(1)),
                height=int(m.group(2)), timeout=args.timeout,
            )  # fmt: skip
            print(
                f"wrote {shot.path} ({shot.pixels.shape[1]}x{shot.pixels.shape[0]}; arm "
                f"{shot.arm_pixels} px, moving obstacles {shot.obstacle_pixels} px; rendered "
                f"after {shot.seconds_to_render:.1f} s, {shot.seconds_total:.1f} s in all, "
                f"{shot.captures} captures)"
            )
            return 0
        if args.web:
            return serve(path, args.at, args.web_port, args.grpc_port)
        return open_native(path)
    except BrowserNotFoundError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except InputError as exc:
        parser.error(str(exc))
    except ElasticError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
