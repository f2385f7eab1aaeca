"""Tests of sim.review: the command line (summary, usage errors, a damaged file, no display,
every default in --help, a missing browser) and end to end: a short run served to the web viewer,
rendered in headless Chromium and checked for the arm's and the obstacles' colours in the 2D
view (skipped only when no ``chromium`` is installed)."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sim import review, schema
from sim.browser import Chromium
from sim.screenshot import color_pixels, screenshot
from sim.viewer import WebViewer
from tests.test_recording import known_recording

ROOT = Path(__file__).resolve().parents[1]
HAVE_CHROMIUM = any(shutil.which(n) for n in ("chromium", "chromium-browser"))
needs_chromium = pytest.mark.skipif(
    not HAVE_CHROMIUM, reason="chromium is not installed (apt-get install chromium; CI does)"
)


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sim.review: error: "), err
    return lines[0]


def test_summary_cli_and_usage_errors(tmp_path, capsys):
    path = tmp_path / "known.rrd"
    known_recording(path)
    assert review.main([str(path), "--summary"]) == 0
    assert "event log:" in capsys.readouterr().out
    assert review.main([str(tmp_path / "missing.rrd"), "--summary"]) == 2
    assert "no recording at" in one_error_line(capsys.readouterr().err)
    with pytest.raises(SystemExit) as exc:
        review.main([str(path), "--at", "1"])  # --at without --screenshot / --web
    assert exc.value.code == 2
    one_error_line(capsys.readouterr().err)


def test_summary_of_a_damaged_file_reads_what_it_can_or_says_why_not(tmp_path, capsys):
    path = tmp_path / "known.rrd"
    known_recording(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    for keep in (len(data) - 3, len(data) // 2):
        cut.write_bytes(data[:keep])
        assert review.main([str(cut), "--summary"]) == 0
        out = capsys.readouterr().out
        assert "note: " in out and "ticks" in out
    for keep in (0, 10):
        cut.write_bytes(data[:keep])
        assert review.main([str(cut), "--summary"]) == 2
        line = one_error_line(capsys.readouterr().err)
        assert "not a readable Rerun recording" in line or "holds no recording" in line


def test_native_viewer_without_a_display_points_to_web_and_screenshot(tmp_path, monkeypatch):
    path = tmp_path / "known.rrd"
    known_recording(path, ticks=5)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [sys.executable, "-m", "sim.review", str(path)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stdout == ""
    line = one_error_line(proc.stderr)
    assert "--web" in line and "--screenshot" in line and "display" in line


def option_helps(help_text: str) -> dict[str, str]:
    """Each option's entry in ``--help`` output: the first flag -> its help text."""
    entries: dict[str, str] = {}
    current = None
    for line in help_text.splitlines():
        m = re.match(r"^  (-[-\w]+)", line)
        if m:
            current = m.group(1)
            entries[current] = line
        elif current is not None and line.startswith("    "):
            entries[current] += " " + line.strip()
        else:
            current = None
    return entries


def test_help_shows_every_default(capsys):
    with pytest.raises(SystemExit):
        review.main(["--help"])
    entries = option_helps(capsys.readouterr().out)
    assert {"--web", "--screenshot", "--summary", "--at", "--size", "--bind"} <= set(entries)
    for flag, text in entries.items():
        if flag not in ("-h",):
            assert "default" in text, text
    assert "(default: 1600x900)" in entries["--size"]
    assert "(default: 127.0.0.1)" in entries["--bind"]


def test_missing_browser_fails_before_anything_starts(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on this PATH
    monkeypatch.delenv("CHROMIUM", raising=False)
    path = tmp_path / "known.rrd"
    known_recording(path, ticks=5)
    assert review.main([str(path), "--screenshot", str(tmp_path / "x.png")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "apt-get install chromium" in line and not (tmp_path / "x.png").exists()


def test_missing_pillow_fails_before_anything_starts(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "PIL", None)
    path = tmp_path / "known.rrd"
    known_recording(path, ticks=5)
    assert review.main([str(path), "--screenshot", str(tmp_path / "x.png")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "Pillow" in line and not (tmp_path / "x.png").exists()


def test_missing_websocket_library_fails_before_anything_starts(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "websocket", None)
    path = tmp_path / "known.rrd"
    known_recording(path, ticks=5)
    assert review.main([str(path), "--screenshot", str(tmp_path / "x.png")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "pip install 'elastic-strips[review]'" in line and not (tmp_path / "x.png").exists()


# ---------------------------------------------------------------------------------- end to end
def rgb_pixels(png: bytes | Path) -> np.ndarray:
    """``(H, W, 3)`` uint8: a PNG read with Pillow itself (not through sim.browser)."""
    with Image.open(io.BytesIO(png) if isinstance(png, bytes) else png) as img:
        return np.asarray(img.convert("RGB"))


def arm_and_obstacles(pixels: np.ndarray) -> tuple[int, int, int]:
    """Arm-coloured and moving-obstacle-coloured pixels in the left 60 % (the 2D view), and
    arm-coloured ones elsewhere."""
    w = pixels.shape[1]
    view, rest = pixels[:, : int(0.6 * w)], pixels[:, int(0.6 * w) :]
    return (
        color_pixels(view, schema.ARM_COLOR),
        color_pixels(view, schema.MOVING_COLOR),
        color_pixels(rest, schema.ARM_COLOR),
    )


@pytest.fixture(scope="module")
def moving_run(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("review") / "moving.rrd"
    # --latency none: the run, hence the picture at 1.5 s, does not depend on the machine's load
    # (measured latency under load can leave the arm dwelling at the goal under its strip's faint
    # arms at 1.5 s, where no pixel has the arm's exact colour).
    cmd = [sys.executable, "-m", "sim.dynamic", "--obstacles", "moving", "--duration", "2",
           "--latency", "none", "--save", str(path)]  # fmt: skip
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert path.is_file(), done.stderr
    return path


@needs_chromium
def test_loading_page_fails_the_check(moving_run):
    """The colour check tells the viewer's loading page (captured at once) from a rendered one."""
    with WebViewer([moving_run]) as server, Chromium(width=1000, height=600) as page:
        page.navigate(server.url)
        pixels = rgb_pixels(page.screenshot())
    assert pixels.shape[:2] == (600, 1000)
    arm, obstacles, _ = arm_and_obstacles(pixels)
    assert arm == 0 and obstacles == 0


@needs_chromium
def test_end_to_end_screenshot_shows_arm_and_obstacles(moving_run, tmp_path):
    out = tmp_path / "shot.png"
    shot = screenshot(moving_run, out, at=1.5, width=1000, height=600, timeout=100)
    pixels = rgb_pixels(out)  # what was written, read again
    assert pixels.shape == (600, 1000, 3)
    np.testing.assert_array_equal(pixels, shot.pixels[..., :3])
    arm, obstacles, arm_elsewhere = arm_and_obstacles(pixels)
    # The two links, ~10 and ~7 units long, drawn at their own radius (0.1: 0.2 units, ~3 px
    # wide here), anti-aliased: a core ~1 px wide of the exact colour, at least the 50 px that
    # the screenshot itself takes as "rendered" (its min_arm_pixels).
    assert arm >= 50, f"arm not drawn ({arm} px)"
    assert obstacles >= 50, f"moving obstacles not drawn ({obstacles} px)"
    assert arm_elsewhere < arm // 10  # the arm's colour is in the 2D view, not everywhere
    assert len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 50  # not a blank page
