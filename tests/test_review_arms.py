"""The review's screenshot of a 5-link run, in the real browser: every link is drawn where it is.

A short ``python -m sim.dynamic --arm 5link`` recording is rendered by
:func:`sim.screenshot.screenshot` (the web viewer in headless Chromium, skipped only when no
``chromium`` is installed). The test
finds the view's transform on the picture itself, from the walls (the recording's static
``world/walls`` outline, drawn in ``WALL_COLOR``): a scale and an offset per axis, y up. It reads
the arm's links at the shown time from the recording and projects each link's centreline: every
link must have arm-coloured pixels along it (away from its joints' dots and the pedestal), and
the arm-coloured pixels inside the box must lie on the links. A viewer that drew only some of
the links, or drew them elsewhere, fails.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from elastic.geometry.arm import PRESETS
from sim import schema
from sim.screenshot import screenshot
from tests.test_record import read
from tests.test_review import ROOT, needs_chromium, rgb_pixels

AT = 1.0  # s: the time shown
PEDESTAL_CLEAR = 2.5  # units from the base: the pedestal (radius 2) hides link 0's first part
JOINT_CLEAR = 0.4  # units from a joint: its dot covers the link there
ARM_TOL = 40  # per channel: the arm's colour, anti-aliased or under the strip's faint arms


@pytest.fixture(scope="module")
def five_link_run(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("review-5link") / "5link.rrd"
    cmd = [sys.executable, "-m", "sim.dynamic", "--arm", "5link", "--obstacles", "moving",
           "--duration", "1.5", "--latency", "none", "--save", str(path)]  # fmt: skip
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and path.is_file(), done.stderr
    return path


def _like(pixels: np.ndarray, rgb: tuple[int, int, int], tol: int) -> np.ndarray:
    """``(H, W)`` bool: within ``tol`` of ``rgb`` in every channel."""
    return np.abs(pixels.astype(np.int16) - np.array(rgb, dtype=np.int16)).max(axis=-1) <= tol


def _edges(counts: np.ndarray) -> tuple[float, float]:
    """The mean index of the first and of the last run of lines holding a wall (pixels)."""
    idx = np.nonzero(counts > 0.4 * counts.max())[0]
    mid = idx.mean()
    return float(idx[idx < mid].mean()), float(idx[idx > mid].mean())


def _view_transform(pixels: np.ndarray, walls: np.ndarray):
    """``xy (..., 2)`` world -> ``(..., 2)`` pixel ``(column, row)``, from the walls' picture.

    The walls' outline (world ``walls (5, 2)``) is the longest run of ``WALL_COLOR`` lines in
    the left 60 % of the page (the 2D view): its columns give ``x``'s scale and offset, its rows
    ``y``'s (flipped).
    """
    wall = _like(pixels[:, : int(0.6 * pixels.shape[1])], schema.WALL_COLOR, 10)
    (c0, c1), (r0, r1) = _edges(wall.sum(axis=0)), _edges(wall.sum(axis=1))
    (x0, y0), (x1, y1) = walls.min(axis=0), walls.max(axis=0)
    sx, sy = (c1 - c0) / (x1 - x0), (r1 - r0) / (y1 - y0)
    assert sx == pytest.approx(sy, rel=0.02)  # the view keeps the aspect ratio: found the box

    def to_px(xy: np.ndarray) -> np.ndarray:
        return np.stack((c0 + (xy[..., 0] - x0) * sx, r0 + (y1 - xy[..., 1]) * sy), axis=-1)

    return to_px, (c0, c1, r0, r1)


def _near_links(px: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(P,)`` pixel distance of points ``px (P, 2)`` to the nearest segment ``a[k] -> b[k]``."""
    ab = b - a
    t = np.einsum("kld,ld->kl", px[:, None] - a, ab) / np.einsum("ld,ld->l", ab, ab)
    near = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.linalg.norm(px[:, None] - near, axis=-1).min(axis=1)


def _drawn_fraction(pixels: np.ndarray, links: np.ndarray, to_px) -> list[float]:
    """Per link ``(n, 2, 2)``: the fraction of its centreline's samples (away from its joints'
    dots and the pedestal) with an arm-coloured pixel within 2 px."""
    arm = _like(pixels, schema.ARM_COLOR, ARM_TOL)
    out = []
    for a, b in links:
        length = float(np.linalg.norm(b - a))
        s = np.linspace(0.0, 1.0, 41)
        points = a + s[:, None] * (b - a)
        keep = (np.linalg.norm(points, axis=1) > PEDESTAL_CLEAR) & (
            np.minimum(s, 1 - s) * length > JOINT_CLEAR
        )
        assert keep.sum() >= 10  # enough of the link is visible to judge
        centre = np.rint(to_px(points[keep])).astype(int)
        out.append(float(np.mean([arm[y - 2 : y + 3, x - 2 : x + 3].any() for x, y in centre])))
    return out


@needs_chromium
def test_screenshot_of_a_5link_run_draws_all_five_links(five_link_run, tmp_path):
    shot = screenshot(five_link_run, tmp_path / "5link.png", at=AT, width=1000, height=600,
                      timeout=100)  # fmt: skip
    pixels = rgb_pixels(shot.path)
    rows = read(five_link_run)
    frames = [r for r in rows[f"/{schema.ARM_LINKS}"] if not r["static"] and r["sim_time"] <= AT]
    links = np.array(frames[-1]["LineStrips2D:strips"])  # (5, 2, 2): the links shown
    d = links[:, 1] - links[:, 0]
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), PRESETS["5link"].lengths, rtol=1e-4)
    walls = np.array(rows[f"/{schema.WALLS}"][0]["LineStrips2D:strips"][0])
    to_px, (c0, c1, r0, r1) = _view_transform(pixels, walls)

    drawn = _drawn_fraction(pixels, links, to_px)
    assert min(drawn) >= 0.9, f"links not drawn along their centrelines: {drawn}"

    # The arm's colour inside the box is on the links (within 4 px of a projected centreline).
    arm = _like(pixels, schema.ARM_COLOR, ARM_TOL)
    box = np.zeros_like(arm)
    box[int(r0) + 3 : int(r1) - 2, int(c0) + 3 : int(c1) - 2] = True
    ys, xs = np.nonzero(arm & box)
    off = _near_links(
        np.stack((xs, ys), axis=-1).astype(float), to_px(links[:, 0]), to_px(links[:, 1])
    )
    assert len(xs) >= 100 and (off > 4.0).sum() <= 0.05 * len(xs)

    # The check can fail: the same picture with links 2-4 painted over in white.
    h, w = pixels.shape[:2]
    grid = np.stack(np.meshgrid(np.arange(w), np.arange(h)), axis=-1).reshape(-1, 2).astype(float)
    painted = pixels.copy()
    hide = _near_links(grid, to_px(links[2:, 0]), to_px(links[2:, 1])) <= 4.0
    painted.reshape(-1, 3)[hide] = 255
    drawn = _drawn_fraction(painted, links, to_px)
    assert min(drawn[:2]) >= 0.9 and max(drawn[2:]) < 0.1, drawn
