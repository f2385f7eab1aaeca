"""The Rerun viewer, started the same way by every program of the project.

- :func:`rerun_binary`: the viewer binary that rerun-sdk ships (``rerun_cli``), not the ``rerun``
  script on PATH (a Python wrapper whose child would outlive ``terminate()``).
- :class:`WebViewer`: ``rerun --bind ADDRESS --serve-web [FILES]``, the web viewer (HTTP) and
  the gRPC proxy behind it. ``sim.dynamic --serve`` streams a live run into the proxy;
  ``sim.review --web`` and ``--screenshot`` serve recorded files. Servers bind to
  :data:`DEFAULT_BIND` (127.0.0.1) unless told otherwise (Rerun's own default is 0.0.0.0).
- :func:`open_native`: the native viewer on files, after checking that there is a display to
  open it on (:class:`NoDisplayError` otherwise); :func:`spawn_native`: the native viewer for a
  live stream (``sim.dynamic --spawn``), its server on :data:`DEFAULT_BIND` too.
"""

from __future__ import annotations

import ipaddress
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from urllib.parse import quote

from elastic.errors import ElasticError, InputError

DEFAULT_BIND = "127.0.0.1"
DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090
_ADDRESS = r"(\[[0-9a-fA-F:.]+\]|[\d.]+):(\d+)"
_GRPC_LINE = re.compile(r"gRPC connections on " + _ADDRESS)
_WEB_LINE = re.compile(r"web-viewer at http://" + _ADDRESS)
_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # colours in the viewer's log lines


class ViewerError(ElasticError):
    """The viewer could not be found or started (the message says what happened)."""


class NoDisplayError(ViewerError):
    """The native viewer was asked for on a machine without a display."""


def rerun_binary() -> str:
    """The path of the rerun viewer binary (:class:`ViewerError` if rerun-sdk ships none)."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).parent / "rerun"
        if binary.exists():
            return str(binary)
    except ImportError:
        pass
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("the rerun viewer binary was not found (pip install rerun-sdk)")
    return found


def has_display(env: Mapping[str, str] | None = None) -> bool:
    """True where a native window can open: always on macOS and Windows, elsewhere when
    ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY`` is set and not empty."""
    if sys.platform in ("darwin", "win32"):
        return True
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def open_native(files: Sequence[str | Path]) -> int:
    """Run the native viewer on ``files`` until it is closed; its exit status.

    Raises:
        NoDisplayError: no display (see :func:`has_display`).
    """
    if not has_display():
        raise NoDisplayError(
            "no display for the native viewer (neither DISPLAY nor WAYLAND_DISPLAY is set)"
        )
    return subprocess.call([rerun_binary(), *map(str, files)])


def port_in_use(host: str, port: int) -> bool:
    """Something accepts TCP connections on ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def native_command(*, bind: str = DEFAULT_BIND, grpc_port: int = DEFAULT_GRPC_PORT) -> list[str]:
    """The native viewer with a gRPC server on ``bind:grpc_port`` for an SDK to stream to."""
    return [rerun_binary(), "--bind", check_bind(bind), "--port", str(int(grpc_port)),
            "--expect-data-soon"]  # fmt: skip


def spawn_native(*, bind: str = DEFAULT_BIND, grpc_port: int = DEFAULT_GRPC_PORT) -> str:
    """Start the native viewer for a live stream (``sim.dynamic --spawn``), detached: it stays
    open after the program ends, as ``rr.spawn``'s does, but its server listens on ``bind``
    (``rr.spawn``'s listens on 0.0.0.0). A viewer already listening there is reused.

    Returns:
        the URL to stream to, ``rerun+http://HOST:PORT/proxy``.

    Raises:
        NoDisplayError: no display (see :func:`has_display`).
    """
    host = _host(check_bind(bind))
    url = f"rerun+http://{host}:{int(grpc_port)}/proxy"
    if port_in_use(host.strip("[]"), int(grpc_port)):
        return url
    if not has_display():
        raise NoDisplayError(
            "no display for the native viewer (neither DISPLAY nor WAYLAND_DISPLAY is set)"
        )
    subprocess.Popen(
        native_command(bind=bind, grpc_port=grpc_port), stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    return url


def _host(address: str) -> str:
    """How to reach a server bound to ``address`` from this machine, for a URL."""
    ip = ipaddress.ip_address(address)
    if ip.is_unspecified:
        return "127.0.0.1"
    return f"[{ip}]" if ip.version == 6 else str(ip)


def check_bind(address: str) -> str:
    """``address`` if it is an IPv4 or IPv6 address, else :class:`InputError`."""
    try:
        return str(ipaddress.ip_address(address))
    except ValueError:
        raise InputError(f"bind address must be an IP address, got {address!r}") from None


class WebViewer:
    """``rerun --bind ADDRESS --serve-web FILES...`` until :meth:`close` (a context manager).

    Args:
        files: recordings (``.rrd``) and blueprints (``.rbl``) to serve; none for a live
            stream into :attr:`proxy_url`.
        bind: the address both servers listen on.
        web_port: HTTP port of the web viewer (0: a free one).
        grpc_port: port of the gRPC proxy (0: a free one).
        timeout: seconds to wait for both servers to report their addresses.

    Attributes:
        grpc_port, web_port: the ports in use.
        proxy_url: ``rerun+http://HOST:GRPC/proxy``, where an SDK streams to.
        url: the web viewer's address, opening the proxy's recordings.
    """

    def __init__(
        self,
        files: Sequence[str | Path] = (),
        *,
        bind: str = DEFAULT_BIND,
        web_port: int = 0,
        grpc_port: int = 0,
        timeout: float = 30.0,
    ) -> None:
        self.bind = check_bind(bind)
        cmd = [rerun_binary(), "--bind", self.bind, "--serve-web",
               "--port", str(int(grpc_port)), "--web-viewer-port", str(int(web_port)),
               *map(str, files)]  # fmt: skip
        self.command = cmd
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True, errors="replace",
        )  # fmt: skip
        self.log: list[str] = []
        try:
            self.grpc_port, self.web_port = self._ports(timeout)
        except BaseException:
            self.close()
            raise
        threading.Thread(target=self._drain, daemon=True).start()
        host = _host(self.bind)
        self.proxy_url = f"rerun+http://{host}:{self.grpc_port}/proxy"
        self.url = f"http://{host}:{self.web_port}/?url={quote(self.proxy_url, safe='')}"

    def _ports(self, timeout: float) -> tuple[int, int]:
        """Read both servers' ports from the viewer's log lines."""
        grpc = web = None
        deadline = time.monotonic() + timeout
        assert self.proc.stderr is not None
        while (grpc is None or web is None) and time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            if not line:
                break
            self.log.append(line)
            if m := _GRPC_LINE.search(line):
                grpc = int(m.group(2))
            if m := _WEB_LINE.search(line):
                web = int(m.group(2))
        if grpc is None or web is None:
            last = next((line for line in reversed(self.log) if line.strip()), "no output")
            why = _ANSI.sub("", last).strip()
            raise ViewerError(f"the web viewer did not start (`rerun --serve-web ...`): {why}")
        return grpc, web

    def _drain(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            if len(self.log) < 500:
                self.log.append(line)

    @property
    def running(self) -> bool:
        """The viewer process is still alive."""
        return self.proc.poll() is None

    def wait_for_interrupt(self) -> bool:
        """Block until Ctrl-C (True) or until the viewer exits by itself (False)."""
        try:
            while self.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            return True
        return False

    def close(self) -> None:
        """Stop the viewer (terminate, then kill). Idempotent."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self) -> WebViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
