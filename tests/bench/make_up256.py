#!/usr/bin/env python3
"""Writes 256^3 float NRRD volumes for GPU search benchmarks: the shared
volumes of data/ upsampled by trilinear interpolation (node-aligned: the
corners map to the corners), and the three-blob field of tests/synthetic.h
MakeBlobs at 256^3.  numpy only.
  make_up256.py DATA_DIR OUT_DIR [N]"""
import os
import sys
import zlib

import numpy as np


def read_nrrd(path):
    with open(path, "rb") as f:
        raw = f.read()
    head, _, body = raw.partition(b"\n\n")
    fields = {}
    for line in head.decode("latin-1").splitlines()[1:]:
        if ":" in line and not line.startswith("#"):
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    sizes = [int(s) for s in fields["sizes"].split()]
    types = {"uchar": np.uint8, "unsigned char": np.uint8, "float": np.float32, "short": np.int16,
             "ushort": np.uint16, "unsigned short": np.uint16}
    enc = fields.get("encoding", "raw")
    if enc == "gzip":
        body = zlib.decompress(body, 16 + zlib.MAX_WBITS)
    elif enc != "raw":
        raise SystemExit(f"{path}: encoding {enc}: only raw and gzip")
    a = np.frombuffer(body, dtype=types[fields["type"]], count=int(np.prod(sizes)))
    return a.reshape(sizes[::-1]).astype(np.float32)  # z, y, x


def upsample(a, n):
    for axis in range(3):
        m = a.shape[axis]
        x = np.linspace(0, m - 1, n)
        i0 = np.minimum(np.floor(x).astype(int), m - 2)
        w = (x - i0).astype(np.float32)
        shape = [1, 1, 1]
        shape[axis] = n
        w = w.reshape(shape)
        a = np.take(a, i0, axis=axis) * (1 - w) + np.take(a, i0 + 1, axis=axis) * w
    return a.astype(np.float32)


def blobs(n):
    g = np.arange(n, dtype=np.float64) / (n - 1)
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    f = np.zeros((n, n, n))
    for bx, by, bz, r, h in ((0.35, 0.4, 0.5, 0.12, 1.0), (0.65, 0.6, 0.45, 0.08, 0.7), (0.5, 0.3, 0.7, 0.06, 0.5)):
        f += h * np.exp(-((x - bx) ** 2 + (y - by) ** 2 + (z - bz) ** 2) / (2 * r * r))
    return f.astype(np.float32)


def write(path, a):
    n = a.shape
    with open(path, "wb") as f:
        f.write(f"NRRD0004\ntype: float\ndimension: 3\nsizes: {n[2]} {n[1]} {n[0]}\nencoding: raw\nendian: little\n\n".encode())
        f.write(np.ascontiguousarray(a, dtype="<f4").tobytes())


def main():
    data, out = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 256
    os.makedirs(out, exist_ok=True)
    for v in ("ironprot", "neghip", "hydrogen"):
        write(os.path.join(out, f"{v}-up{n}.nrrd"), upsample(read_nrrd(os.path.join(data, f"{v}.nrrd")), n))
    write(os.path.join(out, f"blobs{n}.nrrd"), blobs(n))


if __name__ == "__main__":
    main()
