"""Headless Chromium driven over the DevTools protocol, with the Python standard library only.

Three small pieces, used by :mod:`sim.review` to render the Rerun web viewer to a PNG:

- :class:`WebSocket`: an RFC 6455 client (text frames out, masked; text/binary/continuation,
  ping and close in) over a plain ``socket``: all the DevTools protocol needs.
- :class:`Chromium`: starts Debian's ``chromium`` headless with a fresh profile and
  ``--remote-debugging-port=0`` (the port is read from its stderr line ``DevTools listening on
  ws://...``), opens one page (a flattened ``Target.attachToTarget`` session) and offers
  :meth:`~Chromium.navigate`, :meth:`~Chromium.evaluate` and :meth:`~Chromium.screenshot`.
- :func:`decode_png`: PNG bytes (8-bit gray/RGB/RGBA, not interlaced, as Chromium writes
  them) -> ``(H, W, C)`` uint8 pixels, with the five filters of the PNG specification
  (ISO/IEC 15948, section 9), so pictures can be checked without an imaging library.

No browser is ever downloaded: a missing ``chromium`` raises :class:`BrowserNotFoundError`,
whose message says how to install it.
"""

from __future__ import annotations

import base64
import json
import os
import re
import select
import shutil
import socket
import struct
import subprocess
import tempfile
import threading
import time
import zlib
from collections.abc import Sequence
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import NDArray

from elastic.errors import ElasticError, InputError

INSTALL_HINT = "install it with `sudo apt-get install chromium` (Debian/Ubuntu package `chromium`)"
EXECUTABLES = ("chromium", "chromium-browser")

#: Flags that render the Rerun web viewer headless here: software WebGL (SwiftShader), no GPU,
#: no network services besides the page itself.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--mute-audio",
    "--hide-scrollbars",
)


class BrowserError(ElasticError):
    """Chromium could not be started or driven (the message says what happened)."""


class BrowserNotFoundError(BrowserError):
    """No Chromium executable on PATH (the message says how to install one)."""


def find_chromium(executable: str | None = None) -> str:
    """The Chromium executable: ``executable`` if given, else ``$CHROMIUM``, else the first
    of :data:`EXECUTABLES` on PATH; :class:`BrowserNotFoundError` if there is none."""
    names = [executable] if executable else [os.environ.get("CHROMIUM", ""), *EXECUTABLES]
    for name in names:
        if name:
            found = shutil.which(name)
            if found:
                return found
    tried = ", ".join(n for n in names if n)
    raise BrowserNotFoundError(f"no Chromium browser found (tried {tried}); {INSTALL_HINT}")


