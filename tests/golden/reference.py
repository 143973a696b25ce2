#!/usr/bin/env python3
"""Independent reference for the golden test, written from docs/spec.md alone.

Double precision throughout, numpy vectorised over the rays; it shares no
code with the engines. Writes expected.json: for each real volume in
data/ and each pose, the miller-madow and plug-in MI, the entropies
and the sample counts of a small view. Regenerate with
    python3 tests/golden/reference.py data tests/golden/expected.json
or check that the committed file is what this script computes with
    python3 tests/golden/reference.py data tests/golden/expected.json --check
"""
import gzip
import json
import math
import sys

import numpy as np

W = H = 48
POSES = [(0.0, 0.0), (0.9, 0.35), (-2.2, -0.8), (0.4, math.pi / 2)]
VOLUMES = ["ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"]
TYPES = {"uchar": np.uint8, "unsigned char": np.uint8, "float": np.float32,
         "ushort": np.uint16, "short": np.int16, "double": np.float64}


def read_nrrd(path):
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.index(b"\n\n") + 2
    header = {}
    for line in raw[:end].decode().splitlines()[1:]:
        if line and not line.startswith("#") and ":" in line:
            k, v = line.split(":", 1)
            header[k.strip()] = v.strip()
    nx, ny, nz = (int(s) for s in header["sizes"].split())
    sp = [float(s) for s in header.get("spacings", "1 1 1").split()]
    body = raw[end:]
    encoding = header.get("encoding", "raw")
    if encoding in ("gzip", "gz"):
        body = gzip.decompress(body)
    elif encoding != "raw":
        raise ValueError(f"{path}: encoding {encoding!r} unsupported: expected raw or gzip")
    if header.get("endian", "little") != "little" and np.dtype(TYPES[header["type"]]).itemsize > 1:
        raise ValueError(f"{path}: big-endian data unsupported")
    data = np.frombuffer(body, dtype=TYPES[header["type"]], count=nx * ny * nz)
    return data.astype(np.float64).reshape(nz, ny, nx), sp  # [k, j, i]


def tf_table(path):
    spec = json.load(open(path))
    t = spec.get("table_size", 256)
    pts = sorted(spec["points"], key=lambda p: p["x"])
    xs = np.array([p["x"] for p in pts])
    cs = np.array([p["rgba"] for p in pts])
    x = np.arange(t) / (t - 1)
    table = np.stack([np.interp(x, xs, cs[:, c]) for c in range(4)], axis=1)
    return table, spec.get("density", 1.0)


def mutual_information(J):
    n = J.sum()
    jx, jy = J.sum(axis=1), J.sum(axis=0)
    nz = J > 0
    x_idx, y_idx = np.nonzero(nz)
    p = J[nz] / n
    mi = float(np.sum(p * np.log2(J[nz] * n / (jx[x_idx] * jy[y_idx]))))
    def entropy(c):
        c = c[c > 0] / n
        return float(-np.sum(c * np.log2(c)))
    kxy, kx, ky = int(nz.sum()), int((jx > 0).sum()), int((jy > 0).sum())
    mm = mi - (kxy - kx - ky + 1) / (2 * n * math.log(2))
    return {"mi_plugin_bits": max(0.0, mi), "mi_bits": max(0.0, mm), "h_x_bits": entropy(jx),
            "h_y_bits": entropy(jy), "h_xy_bits": entropy(J.ravel()), "samples": int(n),
            "occupied_cells": kxy}


