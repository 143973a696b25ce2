"""vopt.decode_png on PNGs written with each row filter and colour type."""
import struct
import zlib

import numpy as np
import pytest

import vopt


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def encode(px, colour, filters):
    """A reference encoder: row y filtered with filters[y % len(filters)]."""
    h, w = px.shape[:2]
    bpp = px.shape[2] if px.ndim == 3 else 1
    rows = px.reshape(h, w * bpp).astype(int)
    raw = bytearray()
    for y in range(h):
        f = filters[y % len(filters)]
        cur, up = rows[y], rows[y - 1] if y else np.zeros_like(rows[0])
        raw.append(f)
        for i in range(w * bpp):
            a = cur[i - bpp] if i >= bpp else 0
            c = up[i - bpp] if i >= bpp else 0
            pred = [0, a, up[i], (a + up[i]) // 2, _paeth(a, up[i], c)][f]
            raw.append((cur[i] - pred) % 256)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(bytes(raw))) + chunk(b"IEND", b""))


@pytest.mark.parametrize("filters", [[0], [1], [2], [3], [4], [0, 1, 2, 3, 4]])
def test_filters_rgba(filters):
    px = np.random.default_rng(len(filters) + filters[0]).integers(0, 256, (7, 9, 4), dtype=np.uint8)
    np.testing.assert_array_equal(vopt.decode_png(encode(px, 6, filters)), px)


def test_colour_types():
    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 256, (5, 6, 3), dtype=np.uint8)
    out = vopt.decode_png(encode(rgb, 2, [4, 1]))
    np.testing.assert_array_equal(out[..., :3], rgb)
    assert (out[..., 3] == 255).all()
    grey = rng.integers(0, 256, (5, 6), dtype=np.uint8)
    out = vopt.decode_png(encode(grey, 0, [3]))
    assert (out[..., 0] == grey).all() and (out[..., 2] == grey).all()
    ga = rng.integers(0, 256, (5, 6, 2), dtype=np.uint8)
    out = vopt.decode_png(encode(ga, 4, [2, 4]))
    assert (out[..., 1] == ga[..., 0]).all() and (out[..., 3] == ga[..., 1]).all()


def test_refuses_what_it_cannot_read():
    with pytest.raises(ValueError, match="signature"):
        vopt.decode_png(b"GIF89a")
    png = bytearray(encode(np.zeros((2, 2, 4), np.uint8), 6, [0]))
    png[8 + 8 + 8] = 16  # bit depth 16
    with pytest.raises(ValueError, match="bit depth 16"):
        vopt.decode_png(bytes(png))
