#!/usr/bin/python3
"""Writes the volume files that tests/io_formats_test.cc reads.

  make_files.py [OUT_DIR]      (default: this script's folder)

One 8x6x5 volume (spacing 0.5 1.25 2, origin 1.5 -2 0.25) with three point
arrays: "density" (float32, the active scalars), "label" (int16) and
"velocity" (3 x float32). The reference files ref.nrrd (density) and
ref_label.nrrd (label) and the detached NRRD headers are written here by
hand; the .vti, .mha/.mhd and legacy .vtk files by VTK's own writers
(Debian's python3-paraview, or python3-vtk9). Without the vtk module only the NRRD files are
written and the exit status is 77.
"""
import bz2
import gzip
import os
import sys

import numpy as np

NX, NY, NZ = 8, 6, 5
SPACING = (0.5, 1.25, 2.0)
ORIGIN = (1.5, -2.0, 0.25)
N = NX * NY * NZ

i = np.arange(N, dtype=np.float32)
# Exact in float32 and in 6 significant digits (VTK's legacy ASCII writer).
DENSITY = i * np.float32(0.375) - np.float32(7.0)
LABEL = ((np.arange(N, dtype=np.int32) * 37) % 2000 - 1000).astype(np.int16)
VELOCITY = np.arange(3 * N, dtype=np.float32).reshape(N, 3) * np.float32(0.5)


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def nrrd_geometry():
    sx, sy, sz = SPACING
    return ("dimension: 3\nspace dimension: 3\nsizes: %d %d %d\n" % (NX, NY, NZ) +
            "space directions: (%r,0,0) (0,%r,0) (0,0,%r)\n" % (sx, sy, sz) +
            "space origin: (%r,%r,%r)\n" % ORIGIN + "kinds: domain domain domain\n")


def write_nrrd(out):
    le = DENSITY.astype("<f4").tobytes()
    be = DENSITY.astype(">f4").tobytes()
    head = "NRRD0004\n# the reference: density as little-endian float\ntype: float\n"
    write(os.path.join(out, "ref.nrrd"),
          (head + nrrd_geometry() + "endian: little\nencoding: raw\n\n").encode() + le)
    write(os.path.join(out, "ref_label.nrrd"),
          ("NRRD0004\ntype: short\n" + nrrd_geometry() + "endian: little\nencoding: raw\n\n").encode() +
          LABEL.astype("<i2").tobytes())
    # Detached: one data file, big-endian, after two text lines and 3 bytes.
    write(os.path.join(out, "single.raw"), b"line one\nline two\nxyz" + be)
    write(os.path.join(out, "single.nhdr"),
          ("NRRD0004\ntype: float\n" + nrrd_geometry() +
           "endian: big\nencoding: raw\nline skip: 2\nbyte skip: 3\ndata file: single.raw\n").encode())
    # LIST: one slice per file (subdim 2, the default), gzip, each with a
    # 4-byte skip of its decompressed data.
    slice_n = NX * NY
    names = []
    for z in range(NZ):
        name = "list_slice%d.raw.gz" % z
        names.append(name)
        write(os.path.join(out, name),
              gzip.compress(b"skip" + le[z * slice_n * 4:(z + 1) * slice_n * 4], mtime=0))
    write(os.path.join(out, "list.nhdr"),
          ("NRRD0005\ntype: float\n" + nrrd_geometry() +
           "endian: little\nencoding: gzip\nbyte skip: 4\ndata file: LIST\n" +
           "\n".join(names) + "\n").encode())
    # printf form: slices 1, 3, 5, 7, 9 named %03d, raw with trailing data
    # first (byte skip -1: the data end each file).
    for k, z in enumerate(range(1, 10, 2)):
        write(os.path.join(out, "pf%03d.raw" % z),
              b"junk before the slice" + le[k * slice_n * 4:(k + 1) * slice_n * 4])
    write(os.path.join(out, "printf.nhdr"),
          ("NRRD0004\ntype: float\n" + nrrd_geometry() +
           "endian: little\nencoding: raw\nbyte skip: -1\ndata file: pf%03d.raw 1 9 2 2\n").encode())
    # bzip2, attached.
    write(os.path.join(out, "bzip2.nrrd"),
          ("NRRD0004\ntype: float\n" + nrrd_geometry() + "endian: little\nencoding: bzip2\n\n").encode() +
          bz2.compress(le))


def write_vtk(out):
    import vtk
    from vtk.util import numpy_support as ns

    img = vtk.vtkImageData()
    img.SetDimensions(NX, NY, NZ)
    img.SetSpacing(*SPACING)
    img.SetOrigin(*ORIGIN)
    for name, values in (("density", DENSITY), ("label", LABEL), ("velocity", VELOCITY)):
        a = ns.numpy_to_vtk(values, deep=1)
        a.SetName(name)
        if name == "density":
            img.GetPointData().SetScalars(a)
        else:
            img.GetPointData().AddArray(a)

    def vti(name, mode, compress=False, encode=False, header64=False, big=False):
        w = vtk.vtkXMLImageDataWriter()
        w.SetInputData(img)
        w.SetFileName(os.path.join(out, name))
        getattr(w, "SetDataModeTo" + mode)()
        if compress:
            w.SetCompressorTypeToZLib()
            w.SetBlockSize(256)  # several blocks, a partial last one
        else:
            w.SetCompressorTypeToNone()
        w.SetEncodeAppendedData(1 if encode else 0)
        if header64:
            w.SetHeaderTypeToUInt64()
        if big:
            w.SetByteOrderToBigEndian()
        assert w.Write() == 1, name

    vti("ascii.vti", "Ascii")
    vti("binary.vti", "Binary")
    vti("appended_raw.vti", "Appended")
    vti("appended_base64.vti", "Appended", encode=True)
    vti("zlib_binary.vti", "Binary", compress=True)
    vti("zlib_appended.vti", "Appended", compress=True)
    vti("zlib_base64.vti", "Appended", compress=True, encode=True, header64=True)
    vti("big_endian.vti", "Appended", header64=True, big=True)

    for name, compress in (("raw.mha", False), ("zlib.mha", True), ("raw.mhd", False),
                           ("zlib.mhd", True)):
        w = vtk.vtkMetaImageWriter()
        w.SetInputData(img)
        w.SetFileName(os.path.join(out, name))
        w.SetCompression(compress)
        w.Write()

    for name, binary in (("arrays.vtk", True), ("arrays_ascii.vtk", False)):
        w = vtk.vtkStructuredPointsWriter()
        w.SetInputData(img)
        w.SetFileName(os.path.join(out, name))
        if binary:
            w.SetFileTypeToBinary()
        else:
            w.SetFileTypeToASCII()
        assert w.Write() == 1, name


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    os.makedirs(out, exist_ok=True)
    write_nrrd(out)
    try:
        import vtk  # noqa: F401
    except ImportError as e:
        print("vtk not importable (%s): only the NRRD files were written" % e, file=sys.stderr)
        return 77
    write_vtk(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
