"""A picture of a recording: the web viewer rendered in headless Chromium, written as a PNG.

How ``at=T`` works: Rerun 0.41's blueprint cannot place the time cursor and its ``#when=`` URL
fragment is not read for a proxied recording, so the recording is cut at ``sim_time <= T``
(static data kept, :func:`sim.recording.trim_recording`) and served with a blueprint whose time
panel *follows* the newest data: the view shows the state at ``T`` and the plots up to ``T``.
Without ``at`` the whole run is shown, at its end.

When is the page rendered? The viewer draws into one WebGL canvas (software SwiftShader here,
~15-30 s to load), so readiness is judged on pictures: a capture counts as rendered when the 2D
view holds at least ``min_arm_pixels`` pixels of the arm's colour, and the screenshot is taken
once two consecutive captures are identical (the viewer has settled).
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError
from sim.browser import (
    BrowserError,
    Chromium,
    decode_png,
    find_chromium,
    pillow_library,
    websocket_library,
)
from sim.recording import RecordingFile, open_recording, save_blueprint, trim_recording
from sim.schema import ARM_COLOR, MOVING_COLOR
from sim.viewer import WebViewer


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


def served_files(rf: RecordingFile, at: float | None, workdir: Path, *, follow: bool) -> list[Path]:
    """What to serve for ``rf``: the recording (cut at ``at``) and the project's blueprint."""
    files = [rf.readable if at is None else trim_recording(rf.readable, at, workdir / "at.rrd")]
    files.append(save_blueprint(rf.application_id, workdir / "review.rbl", follow=follow))
    return files


def _settled_capture(
    page: Chromium, path: Path, t_start: float, timeout: float, settle: float, min_arm: int
) -> tuple[bytes, NDArray[np.uint8], int]:
    """Capture until two captures in a row are identical and show the arm; the PNG, its pixels
    and the number of captures."""
    previous: bytes | None = None
    captures, arm = 0, 0
    while True:
        time.sleep(settle)
        png = page.screenshot()
        captures += 1
        if png == previous:  # settled: decode only now
            pixels = decode_png(png)
            arm = color_pixels(pixels, ARM_COLOR)
            if arm >= min_arm:
                return png, pixels, captures
        previous = png
        if time.monotonic() - t_start > timeout:
            raise BrowserError(
                f"the viewer did not render {path} within {timeout:.0f} s ({captures} "
                f"captures; the last settled one had {arm} arm-coloured pixels, fewer "
                f"than {min_arm}: still loading, or a blank page)"
            )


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

    Raises:
        MissingLibraryError, BrowserNotFoundError: before anything starts.
        InputError: a bad ``at`` or recording.
        BrowserError: the page did not render in time.
    """
    t_start = time.monotonic()
    websocket_library()  # before anything starts: no library, no browser, no server
    pillow_library()
    chromium = find_chromium(chromium)
    if at is not None and (not math.isfinite(at) or at < 0):
        raise InputError(f"--at must be a finite number of seconds >= 0, got {at}")
    with open_recording(path) as rf, tempfile.TemporaryDirectory(prefix="sim-review-") as tmp:
        files = served_files(rf, at, Path(tmp), follow=True)
        with WebViewer(files) as server, Chromium(chromium, width=width, height=height) as page:
            page.navigate(server.url)
            png, pixels, captures = _settled_capture(
                page, Path(path), t_start, timeout, settle, min_arm_pixels
            )
            rendered_at = time.monotonic()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(png)
    now = time.monotonic()
    arm, obstacles = color_pixels(pixels, ARM_COLOR), color_pixels(pixels, MOVING_COLOR)
    return Screenshot(out, pixels, arm, obstacles, captures, rendered_at - t_start, now - t_start)
