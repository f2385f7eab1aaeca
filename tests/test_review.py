"""Tests of sim.review and sim.browser: the PNG decoder against an independent encoder (all five
filters), the websocket client against a scripted server, the summary read back from a recording
with known contents, cutting a recording at a time, the missing-browser error, and end to end: a
short run served to the web viewer, rendered in headless Chromium and checked for the arm's and
the obstacles' colours in the 2D view (skipped only when no ``chromium`` is installed)."""

from __future__ import annotations

import base64
import hashlib
import shutil
import socket
import struct
import subprocess
import sys
import threading
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from bezier.paper import ARM, PARK
from sim import review, schema
from sim.browser import BrowserNotFoundError, Chromium, WebSocket, decode_png, find_chromium
from sim.record import Recorder
from sim.viewer import WebViewer

ROOT = Path(__file__).resolve().parents[1]
HAVE_CHROMIUM = any(shutil.which(n) for n in ("chromium", "chromium-browser"))
needs_chromium = pytest.mark.skipif(
    not HAVE_CHROMIUM, reason="chromium is not installed (apt-get install chromium; CI does)"
)


# ---------------------------------------------------------------------------------- png
def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def encode_png(img: np.ndarray, filters: list[int]) -> bytes:
    """A PNG written the slow, obvious way: filter each byte with the row's filter type."""
    h, w, ch = img.shape
    ctype = {1: 0, 2: 4, 3: 2, 4: 6}[ch]
    rows = img.reshape(h, w * ch).astype(int)
    raw = bytearray()
    for y in range(h):
        f = filters[y]
        raw.append(f)
        for i in range(w * ch):
            x = int(rows[y, i])
            a = int(rows[y, i - ch]) if i >= ch else 0
            b = int(rows[y - 1, i]) if y > 0 else 0
            c = int(rows[y - 1, i - ch]) if y > 0 and i >= ch else 0
            pred = [0, a, b, (a + b) // 2, _paeth(a, b, c)][f]
            raw.append((x - pred) % 256)

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack("!I", len(body)) + kind + body + struct.pack("!I", crc)

    head = struct.pack("!IIBBBBB", w, h, 8, ctype, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", head)
        + chunk(b"IDAT", zlib.compress(bytes(raw)))
        + chunk(b"IEND", b"")
    )


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_decode_png_all_filters(channels):
    rng = np.random.default_rng(channels)
    h, w = 23, 17
    img = rng.integers(0, 256, size=(h, w, channels), dtype=np.uint8)
    img[5:9] = 250  # flat rows too (small residuals)
    filters = [y % 5 for y in range(h)]  # every filter, after every other one
    out = decode_png(encode_png(img, filters))
    assert out.dtype == np.uint8 and out.shape == (h, w, channels)
    np.testing.assert_array_equal(out, img)


def test_decode_png_rejects_what_it_cannot_read():
    with pytest.raises(ValueError, match="not a PNG"):
        decode_png(b"GIF89a....")
    good = encode_png(np.zeros((2, 2, 3), dtype=np.uint8), [0, 0])
    sixteen_bit = good[:24] + bytes([16]) + good[25:]
    with pytest.raises(ValueError, match="8-bit"):
        decode_png(sixteen_bit)


# ---------------------------------------------------------------------------------- websocket
def _server(listener: socket.socket, got: list[str]) -> None:
    """Accept one client; answer the handshake; read one masked frame; send a ping, then one
    message in two fragments (text + continuation) of 70 000 bytes in all (64-bit length)."""
    conn, _ = listener.accept()
    with conn:
        data = b""
        while b"\r\n\r\n" not in data:
            data += conn.recv(4096)
        key = [
            ln.split(b": ")[1] for ln in data.split(b"\r\n") if ln.startswith(b"Sec-WebSocket-Key")
        ]
        accept = base64.b64encode(
            hashlib.sha1(key[0] + b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11").digest()
        )
        conn.sendall(
            b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            b"Sec-WebSocket-Accept: " + accept + b"\r\n\r\n"
        )
        buf = b""
        while len(buf) < 2:
            buf += conn.recv(65536)
        n = buf[1] & 0x7F
        hlen = 2 + {126: 2, 127: 8}.get(n, 0)
        while len(buf) < hlen + 4:
            buf += conn.recv(65536)
        if n == 126:
            (n,) = struct.unpack("!H", buf[2:4])
        elif n == 127:
            (n,) = struct.unpack("!Q", buf[2:10])
        assert buf[1] & 0x80, "client frames must be masked"
        while len(buf) < hlen + 4 + n:
            buf += conn.recv(65536)
        mask, payload = buf[hlen : hlen + 4], buf[hlen + 4 : hlen + 4 + n]
        got.append(bytes(p ^ mask[i % 4] for i, p in enumerate(payload)).decode())
        conn.sendall(b"\x89\x00")  # ping, empty
        part1, part2 = b"a" * 40000, b"b" * 30000
        conn.sendall(b"\x01\x7f" + struct.pack("!Q", len(part1)) + part1)  # text, not FIN
        conn.sendall(b"\x80\x7f" + struct.pack("!Q", len(part2)) + part2)  # continuation, FIN
        pong = conn.recv(16)
        got.append(f"pong {pong[0]:#x}")


def test_websocket_client_framing():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    got: list[str] = []
    thread = threading.Thread(target=_server, args=(listener, got), daemon=True)
    thread.start()
    ws = WebSocket(f"ws://127.0.0.1:{listener.getsockname()[1]}/devtools", timeout=10)
    sent = '{"id": 1, "method": "x"}' * 10  # 250 bytes: the 16-bit length form
    ws.send(sent)
    message = ws.recv()
    thread.join(10)
    ws.close()
    listener.close()
    assert message == "a" * 40000 + "b" * 30000
    assert got == [sent, "pong 0x8a"]


# ---------------------------------------------------------------------------------- summary
@dataclass
class FakeEvent:
    kind: str
    message: str
    time: float
    reason: str | None = None
    seconds: float | None = None


def known_recording(path: Path, ticks: int = 200, dt: float = 0.01) -> np.ndarray:
    """A recording with known metrics and events; returns the logged min clearances."""
    rec = rr.RecordingStream("test_review", recording_id="review")
    rec.save(path)
    rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    recorder = Recorder(rec, ARM, None, scalar_batch=37)
    t = np.arange(ticks) * dt
    clearance = 2.0 + np.cos(3.0 * t)  # minimum 1.0 at t = pi / 3
    events = {
        10: [FakeEvent("plan", "planned", 0.1)],
        50: [FakeEvent("strip_broken", "broken", 0.5), FakeEvent("fallback_planned", "f", 0.5)],
        120: [FakeEvent("hold", "holding", 1.2)],
    }
    for k in range(ticks):
        recorder.log_tick(
            k, t[k], np.array(PARK), events=events.get(k, ()),
            metrics={"min_clearance": clearance[k], "tick_ms": 0.5},
        )  # fmt: skip
    recorder.close()
    return clearance


def test_read_recording_known_contents(tmp_path):
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    s = review.read_recording(path)
    assert s.application_id == "test_review" and s.recording_id == "review"
    assert s.ticks == 200
    assert s.duration == pytest.approx(1.99, abs=1e-9)
    assert [e.kind for e in s.events] == ["plan", "strip_broken", "fallback_planned", "hold"]
    assert [e.time for e in s.events] == pytest.approx([0.1, 0.5, 0.5, 1.2])
    assert {e.level for e in s.events} == {"INFO", "WARN"}
    assert s.counts["strip_broken"] == 1 and s.counts["fallback_planned"] == 1
    np.testing.assert_allclose(s.clearance, clearance)
    np.testing.assert_allclose(s.clearance_time, np.arange(200) * 0.01, atol=1e-9)
    bins = s.clearance_bins(4)  # spans of 0.4975 s: brute-force minimum of each
    edges = np.linspace(0, 1.99, 5)
    t = np.arange(200) * 0.01
    for (t0, t1, m), lo, hi in zip(bins, edges[:-1], edges[1:], strict=True):
        sel = (t >= lo) & ((t < hi) | (hi == edges[-1]))
        assert (t0, t1) == pytest.approx((lo, hi)) and m == pytest.approx(clearance[sel].min())
    text = "\n".join(s.lines())
    assert "200 ticks" in text and "strip breaks 1" in text
    assert f"min clearance {clearance.min():.3f} at t = {t[np.argmin(clearance)]:.3f} s" in text


def test_trim_recording_keeps_static_and_cuts_time(tmp_path):
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    cut = review.trim_recording(path, 0.755, tmp_path / "cut.rrd")
    s = review.read_recording(cut)
    assert s.duration == pytest.approx(0.75) and s.ticks == 76
    np.testing.assert_allclose(s.clearance, clearance[:76])
    assert [e.kind for e in s.events] == ["plan", "strip_broken", "fallback_planned"]
    assert "/world" in s.entities  # the static y-flip survives the cut
    assert "/world" in review.read_recording(path).entities
    assert s.recording_id == "review"
    with pytest.raises(ValueError, match="finite"):
        review.trim_recording(path, float("nan"), tmp_path / "x.rrd")


def test_summary_cli_and_usage_errors(tmp_path, capsys):
    path = tmp_path / "known.rrd"
    known_recording(path)
    assert review.main([str(path), "--summary"]) == 0
    assert "event log:" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        review.main([str(tmp_path / "missing.rrd"), "--summary"])
    assert exc.value.code == 2
    assert "no recording at" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        review.main([str(path), "--at", "1"])  # --at without --screenshot / --web
    assert exc.value.code == 2


def test_missing_browser_says_how_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on this PATH
    monkeypatch.delenv("CHROMIUM", raising=False)
    with pytest.raises(BrowserNotFoundError, match="apt-get install chromium"):
        find_chromium()
    path = tmp_path / "known.rrd"
    known_recording(path, ticks=5)
    assert review.main([str(path), "--screenshot", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "apt-get install chromium" in err and not (tmp_path / "x.png").exists()


# ---------------------------------------------------------------------------------- end to end
def arm_and_obstacles(pixels: np.ndarray) -> tuple[int, int, int]:
    """Arm-coloured and moving-obstacle-coloured pixels in the left 60 % (the 2D view), and
    arm-coloured ones elsewhere."""
    w = pixels.shape[1]
    view, rest = pixels[:, : int(0.6 * w)], pixels[:, int(0.6 * w) :]
    return (
        review.color_pixels(view, schema.ARM_COLOR),
        review.color_pixels(view, schema.MOVING_COLOR),
        review.color_pixels(rest, schema.ARM_COLOR),
    )


@pytest.fixture(scope="module")
def moving_run(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("review") / "moving.rrd"
    cmd = [sys.executable, "-m", "sim.dynamic", "--obstacles", "moving", "--duration", "2",
           "--save", str(path)]  # fmt: skip
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert path.is_file(), done.stderr
    return path


@needs_chromium
def test_loading_page_fails_the_check(moving_run):
    """The colour check tells the viewer's loading page (captured at once) from a rendered one."""
    with WebViewer([moving_run]) as server, Chromium(width=1000, height=600) as page:
        page.navigate(server.url)
        pixels = decode_png(page.screenshot())
    assert pixels.shape[:2] == (600, 1000)
    arm, obstacles, _ = arm_and_obstacles(pixels)
    assert arm == 0 and obstacles == 0


@needs_chromium
def test_end_to_end_screenshot_shows_arm_and_obstacles(moving_run, tmp_path):
    out = tmp_path / "shot.png"
    shot = review.screenshot(moving_run, out, at=1.5, width=1000, height=600, timeout=100)
    pixels = decode_png(out.read_bytes())  # what was written, decoded again
    assert pixels.shape[:2] == (600, 1000)
    np.testing.assert_array_equal(pixels, shot.pixels)
    arm, obstacles, arm_elsewhere = arm_and_obstacles(pixels)
    # the two links, ~10 and ~7 units long, drawn at a few pixels per unit: well over 100 px
    assert arm >= 100, f"arm not drawn ({arm} px)"
    assert obstacles >= 50, f"moving obstacles not drawn ({obstacles} px)"
    assert arm_elsewhere < arm // 10  # the arm's colour is in the 2D view, not everywhere
    assert len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 50  # not a blank page
