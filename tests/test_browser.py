"""Tests of sim.browser: PNG decoding (with Pillow) of images with known pixels (gray, RGB,
RGBA, a palette), and the clear errors when the browser, the WebSocket library or Pillow is
missing (nothing is ever downloaded)."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
from PIL import Image

from sim.browser import (
    BrowserNotFoundError,
    Chromium,
    MissingLibraryError,
    decode_png,
    find_chromium,
    pillow_library,
    websocket_library,
)


def png_bytes(img: Image.Image, **save: object) -> bytes:
    out = io.BytesIO()
    img.save(out, format="PNG", **save)
    return out.getvalue()


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_decode_png_gives_the_pixels_written(channels):
    rng = np.random.default_rng(channels)
    h, w = 23, 17
    img = rng.integers(0, 256, size=(h, w, channels), dtype=np.uint8)
    img[5:9] = 250  # flat rows too
    pil = Image.fromarray(img[..., 0] if channels == 1 else img)  # mode L, RGB, RGBA
    for optimize in (False, True):  # Pillow picks other row filters when optimizing
        out = decode_png(png_bytes(pil, optimize=optimize))
        assert out.dtype == np.uint8 and out.shape == (h, w, channels)
        np.testing.assert_array_equal(out, img)


def test_decode_png_expands_a_palette():
    rng = np.random.default_rng(7)
    palette = rng.integers(0, 256, size=(16, 3), dtype=np.uint8)
    index = rng.integers(0, 16, size=(9, 11), dtype=np.uint8)
    pil = Image.fromarray(index)
    pil.putpalette(palette.ravel().tolist())  # the gray image becomes a palette (P) image
    assert pil.mode == "P"
    np.testing.assert_array_equal(decode_png(png_bytes(pil)), palette[index])  # known answer
    # A transparent palette entry: RGBA, alpha 0 exactly where that index is.
    rgba = decode_png(png_bytes(pil, transparency=3))
    assert rgba.shape == (9, 11, 4)
    np.testing.assert_array_equal(rgba[..., :3], palette[index])
    np.testing.assert_array_equal(rgba[..., 3], np.where(index == 3, 0, 255))


def test_decode_png_rejects_what_it_cannot_read():
    with pytest.raises(ValueError, match="not a PNG"):
        decode_png(b"GIF89a....")
    gif = io.BytesIO()
    Image.new("RGB", (2, 2)).save(gif, format="GIF")
    with pytest.raises(ValueError, match="not a PNG"):
        decode_png(gif.getvalue())
    sixteen_bit = png_bytes(Image.fromarray(np.full((2, 2), 40000, dtype=np.uint16)))
    with pytest.raises(ValueError, match="8-bit"):
        decode_png(sixteen_bit)
    cut = png_bytes(Image.new("RGB", (40, 40), (1, 2, 3)))[:-30]  # IDAT cut short
    with pytest.raises(ValueError, match="unreadable PNG"):
        decode_png(cut)


def test_missing_pillow_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "PIL", None)  # from PIL import Image -> ImportError
    with pytest.raises(MissingLibraryError, match="pillow"):
        pillow_library()
    with pytest.raises(MissingLibraryError, match="Pillow"):
        decode_png(b"\x89PNG\r\n\x1a\n")


def test_missing_browser_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on this PATH
    monkeypatch.delenv("CHROMIUM", raising=False)
    with pytest.raises(BrowserNotFoundError, match="apt-get install chromium"):
        find_chromium()
    with pytest.raises(BrowserNotFoundError, match="apt-get install chromium"):
        Chromium()


def test_missing_websocket_library_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "websocket", None)  # import websocket -> ImportError
    with pytest.raises(MissingLibraryError, match=r"pip install 'elastic-strips\[review\]'"):
        websocket_library()
    with pytest.raises(MissingLibraryError, match="websocket-client"):
        Chromium()
