"""Tests of sim.viewer, the one launcher of the Rerun viewer: the web viewer listens on 127.0.0.1
unless told otherwise (checked in the kernel's socket table), addresses are validated, and the
native viewer is refused without a display."""

from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest

from elastic.errors import InputError
from sim import viewer
from sim.viewer import NoDisplayError, WebViewer, check_bind, has_display


def listening_addresses(port: int) -> set[str]:
    """The local IPv4 addresses with a socket listening on ``port`` (``/proc/net/tcp``)."""
    out = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, _, state = line.split()[1:4]
        addr, p = local.split(":")
        if state == "0A" and int(p, 16) == port:  # 0A: LISTEN
            out.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux's /proc/net/tcp")
def test_web_viewer_binds_to_loopback_by_default():
    with WebViewer() as server:
        assert server.running
        for port in (server.web_port, server.grpc_port):
            assert listening_addresses(port) == {"127.0.0.1"}
        assert server.url.startswith(f"http://127.0.0.1:{server.web_port}/?url=")
        assert server.proxy_url == f"rerun+http://127.0.0.1:{server.grpc_port}/proxy"
        with socket.create_connection(("127.0.0.1", server.web_port), timeout=5):
            pass
    assert not server.running


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux's /proc/net/tcp")
def test_web_viewer_binds_where_told():
    with WebViewer(bind="0.0.0.0") as server:
        assert listening_addresses(server.web_port) == {"0.0.0.0"}
        assert server.proxy_url.startswith("rerun+http://127.0.0.1:")  # reachable from here


def test_bind_addresses_are_ip_addresses():
    assert check_bind("127.0.0.1") == "127.0.0.1" and check_bind("::1") == "::1"
    for bad in ("localhost", "", "127.0.0.1:80", "999.1.1.1"):
        with pytest.raises(InputError, match="IP address"):
            check_bind(bad)


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="X11/Wayland only")
def test_native_viewer_needs_a_display(monkeypatch):
    assert not has_display({})
    assert not has_display({"DISPLAY": ""})
    assert has_display({"DISPLAY": ":0"}) and has_display({"WAYLAND_DISPLAY": "wayland-0"})
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(NoDisplayError, match="DISPLAY"):
        viewer.open_native(["nothing.rrd"])


def test_the_spawned_native_viewer_listens_on_loopback_too():
    """``sim.dynamic --spawn`` starts the viewer itself (rr.spawn's server binds 0.0.0.0)."""
    cmd = viewer.native_command()
    assert cmd[0] == viewer.rerun_binary()
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    assert cmd[cmd.index("--port") + 1] == str(viewer.DEFAULT_GRPC_PORT)
    assert viewer.native_command(bind="0.0.0.0", grpc_port=1234)[2:5] == [
        "0.0.0.0",
        "--port",
        "1234",
    ]
    with pytest.raises(InputError):
        viewer.native_command(bind="everywhere")


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="X11/Wayland only")
def test_spawn_without_a_display_is_one_line(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    port = free_port()
    with pytest.raises(NoDisplayError, match="DISPLAY"):
        viewer.spawn_native(grpc_port=port)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
