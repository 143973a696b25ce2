#!/usr/bin/env python3
"""Independent reference for the golden test, written from docs/spec.md alone.

Double precision throughout, numpy vectorised over the rays; it shares no
code with the engines. Writes expected.json: for each real volume in
data/ and each pose, the miller-madow and plug-in MI, the entropies
and the sample counts of a small view; then the same under the options
binning (NEAREST | LINEAR, docs/spec.md §4) and sample_offset (CENTRE | R2,
§3), each case naming its options and the estimator in effect (AUTO: §5);
then "hand_cases", tiny made-up volumes whose numbers golden_test.cc also
derives by hand; then "metric_cases", §5 "Other metrics" (the pixels' colour,
lightness and depth entropies, vmi and dds) on every volume at two poses
under the engine defaults. Regenerate with
    python3 tests/golden/reference.py data tests/golden/expected.json
or check that the committed file is what this script computes with
    python3 tests/golden/reference.py data tests/golden/expected.json --check
"""
import collections
import gzip
import json
import math
import sys

import numpy as np

W = H = 48
POSES = [(0.0, 0.0), (0.9, 0.35), (-2.2, -0.8), (0.4, math.pi / 2)]
VOLUMES = ["ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"]
# The option cases: every (binning, sample_offset) of §3-§4 on these volumes
# and poses (an exact axis view, where CENTRE's rays all meet one
# interpolation phase, and an off-axis one), after the cases above. Their
# CENTRE marches are the ones above, made once.
OPTION_VOLUMES = ["neghip.nrrd", "hydrogen.nrrd"]
OPTION_POSES = [(0.0, 0.0), (0.9, 0.35)]
OPTIONS = [("nearest", "centre"), ("nearest", "r2"), ("linear", "centre"), ("linear", "r2")]
ESTIMATOR = {"nearest": "miller-madow", "linear": "plugin"}  # AUTO's choice, §5
# §5 "Other metrics": every volume at the option poses, under the engine
# defaults (binning LINEAR, sample_offset R2, distance 4: the metrics' depth
# bins depend on it), named in each case. Their R2 marches of the option
# volumes are the option cases', made once.
METRIC_POSES = OPTION_POSES
METRIC_OPTIONS = {"binning": "linear", "sample_offset": "r2", "distance": 4.0}
# Hand cases: a z ramp (node (i,j,k) = k) of 3 x 3 x 5 seen down its axis by a
# single ray through nodes (1,1,k), 4 samples at z = 3.5 .. 0.5, TF r = v with
# opacity 0.5 (alpha exactly 0.5 at step_factor 1), 2 value bins, 2 levels:
# every weight and bin lands far from a rounding edge, so golden_test.cc
# derives the same numbers by hand.
HAND_TF = {"table_size": 2, "density": 1.0,
           "points": [{"x": 0.0, "rgba": [0.0, 0.0, 0.0, 0.5]}, {"x": 1.0, "rgba": [1.0, 0.0, 0.0, 0.5]}]}
HAND_CASES = [{"name": f"z_ramp_3x3x5_{b}", "size": [3, 3, 5], "spacing": [1.0, 1.0, 1.0],
               "data": [float(k) for k in range(5) for j in range(3) for i in range(3)],
               "width": 1, "height": 1, "step_factor": 1.0, "value_bins": 2, "colour_levels": 2,
               "tf": HAND_TF, "theta": 0.0, "phi": 0.0, "binning": b, "sample_offset": "centre"}
              for b in ("linear", "nearest")]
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
    return tf_table_of(json.load(open(path)))


def tf_table_of(spec):
    t = spec.get("table_size", 256)
    pts = sorted(spec["points"], key=lambda p: p["x"])
    xs = np.array([p["x"] for p in pts])
    cs = np.array([p["rgba"] for p in pts])
    x = np.arange(t) / (t - 1)
    table = np.stack([np.interp(x, xs, cs[:, c]) for c in range(4)], axis=1)
    return table, spec.get("density", 1.0)


