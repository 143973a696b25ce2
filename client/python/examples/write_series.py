#!/usr/bin/env python3
"""A stand-in simulation that writes one file per timestep: two blobs
orbiting the centre of an N^3 field, as HDF5 (dataset /T), NetCDF
(variable T) or NRRD, the way a simulation's output stage does (the file
grows while it is written; with --marker a FILE.done appears once it is
closed).

    write_series.py DIR --format h5|nc|nrrd [--steps 6] [--size 24] [--interval 0.3] [--marker .done]
"""
import argparse
import math
import os
import time

import numpy as np


def field(step, n, steps):
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float32) / (n - 1) - 0.5
    a = 2 * math.pi * step / max(steps, 1)
    out = np.zeros((n, n, n), np.float32)
    for s in (0.0, math.pi):
        cx, cz = 0.25 * math.cos(a + s), 0.25 * math.sin(a + s)
        out += np.exp(-((x - cx) ** 2 + y ** 2 + (z - cz) ** 2) / 0.01)
    return out


def write(path, fmt, data, spacing, origin):
    if fmt == "h5":
        import h5py
        with h5py.File(path, "w") as f:
            d = f.create_dataset("T", data=data)
            d.attrs["spacing"] = spacing
            d.attrs["origin"] = origin
    elif fmt == "nc":
        import netCDF4
        with netCDF4.Dataset(path, "w") as f:
            for name, n in zip(("z", "y", "x"), data.shape):
                f.createDimension(name, n)
            v = f.createVariable("T", "f4", ("z", "y", "x"))
            v[:] = data
            v.setncattr("spacing", np.asarray(spacing, np.float64))
            v.setncattr("origin", np.asarray(origin, np.float64))
    else:  # NRRD, written in two halves with a pause: a file still growing
        nz, ny, nx = data.shape
        header = ("NRRD0004\ntype: float\ndimension: 3\nsizes: %d %d %d\nspace dimension: 3\n"
                  "space directions: (%g,0,0) (0,%g,0) (0,0,%g)\nspace origin: (%g,%g,%g)\n"
                  "endian: little\nencoding: raw\n\n" % ((nx, ny, nz) + tuple(spacing) + tuple(origin)))
        raw = data.astype("<f4").tobytes()
        with open(path, "wb") as f:
            f.write(header.encode())
            f.write(raw[: len(raw) // 2])
            f.flush()
            time.sleep(0.2)
            f.write(raw[len(raw) // 2:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("directory")
    ap.add_argument("--format", choices=("h5", "nc", "nrrd"), default="h5")
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--size", type=int, default=24)
    ap.add_argument("--interval", type=float, default=0.3)
    ap.add_argument("--marker", default="")
    ap.add_argument("--first", type=int, default=0, help="number of the first step")
    a = ap.parse_args()
    spacing, origin = (1.0, 1.5, 0.5), (-3.0, 2.0, 10.0)
    for k in range(a.steps):
        step = a.first + k
        path = os.path.join(a.directory, "out_%04d.%s" % (step, a.format))
        write(path, a.format, field(k, a.size, a.steps), spacing, origin)
        if a.marker:
            open(path + a.marker, "w").close()
        time.sleep(a.interval)


if __name__ == "__main__":
    main()
