"""Tests of sim.browser: PNG decoding (Pillow) against an independent encoder (all five filters),
and the clear errors when the browser or the WebSocket library is missing (nothing is ever
downloaded)."""

from __future__ import annotations

import io
import struct
import sys
import zlib

import numpy as np
import pytest
from PIL import Image

from sim.browser import (
    BrowserNotFoundError,
    Chromium,
    MissingLibraryError,
    decode_png,
    find_chromium,
    websocket_library,
)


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
    gif = io.BytesIO()
    Image.new("RGB", (2, 2)).save(gif, format="GIF")
    with pytest.raises(ValueError, match="not a PNG"):
        decode_png(gif.getvalue())
    sixteen_bit = io.BytesIO()
    Image.fromarray(np.full((2, 2), 40000, dtype=np.uint16)).save(sixteen_bit, format="PNG")
    with pytest.raises(ValueError, match="8-bit"):
        decode_png(sixteen_bit.getvalue())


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