def mutual_information(J, linear=False):
    """§5 from the exact counts J. The estimator in effect is AUTO's:
    Miller-Madow under NEAREST, the plug-in under LINEAR, whose samples are
    N / 2^24 (§4). Products of counts are taken in double: exact for NEAREST
    counts (each below 2^53), and a LINEAR count times N passes 2^63."""
    n = J.sum()
    jx, jy = J.sum(axis=1), J.sum(axis=0)
    nz = J > 0
    x_idx, y_idx = np.nonzero(nz)
    p = J[nz] / n
    fn = float(n)
    mi = float(np.sum(p * np.log2(J[nz].astype(np.float64) * fn /
                                  (jx[x_idx].astype(np.float64) * jy[y_idx].astype(np.float64)))))
    def entropy(c):
        c = c[c > 0] / n
        return float(-np.sum(c * np.log2(c)))
    kxy, kx, ky = int(nz.sum()), int((jx > 0).sum()), int((jy > 0).sum())
    mm = mi - (kxy - kx - ky + 1) / (2 * n * math.log(2))
    if linear:
        assert n % (1 << 24) == 0, "a LINEAR sample adds 2^24 in all"
        return {"mi_plugin_bits": max(0.0, mi), "mi_bits": max(0.0, mi), "h_x_bits": entropy(jx),
                "h_y_bits": entropy(jy), "h_xy_bits": entropy(J.ravel()), "samples": int(n) >> 24,
                "occupied_cells": kxy, "estimator": "plugin"}
    return {"mi_plugin_bits": max(0.0, mi), "mi_bits": max(0.0, mm), "h_x_bits": entropy(jx),
            "h_y_bits": entropy(jy), "h_xy_bits": entropy(J.ravel()), "samples": int(n),
            "occupied_cells": kxy}


def r2_offsets(width, height):
    """§3's R2 offset of every pixel, row-major from the top-left: h = (2^31 +
    i*3242174889 + j*2447445414) mod 2^32 in exact unsigned 32-bit integer
    arithmetic (Python ints), u = h * 2^-32 rounded to the nearest float (h *
    2^-32 is exact in double; float32 rounds it to nearest, ties to even, so u
    = 1 when h >= 2^32 - 128), returned as doubles."""
    h = [(2 ** 31 + i * 3242174889 + j * 2447445414) % 2 ** 32
         for j in range(height) for i in range(width)]
    u = (np.array(h, dtype=np.float64) * 2.0 ** -32).astype(np.float32).astype(np.float64)
    assert ((u >= 0) & (u <= 1)).all()
    return u


# One view's march. v, C: the counted samples (count = VISIBLE), their value
# and the ray's composited colour just after the sample (colour = COMPOSITE),
# in the order they are met (step by step over every ray); w: each one's
# contribution (1 - A) alpha, A before it is composited (§5 "Other metrics").
# Per pixel (row-major from the top-left, all W H): rgb, the final C; t_half,
# the t of the first counted sample after whose compositing A >= 0.5 (NaN
# when A never gets there or the ray misses the box). R: the bounding radius.
March = collections.namedtuple("March", "v C w rgb t_half R")


def march(vol, sp, table, density, theta, phi, step_factor=0.5, offset="centre", width=W, height=H,
          distance=4.0):
    """§2-§3: the samples and pixels of one view, a March (above)."""
    nz_, ny_, nx_ = vol.shape
    n = np.array([nx_, ny_, nz_])
    s = np.array(sp)
    box = (n - 1) * s
    c = box / 2
    R = np.linalg.norm(box) / 2
    eye = c + distance * R * np.array([math.cos(phi) * math.sin(theta), math.sin(phi),
                                       math.cos(phi) * math.cos(theta)])
    fwd = (c - eye) / np.linalg.norm(c - eye)
    right = np.array([math.cos(theta), 0.0, -math.sin(theta)])
    up = np.cross(right, fwd)
    a = math.tan(math.radians(30.0) / 2)
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    u = ((2 * (i.ravel() + 0.5) / width) - 1) * a * width / height
    w = (1 - 2 * (j.ravel() + 0.5) / height) * a
    d = fwd[None, :] + u[:, None] * right[None, :] + w[:, None] * up[None, :]
    d /= np.linalg.norm(d, axis=1)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (0 - eye[None, :]) / d
        tb = (box[None, :] - eye[None, :]) / d
    t0 = np.maximum(np.nanmax(np.minimum(ta, tb), axis=1), 0)
    t1 = np.nanmin(np.maximum(ta, tb), axis=1)
    hit = t0 < t1
    if offset == "centre":
        offs = 0.5
    elif offset == "r2":
        offs = r2_offsets(width, height)
    else:
        raise ValueError(f"sample_offset {offset!r}: expected centre or r2")
    lo, hi = vol.min(), vol.max()
    delta = step_factor * s.min()
    C = np.zeros((len(u), 3))
    A = np.zeros(len(u))
    tsz = len(table)
    vs, cs, ws = [], [], []
    t_half = np.full(len(u), np.nan)
    k = 0
    while True:
        t = t0 + (k + offs) * delta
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
        vs.append(v[visible])
        cs.append(C[idx[visible]])
        ws.append(wv[visible])
        # A only grows at counted samples, so the first step with A >= 0.5
        # after a counted sample is the one that reached it.
        reached = idx[visible & (A[idx] >= 0.5)]
        reached = reached[np.isnan(t_half[reached])]
        t_half[reached] = t[reached]
        k += 1
    if not vs:
        return March(np.zeros(0), np.zeros((0, 3)), np.zeros(0), C, t_half, R)
    return March(np.concatenate(vs), np.concatenate(cs), np.concatenate(ws), C, t_half, R)