# ---------------------------------------------------------------------------------- websocket
class WebSocket:
    """A minimal RFC 6455 websocket client (no extensions, no TLS: ``ws://`` only).

    Frames sent are single masked text frames; frames received may be fragmented; pings are
    answered. ``recv`` returns one whole message as text.
    """

    def __init__(self, url: str, timeout: float = 30.0) -> None:
        parts = urlsplit(url)
        if parts.scheme != "ws" or not parts.hostname or not parts.port:
            raise InputError(f"expected a ws://host:port/path URL, got {url!r}")
        self.sock = socket.create_connection((parts.hostname, parts.port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET {parts.path or '/'} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        self.sock.sendall(request.encode())
        self._buf = b""
        while b"\r\n\r\n" not in self._buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise BrowserError(f"websocket handshake with {url} closed early")
            self._buf += chunk
        head, self._buf = self._buf.split(b"\r\n\r\n", 1)
        if not head.startswith(b"HTTP/1.1 101"):
            raise BrowserError(f"websocket handshake with {url} refused: {head[:200]!r}")
        self._lock = threading.Lock()

    def _read(self, n: int) -> bytes:
        while len(self._buf) < n:
            chunk = self.sock.recv(max(65536, n - len(self._buf)))
            if not chunk:
                raise BrowserError("websocket closed by the browser")
            self._buf += chunk
        out, self._buf = self._buf[:n], self._buf[n:]
        return out

    def _send_frame(self, opcode: int, payload: bytes) -> None:
        n = len(payload)
        if n < 126:
            head = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
        elif n < 1 << 16:
            head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
        mask = os.urandom(4)
        m = np.frombuffer(payload, dtype=np.uint8) ^ np.resize(np.frombuffer(mask, np.uint8), n)
        with self._lock:
            self.sock.sendall(head + mask + m.tobytes())

    def send(self, text: str) -> None:
        self._send_frame(0x1, text.encode())

    def pending(self) -> bool:
        """True when bytes are waiting (buffered or on the socket)."""
        return bool(self._buf) or bool(select.select([self.sock], [], [], 0)[0])

    def recv(self) -> str:
        parts: list[bytes] = []
        while True:
            b0, b1 = self._read(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                (n,) = struct.unpack("!H", self._read(2))
            elif n == 127:
                (n,) = struct.unpack("!Q", self._read(8))
            mask = self._read(4) if b1 & 0x80 else None
            payload = self._read(n)
            if mask is not None:
                arr = np.frombuffer(payload, np.uint8) ^ np.resize(np.frombuffer(mask, np.uint8), n)
                payload = arr.tobytes()
            if opcode == 0x9:  # ping
                self._send_frame(0xA, payload)
                continue
            if opcode == 0xA:  # pong
                continue
            if opcode == 0x8:
                raise BrowserError("websocket closed by the browser")
            parts.append(payload)
            if b0 & 0x80:  # FIN
                return b"".join(parts).decode("utf-8", errors="replace")

    def close(self) -> None:
        try:
            self._send_frame(0x8, struct.pack("!H", 1000))
        except OSError:
            pass
        self.sock.close()


# ---------------------------------------------------------------------------------- chromium
class Chromium:
    """One headless Chromium with one page, driven over the DevTools protocol.

    Args:
        executable: the browser (default: :func:`find_chromium`).
        width, height: the page's viewport in CSS pixels (device scale factor 1).
        timeout: seconds to wait for the browser to start and for each DevTools reply.
        flags: extra command-line flags.

    Use as a context manager; :meth:`close` ends the browser and removes its profile.
    """

    def __init__(
        self,
        executable: str | None = None,
        *,
        width: int = 1600,
        height: int = 900,
        timeout: float = 30.0,
        flags: Sequence[str] = (),
    ) -> None:
        for name, v in (("width", width), ("height", height)):
            if int(v) != v or not 64 <= v <= 8192:
                raise InputError(f"{name} must be an integer pixel count in [64, 8192], got {v!r}")
        self.executable = find_chromium(executable)
        self.timeout = float(timeout)
        self._profile = tempfile.mkdtemp(prefix="sim-review-chromium-")
        cmd = [
            self.executable,
            *CHROMIUM_FLAGS,
            *flags,
            f"--user-data-dir={self._profile}",
            "--remote-debugging-port=0",
            f"--window-size={int(width)},{int(height)}",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        self._stderr: list[str] = []
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        self.ws: WebSocket | None = None
        self.session: str | None = None
        try:
            self.ws = WebSocket(self._devtools_url(), timeout=self.timeout)
            target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self.session = self.call(
                "Target.attachToTarget", {"targetId": target, "flatten": True}
            )["sessionId"]
            self.call(
                "Emulation.setDeviceMetricsOverride",
                {"width": int(width), "height": int(height), "deviceScaleFactor": 1,
                 "mobile": False},
            )  # fmt: skip
            self.call("Page.enable")
        except BaseException:
            self.close()
            raise

    def _devtools_url(self) -> str:
        assert self.proc.stderr is not None
        deadline = time.monotonic() + self.timeout
        fd = self.proc.stderr
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                rest = fd.read().decode(errors="replace")
                raise BrowserError(
                    f"{self.executable} exited with {self.proc.returncode} before DevTools "
                    f"started: {''.join(self._stderr)[-2000:]}{rest[-2000:]}"
                )
            ready, _, _ = select.select([fd], [], [], 0.2)
            if not ready:
                continue
            line = fd.readline().decode(errors="replace")
            self._stderr.append(line)
            m = re.search(r"DevTools listening on (ws://\S+)", line)
            if m:
                threading.Thread(target=self._drain_stderr, daemon=True).start()
                return m.group(1)
        raise BrowserError(f"{self.executable} printed no DevTools address in {self.timeout} s")

    def _drain_stderr(self) -> None:
        assert self.proc.stderr is not None
        for raw in self.proc.stderr:
            if len(self._stderr) < 500:
                self._stderr.append(raw.decode(errors="replace"))

    @property
    def log(self) -> str:
        """What the browser printed on stderr (the first 500 lines)."""
        return "".join(self._stderr)

    def call(self, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """Send one DevTools command (to the page once attached) and return its result."""
        if self.ws is None:
            raise BrowserError("the browser is closed")
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if self.session is not None:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method} failed: {reply['error']}")
                return dict(reply.get("result", {}))
            if "method" in reply and len(self._events) < 1000:
                self._events.append(reply)
        raise BrowserError(f"no reply to {method} within {self.timeout} s")

    def wait_event(self, method: str, timeout: float | None = None) -> dict[str, Any]:
        """The next DevTools event ``method`` of the page (already received ones first)."""
        for i, ev in enumerate(self._events):
            if ev.get("method") == method:
                return dict(self._events.pop(i).get("params", {}))
        if self.ws is None:
            raise BrowserError("the browser is closed")
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while time.monotonic() < deadline:
            if not self.ws.pending():
                time.sleep(0.02)
                continue
            msg = json.loads(self.ws.recv())
            if msg.get("method") == method:
                return dict(msg.get("params", {}))
            if "method" in msg and len(self._events) < 1000:
                self._events.append(msg)
        raise BrowserError(f"no {method} event within {timeout or self.timeout} s")

    def navigate(self, url: str) -> None:
        """Open ``url`` in the page; returns after its load event (scripts may still run)."""
        self._events.clear()
        result = self.call("Page.navigate", {"url": url})
        if result.get("errorText"):
            raise BrowserError(f"could not open {url}: {result['errorText']}")
        self.wait_event("Page.loadEventFired")

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises are awaited)."""
        result = self.call(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": True},
        )
        if "exceptionDetails" in result:
            raise BrowserError(f"JavaScript error: {result['exceptionDetails']}")
        return result.get("result", {}).get("value")

    def screenshot(self) -> bytes:
        """The page's viewport as PNG bytes."""
        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        return base64.b64decode(data)

    def close(self) -> None:
        """End the browser (terminate, then kill) and delete its profile. Idempotent."""
        if self.ws is not None:
            try:
                self.session = None
                self.ws.send(json.dumps({"id": self._next_id + 1, "method": "Browser.close"}))
            except OSError:
                pass
            self.ws.close()
            self.ws = None
        if self.proc.poll() is None:
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------- png
_CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}  # PNG colour type -> samples per pixel (8-bit only)


def decode_png(data: bytes) -> NDArray[np.uint8]:
    """Pixels ``(H, W, C)`` uint8 of an 8-bit, non-interlaced gray/RGB/RGBA PNG.

    Reconstruction per scanline (PNG spec, section 9.2), with ``a`` the byte one pixel to the
    left, ``b`` the byte above, ``c`` the byte above-left: None x; Sub x + a; Up x + b;
    Average x + floor((a + b) / 2); Paeth x + the one of a, b, c nearest to p = a + b - c.
    """
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise InputError("not a PNG file (bad signature)")
    pos, idat, header = 8, [], None
    while pos + 8 <= len(data):
        (n,) = struct.unpack("!I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            header = struct.unpack("!IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise InputError("PNG without an IHDR chunk")
    w, h, depth, ctype, _, _, interlace = header
    if depth != 8 or ctype not in _CHANNELS or interlace:
        raise InputError(
            f"only 8-bit, non-interlaced gray/RGB/RGBA PNGs are supported (got depth {depth}, "
            f"colour type {ctype}, interlace {interlace})"
        )
    ch = _CHANNELS[ctype]
    stride = w * ch
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), dtype=np.uint8)
    if raw.size != h * (stride + 1):
        raise InputError(f"PNG data has {raw.size} bytes, expected {h * (stride + 1)}")
    rows = raw.reshape(h, stride + 1)
    filters = rows[:, 0].astype(np.int64)
    if filters.max(initial=0) > 4:
        raise InputError(f"PNG has an unknown filter type {filters.max()} (valid: 0-4)")
    return _unfilter(filters, rows[:, 1:].reshape(h, w, ch))


def _unfilter(filters: NDArray[np.int64], x: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Reconstruct all rows at once, one anti-diagonal ``y + x = d`` of pixels per step: a pixel
    needs only its left, upper and upper-left neighbours, all on earlier diagonals, so each step
    is vectorised (``H + W - 1`` steps instead of a Python loop over every pixel)."""
    h, w, ch = x.shape
    rec = np.zeros((h + 1, w + 1, ch), dtype=np.int16)  # zero row above, zero column left
    xs16 = x.astype(np.int16)
    for d in range(h + w - 1):
        y = np.arange(max(0, d - w + 1), min(h, d + 1))
        i = d - y
        a, b, c = rec[y + 1, i], rec[y, i + 1], rec[y, i]
        f = filters[y][:, None]
        p = a + b - c
        pa, pb, pc = np.abs(p - a), np.abs(p - b), np.abs(p - c)
        paeth = np.where((pa <= pb) & (pa <= pc), a, np.where(pb <= pc, b, c))
        pred = np.select([f == 1, f == 2, f == 3, f == 4], [a, b, (a + b) >> 1, paeth], 0)
        rec[y + 1, i + 1] = (xs16[y, i] + pred) & 255
    return rec[1:, 1:].astype(np.uint8)