def view(vol, sp, table, density, theta, phi, bins=512, levels=8, step_factor=0.5):
    nz_, ny_, nx_ = vol.shape
    n = np.array([nx_, ny_, nz_])
    s = np.array(sp)
    box = (n - 1) * s
    c = box / 2
    R = np.linalg.norm(box) / 2
    eye = c + 4.0 * R * np.array([math.cos(phi) * math.sin(theta), math.sin(phi),
                                  math.cos(phi) * math.cos(theta)])
    fwd = (c - eye) / np.linalg.norm(c - eye)
    right = np.array([math.cos(theta), 0.0, -math.sin(theta)])
    up = np.cross(right, fwd)
    a = math.tan(math.radians(30.0) / 2)
    i, j = np.meshgrid(np.arange(W), np.arange(H))
    u = ((2 * (i.ravel() + 0.5) / W) - 1) * a * W / H
    w = (1 - 2 * (j.ravel() + 0.5) / H) * a
    d = fwd[None, :] + u[:, None] * right[None, :] + w[:, None] * up[None, :]
    d /= np.linalg.norm(d, axis=1)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (0 - eye[None, :]) / d
        tb = (box[None, :] - eye[None, :]) / d
    t0 = np.maximum(np.nanmax(np.minimum(ta, tb), axis=1), 0)
    t1 = np.nanmin(np.maximum(ta, tb), axis=1)
    hit = t0 < t1
    lo, hi = vol.min(), vol.max()
    delta = step_factor * s.min()
    J = np.zeros((bins, levels ** 3), dtype=np.int64)
    C = np.zeros((len(u), 3))
    A = np.zeros(len(u))
    tsz = len(table)
    k = 0
    while True:
        t = t0 + (k + 0.5) * delta
        live = hit & (t < t1)
        if not live.any():
            break
        p = eye[None, :] + t[live, None] * d[live]
        g = np.clip(p / s[None, :], 0, n - 1)
        i0 = np.minimum(np.floor(g).astype(int), n - 2)
        f = g - i0
        val = np.zeros(len(g))
        for dz in (0, 1):
            for dy in (0, 1):
                for dx in (0, 1):
                    wgt = ((f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1]) *
                           (f[:, 2] if dz else 1 - f[:, 2]))
                    val += wgt * vol[i0[:, 2] + dz, i0[:, 1] + dy, i0[:, 0] + dx]
        v = np.clip((val - lo) / (hi - lo), 0, 1) if hi > lo else np.zeros(len(val))
        fm = v * (tsz - 1)
        m = np.minimum(np.floor(fm).astype(int), tsz - 2)
        wm = (fm - m)[:, None]
        rgba = (1 - wm) * table[m] + wm * table[m + 1]
        visible = rgba[:, 3] > 0
        alpha = 1 - (1 - np.minimum(1.0, density * rgba[:, 3])) ** step_factor
        idx = np.nonzero(live)[0]
        wv = (1 - A[idx]) * alpha * visible
        C[idx] += wv[:, None] * rgba[:, :3]
        A[idx] += wv
        xb = np.minimum(bins - 1, np.floor(v * bins).astype(int))
        q = np.minimum(levels - 1, np.floor(levels * np.clip(C[idx], 0, 1)).astype(int))
        yb = (q[:, 0] * levels + q[:, 1]) * levels + q[:, 2]
        np.add.at(J, (xb[visible], yb[visible]), 1)
        k += 1
    return mutual_information(J)


def main():
    data_dir, out = sys.argv[1], sys.argv[2]
    check = "--check" in sys.argv[3:]
    table, density = tf_table(f"{data_dir}/tf_rainbow.json")
    cases = []
    for name in VOLUMES:
        vol, sp = read_nrrd(f"{data_dir}/{name}")
        for theta, phi in POSES:
            r = view(vol, sp, table, density, theta, phi)
            r.update({"volume": name, "theta": theta, "phi": phi})
            cases.append(r)
            print(name, theta, phi, r["mi_bits"], r["samples"], flush=True)
    result = {"width": W, "height": H, "tf": "tf_rainbow.json", "cases": cases}
    if check:
        committed = json.load(open(out))
        bad = [(a["volume"], a["theta"], a["phi"], k) for a, b in zip(cases, committed["cases"])
               for k in a if isinstance(a[k], float) and abs(a[k] - b[k]) > 1e-9 or a[k] != b[k] and not isinstance(a[k], float)]
        if len(committed["cases"]) != len(cases) or bad:
            print("golden file differs from the reference:", bad[:5])
            sys.exit(1)
        print(f"{len(cases)} golden cases reproduced")
        return
    json.dump(result, open(out, "w"), indent=1)


if __name__ == "__main__":
    main()