def histogram_nearest(v, C, bins=512, levels=8):
    """§4 NEAREST: one count in cell (x, y) per counted sample."""
    xb = np.minimum(bins - 1, np.floor(v * bins).astype(int))
    q = np.minimum(levels - 1, np.floor(levels * np.clip(C, 0, 1)).astype(int))
    yb = (q[:, 0] * levels + q[:, 1]) * levels + q[:, 2]
    return np.bincount(xb * levels ** 3 + yb, minlength=bins * levels ** 3).astype(
        np.int64).reshape(bins, levels ** 3)


def linear_bin(c, nb):
    """§4 LINEAR on one axis of nb bins, for c in [0, 1]: f = c nb - 0.5
    clamped to [0, nb - 1], lower bin x0 = min(floor(f), nb - 2), fraction w =
    f - x0, integer weight a = floor(64 w + 0.5) (0..64) of the upper bin."""
    f = np.clip(c * nb - 0.5, 0, nb - 1)
    x0 = np.minimum(np.floor(f).astype(np.int64), nb - 2)
    a = np.floor(64 * (f - x0) + 0.5).astype(np.int64)
    assert ((a >= 0) & (a <= 64)).all()
    return x0, a


def histogram_linear(v, C, bins=512, levels=8):
    """§4 LINEAR: each counted sample spreads 64^4 = 2^24 over the 2 x 8 cells
    around it, the product of its four integer weights (value, r, g, b) in
    each; a cell whose product is 0 gets nothing (stays unoccupied)."""
    by = levels ** 3
    x0, ax = linear_bin(v, bins)
    cc = np.clip(C, 0, 1)
    chan = [linear_bin(cc[:, ch], levels) for ch in range(3)]
    cells, weights = [], []
    for dx in (0, 1):
        wx = ax if dx else 64 - ax
        for dr in (0, 1):
            wr = chan[0][1] if dr else 64 - chan[0][1]
            for dg in (0, 1):
                wg = chan[1][1] if dg else 64 - chan[1][1]
                for db in (0, 1):
                    wb = chan[2][1] if db else 64 - chan[2][1]
                    wt = wx * wr * wg * wb
                    y = ((chan[0][0] + dr) * levels + chan[1][0] + dg) * levels + chan[2][0] + db
                    keep = wt > 0
                    cells.append(((x0 + dx) * by + y)[keep])
                    weights.append(wt[keep])
    cells, weights = np.concatenate(cells), np.concatenate(weights)
    # Float weights, but exact: every weight and every partial sum is an
    # integer below 2^53 (a view of 48^2 rays adds at most ~2^38).
    assert len(v) < 1 << 28
    J = np.bincount(cells, weights=weights.astype(np.float64), minlength=bins * by)
    J = J.astype(np.int64).reshape(bins, by)
    assert int(J.sum()) == len(v) << 24
    return J


