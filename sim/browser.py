"""Headless Chromium driven over the DevTools protocol, to render the Rerun web viewer to a PNG.

- :class:`Chromium`: starts the system's Chromium (Debian's ``chromium``) headless with a fresh
  profile and ``--remote-debugging-port=0`` (the port is read from its stderr line ``DevTools
  listening on ws://...``), opens one page (a flattened ``Target.attachToTarget`` session) over
  a WebSocket (the ``websocket-client`` library, the ``review`` extra) and offers
  :meth:`~Chromium.navigate`, :meth:`~Chromium.evaluate` and :meth:`~Chromium.screenshot`.
- :func:`decode_png`: PNG bytes -> ``(H, W, C)`` uint8 pixels, with Pillow (imported when first
  needed, :func:`pillow_library`): the screenshot counts the arm's pixels to know when the viewer
  has rendered. Pillow is not declared by this project for the runtime: rerun-sdk, a core
  dependency, requires it, so every install that can record can decode; the ``test`` extra
  names it because the tests read PNGs with it directly.

No browser is ever downloaded: a missing ``chromium`` raises :class:`BrowserNotFoundError`, and a
missing ``websocket-client`` or Pillow :class:`MissingLibraryError`, each saying what to install.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import select
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from elastic.errors import ElasticError, InputError

if TYPE_CHECKING:
    import websocket

INSTALL_HINT = "install it with `sudo apt-get install chromium` (Debian/Ubuntu package `chromium`)"
LIBRARY_HINT = "pip install 'elastic-strips[review]' (or: pip install websocket-client)"
PILLOW_HINT = "pip install 'pillow>=10' (rerun-sdk requires it: reinstall rerun-sdk)"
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


class MissingLibraryError(BrowserError):
    """The WebSocket library or Pillow is not installed (the message says how to install it)."""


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


def websocket_library() -> ModuleType:
    """The ``websocket`` module of websocket-client; :class:`MissingLibraryError` without it."""
    try:
        import websocket
    except ImportError:
        raise MissingLibraryError(
            f"rendering in Chromium needs the websocket-client library: {LIBRARY_HINT}"
        ) from None
    return websocket


def pillow_library() -> ModuleType:
    """Pillow's ``PIL.Image`` module; :class:`MissingLibraryError` without Pillow."""
    try:
        from PIL import Image
    except ImportError:
        raise MissingLibraryError(
            f"reading the viewer's screenshots needs the Pillow library: {PILLOW_HINT}"
        ) from None
    return Image


def decode_png(data: bytes) -> NDArray[np.uint8]:
    """Pixels ``(H, W, C)`` uint8 of an 8-bit gray (C = 1), RGB (3) or RGBA (4) PNG; a palette
    PNG is expanded to RGB (RGBA with a transparent entry).

    Raises:
        InputError: not a PNG, or not 8 bits per sample.
        MissingLibraryError: Pillow is not installed.
    """
    image = pillow_library()
    try:
        img = image.open(io.BytesIO(data))
    except image.UnidentifiedImageError:
        raise InputError("not a PNG file (no image Pillow can identify)") from None
    if img.format != "PNG":
        raise InputError(f"not a PNG file (a {img.format} image)")
    if img.mode not in ("L", "RGB", "RGBA", "P"):
        raise InputError(f"only 8-bit gray/RGB/RGBA PNGs are supported, got mode {img.mode}")
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    try:
        pixels = np.asarray(img, dtype=np.uint8)
    except (OSError, ValueError) as exc:
        raise InputError(f"unreadable PNG data: {exc}") from None
    return pixels.reshape(*pixels.shape[:2], -1)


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
        self._ws_lib = websocket_library()
        self.executable = find_chromium(executable)
        self.timeout = float(timeout)
        self._profile = tempfile.mkdtemp(prefix="sim-review-chromium-")
        cmd = [self.executable, *CHROMIUM_FLAGS, *flags, f"--user-data-dir={self._profile}",
               "--remote-debugging-port=0", f"--window-size={int(width)},{int(height)}",
               "about:blank"]  # fmt: skip
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        self._stderr: list[str] = []
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        self.ws: websocket.WebSocket | None = None
        self.session: str | None = None
        try:
            self._attach(int(width), int(height))
        except BaseException:
            self.close()
            raise

    def _attach(self, width: int, height: int) -> None:
        """Connect to the browser and attach to a new page of ``width`` x ``height``."""
        # Chromium refuses DevTools connections that send an Origin header it does not know.
        self.ws = self._ws_lib.create_connection(
            self._devtools_url(), timeout=self.timeout, suppress_origin=True
        )
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        attached = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})
        self.session = attached["sessionId"]
        metrics = {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}
        self.call("Emulation.setDeviceMetricsOverride", metrics)
        self.call("Page.enable")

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

    def _receive(self, deadline: float) -> dict[str, Any] | None:
        """The next DevTools message, or None when ``deadline`` (monotonic s) has passed."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        if self.ws is None:
            raise BrowserError("the browser is closed")
        self.ws.settimeout(remaining)
        try:
            raw = self.ws.recv()
        except self._ws_lib.WebSocketTimeoutException:
            return None
        except (self._ws_lib.WebSocketException, OSError) as exc:
            raise BrowserError(f"the DevTools connection failed: {exc}") from None
        return dict(json.loads(raw))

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
        while (reply := self._receive(deadline)) is not None:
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
        wait = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        while (msg := self._receive(deadline)) is not None:
            if msg.get("method") == method:
                return dict(msg.get("params", {}))
            if "method" in msg and len(self._events) < 1000:
                self._events.append(msg)
        raise BrowserError(f"no {method} event within {wait} s")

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
            except (self._ws_lib.WebSocketException, OSError):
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