def view(vol, sp, table, density, theta, phi, bins=512, levels=8, step_factor=0.5,
         binning="nearest", offset="centre", width=W, height=H, samples=None):
    """One view's §5 numbers under the given binning and sample offset
    (estimator AUTO). samples: march()'s result for this view, if already
    made (the binning does not change what is marched)."""
    if samples is None:
        samples = march(vol, sp, table, density, theta, phi, step_factor, offset, width, height)
    v, C = samples.v, samples.C
    if binning == "nearest":
        return mutual_information(histogram_nearest(v, C, bins, levels))
    if binning == "linear":
        return mutual_information(histogram_linear(v, C, bins, levels), linear=True)
    raise ValueError(f"binning {binning!r}: expected nearest or linear")


def plain_entropy(counts):
    """§5 "Other metrics": -sum (n/T) log2(n/T) over the non-zero bins, in
    bits, T the histogram's total."""
    n = counts[counts > 0].astype(np.float64)
    if len(n) == 0:
        return 0.0
    p = n / n.sum()
    return float(-np.sum(p * np.log2(p)))


def other_metrics(m, h_x_bits, bins=512, levels=8, distance=4.0):
    """§5 "Other metrics" of one view from its March m; h_x_bits is §5's H(X)
    under the view's binning (data_entropy, and a term of dds)."""
    rgb = np.clip(m.rgb, 0, 1)
    # Pixels: colour bin with §4's q (L^3 bins; black, bin 0, when nothing
    # was seen), lightness bin (256), depth bin (257: 256 when no t_half).
    q = np.minimum(levels - 1, np.floor(levels * rgb).astype(int))
    colour = (q[:, 0] * levels + q[:, 1]) * levels + q[:, 2]
    light = 0.2126 * rgb[:, 0] + 0.7152 * rgb[:, 1] + 0.0722 * rgb[:, 2]
    light_bin = np.minimum(255, np.floor(256 * light).astype(int))
    near = max(0.0, (distance - 1) * m.R)
    far = (distance + 1) * m.R
    scale = 256 / (far - near)
    seen = ~np.isnan(m.t_half)
    depth_bin = np.full(len(m.t_half), 256)
    depth_bin[seen] = np.minimum(255, np.floor(np.clip((m.t_half[seen] - near) * scale, 0, 255)).astype(int))
    h_c = plain_entropy(np.bincount(colour, minlength=levels ** 3))
    h_l = plain_entropy(np.bincount(light_bin, minlength=256))
    h_d = plain_entropy(np.bincount(depth_bin, minlength=257))
    # Contributions: every visible sample's NEAREST value bin x; 1 to M[x],
    # floor(w 65536 + 0.5) to S[x].
    x = np.minimum(bins - 1, np.floor(m.v * bins).astype(int))
    met = np.bincount(x, minlength=bins).astype(np.float64)
    seen_w = np.bincount(x, weights=np.floor(m.w * 65536 + 0.5), minlength=bins)
    vmi = 0.0
    if seen_w.sum() > 0:
        ps, pm = seen_w / seen_w.sum(), met / met.sum()
        k = seen_w > 0
        vmi = max(0.0, float(np.sum(ps[k] * np.log2(ps[k] / pm[k]))))
    dds = (h_d / math.log2(257) + h_x_bits / math.log2(bins) + h_l / math.log2(256)) / 3
    return {"viewpoint_entropy_bits": h_c, "lightness_entropy_bits": h_l, "depth_entropy_bits": h_d,
            "vmi_bits": vmi, "dds": dds, "pixels_at_half": int(seen.sum())}


def differences(result, committed):
    """(section, case, key, computed, committed) for every number off by more
    than 1e-9, every other value not equal, every key on one side only."""
    bad = []
    for sec in ("cases", "hand_cases", "metric_cases"):
        got, want = result[sec], committed.get(sec, [])
        if len(got) != len(want):
            bad.append((sec, "number of cases", len(got), len(want)))
        for n, (a, b) in enumerate(zip(got, want)):
            for k in sorted(set(a) | set(b)):
                x, y = a.get(k), b.get(k)
                if isinstance(x, float) and isinstance(y, (int, float)) and not isinstance(y, bool):
                    off = abs(x - y) > 1e-9
                else:
                    off = x != y
                if off:
                    bad.append((sec, n, a.get("volume", a.get("name")), k, x, y))
    for k in ("width", "height", "tf"):
        if result[k] != committed.get(k):
            bad.append(("top", k, result[k], committed.get(k)))
    return bad


def main():
    data_dir, out = sys.argv[1], sys.argv[2]
    check = "--check" in sys.argv[3:]
    table, density = tf_table(f"{data_dir}/tf_rainbow.json")
    cases = []
    volumes, marches = {}, {}
    for name in VOLUMES:
        vol, sp = read_nrrd(f"{data_dir}/{name}")
        if name in OPTION_VOLUMES:
            volumes[name] = vol, sp
        for theta, phi in POSES:
            m = march(vol, sp, table, density, theta, phi)
            if name in OPTION_VOLUMES and (theta, phi) in OPTION_POSES:
                marches[name, theta, phi, "centre"] = m
            r = view(vol, sp, table, density, theta, phi, samples=m)
            r.update({"volume": name, "theta": theta, "phi": phi})
            cases.append(r)
            print(name, theta, phi, r["mi_bits"], r["samples"], flush=True)
    for name in OPTION_VOLUMES:
        vol, sp = volumes[name]
        for theta, phi in OPTION_POSES:
            for binning, offset in OPTIONS:
                key = name, theta, phi, offset
                if key not in marches:
                    marches[key] = march(vol, sp, table, density, theta, phi, offset=offset)
                r = view(vol, sp, table, density, theta, phi, binning=binning, samples=marches[key])
                r.update({"volume": name, "theta": theta, "phi": phi, "binning": binning,
                          "sample_offset": offset, "estimator": ESTIMATOR[binning]})
                cases.append(r)
                print(name, theta, phi, binning, offset, r["mi_bits"], r["samples"], flush=True)
    metric_cases = []
    assert METRIC_OPTIONS["distance"] == 4.0, "the marches above, reused here, are at distance 4"
    for name in VOLUMES:
        vol, sp = volumes[name] if name in volumes else read_nrrd(f"{data_dir}/{name}")
        for theta, phi in METRIC_POSES:
            key = name, theta, phi, METRIC_OPTIONS["sample_offset"]
            if key not in marches:
                marches[key] = march(vol, sp, table, density, theta, phi, offset=key[3],
                                     distance=METRIC_OPTIONS["distance"])
            r = view(vol, sp, table, density, theta, phi, binning=METRIC_OPTIONS["binning"], samples=marches[key])
            r.update(other_metrics(marches[key], r["h_x_bits"], distance=METRIC_OPTIONS["distance"]))
            r.update({"volume": name, "theta": theta, "phi": phi, **METRIC_OPTIONS,
                      "estimator": ESTIMATOR[METRIC_OPTIONS["binning"]]})
            metric_cases.append(r)
            print(name, theta, phi, "H_c", r["viewpoint_entropy_bits"], "H_l", r["lightness_entropy_bits"],
                  "H_d", r["depth_entropy_bits"], "vmi", r["vmi_bits"], "dds", r["dds"], flush=True)
    hand = []
    for h in HAND_CASES:
        nx, ny, nz = h["size"]
        vol = np.array(h["data"], dtype=np.float64).reshape(nz, ny, nx)
        tab, dens = tf_table_of(h["tf"])
        r = view(vol, h["spacing"], tab, dens, h["theta"], h["phi"], bins=h["value_bins"],
                 levels=h["colour_levels"], step_factor=h["step_factor"], binning=h["binning"],
                 offset=h["sample_offset"], width=h["width"], height=h["height"])
        r.setdefault("estimator", ESTIMATOR[h["binning"]])
        hand.append(dict(h, **r))
        print(h["name"], r["mi_bits"], r["samples"], flush=True)
    result = {"width": W, "height": H, "tf": "tf_rainbow.json", "cases": cases, "hand_cases": hand,
              "metric_cases": metric_cases}
    if check:
        committed = json.load(open(out))
        bad = differences(result, committed)
        if bad:
            print("golden file differs from the reference:", bad[:5])
            sys.exit(1)
        print(f"{len(cases)} golden cases, {len(hand)} hand cases and {len(metric_cases)} metric cases reproduced")
        return
    json.dump(result, open(out, "w"), indent=1)


if __name__ == "__main__":
    main()
