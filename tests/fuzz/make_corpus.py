#!/usr/bin/env python3
"""Writes the fuzzers' seed corpora (tests/fuzz/corpus/<harness>/seed_*).

Volume seeds come from tests/data/formats (detached headers renamed to the
scratch folder's data.raw / data.raw.gz, see fuzz_util.h) plus hand-written
cases; TF seeds are project JSON and ParaView presets of every colour
space; request seeds are vopt.v1 messages serialised with protoc's Python
output (needs protoc and python3-protobuf: /usr/bin/python3 make_corpus.py).
Crash regressions are committed beside the seeds as crash_* and are not
touched here. Re-run after changing a format's test files.
"""
import gzip
import os
import pathlib
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

here = pathlib.Path(__file__).resolve().parent
root = here.parent.parent
formats = root / "tests" / "data" / "formats"
corpus = here / "corpus"


def put(harness, name, data):
    d = corpus / harness
    d.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (d / ("seed_" + name)).write_bytes(data)


def clean():
    for d in corpus.glob("*"):
        for f in d.glob("seed_*"):
            f.unlink()


floats8x8x2 = struct.pack("<128f", *[i * 0.25 for i in range(128)])


def nrrd():
    for f in ["ref.nrrd", "ref_label.nrrd", "bzip2.nrrd"]:
        put("nrrd", f, (formats / f).read_bytes())
    base = "NRRD0004\ntype: float\ndimension: 3\nsizes: %s\nspacings: 1 2 0.5\nendian: little\n"
    put("nrrd", "detached.nhdr", base % "8 8 2" + "encoding: raw\ndata file: data.raw\n")
    put("nrrd", "detached_gz.nhdr", base % "4 4 4" + "encoding: gzip\ndata file: data.raw.gz\n")
    put("nrrd", "list.nhdr", base % "8 4 2" + "encoding: raw\nbyte skip: -1\ndata file: LIST 2\ndata.raw\ndata.raw\n")
    put("nrrd", "printf.nhdr", base % "4 4 2" + "encoding: raw\nline skip: 1\ndata file: data.raw%.0d 1 2 1 2\n")
    put("nrrd", "ascii.nrrd", (base % "2 2 3").replace("float", "short") + "encoding: ascii\n\n" +
        " ".join(str(i - 5) for i in range(12)) + "\n")
    gz_header = ((base % "4 4 2").replace("little", "big").replace("float", "uint16") +
                 "kinds: domain domain domain\nencoding: gzip\n\n")
    put("nrrd", "gzip.nrrd", gz_header.encode() + gzip.compress(struct.pack(">32H", *range(32)), mtime=0))
    put("nrrd", "space.nrrd", ("NRRD0005\ntype: double\ndimension: 3\nspace: right-anterior-superior\n"
                               "sizes: 2 2 2\nspace directions: (1,0,0) (0,2,0) (0,0,3)\nspace origin: (1,2,3)\n"
                               "kinds: domain domain domain\nencoding: raw\n\n").encode() +
        struct.pack("<8d", 1e308, -1, 0, 1, 2, 3, float("nan"), 5))


def vtk():
    for f in ["arrays.vtk", "arrays_ascii.vtk"]:
        put("vtk_legacy", f, (formats / f).read_bytes())
    put("vtk_legacy", "small_ascii.vtk",
        "# vtk DataFile Version 3.0\nfuzz\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
        "SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 8\nVECTORS v float\n" + "0 0 0 " * 8 + "\n"
        "FIELD f 2\nlabel 1 8 int\n1 2 3 4 5 6 7 8\ndensity 1 8 double\n0 1 2 3 4 5 6 7\n"
        "SCALARS s unsigned_char 1\nLOOKUP_TABLE default\n1 2 3 4 5 6 7 8\n")
    put("vtk_legacy", "small_binary.vtk",
        b"# vtk DataFile Version 2.0\nfuzz\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 3 2\n"
        b"ASPECT_RATIO 1 2 3\nORIGIN 0 0 0\nPOINT_DATA 12\nSCALARS density short\nLOOKUP_TABLE default\n" +
        struct.pack(">12h", *range(-6, 6)) + b"\nMETADATA\nINFORMATION 0\n\n")


def vti():
    for f in ["ascii.vti", "binary.vti", "appended_raw.vti", "zlib_binary.vti", "zlib_appended.vti",
              "big_endian.vti", "appended_base64.vti"]:
        data = (formats / f).read_bytes()
        if len(data) > 9000:
            continue
        put("vti", f, data)
    import base64
    payload = struct.pack("<Q", 32) + struct.pack("<8f", *range(8))
    put("vti", "uint64_inline.vti",
        '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64"><ImageData WholeExtent="0 1 0 1 1 2" Origin="0 0 0" Spacing="1 1 1">'
        '<Piece Extent="0 1 0 1 1 2"><PointData Scalars="density"><DataArray type="Float32" Name="density" '
        'format="binary">' + base64.b64encode(payload).decode() + '</DataArray></PointData></Piece>'
        '</ImageData></VTKFile>\n')


def metaimage():
    for f in ["raw.mha", "zlib.mha"]:
        put("metaimage", f, (formats / f).read_bytes())
    hdr = ("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = %s\n"
           "CompressedData = %s\nElementSpacing = 0.5 1 2\nDimSize = %s\nElementType = %s\n")
    put("metaimage", "detached.mhd", hdr % ("False", "False", "8 8 2", "MET_FLOAT") + "ElementDataFile = data.raw\n")
    put("metaimage", "headersize.mhd", hdr % ("True", "False", "4 4 2", "MET_SHORT") +
        "HeaderSize = -1\nElementDataFile = data.raw\n")
    body = zlib.compress(struct.pack("<8i", *range(8)))
    put("metaimage", "zlib_local.mha", (hdr % ("False", "True", "2 2 2", "MET_INT") +
        "CompressedDataSize = %d\nElementDataFile = LOCAL\n" % len(body)).encode() + body)
    put("metaimage", "list.mhd", hdr % ("False", "False", "8 4 2", "MET_UCHAR") +
        "ElementDataFile = LIST 2D\ndata.raw\ndata.raw\n")


def tf():
    put("tf", "rainbow.json", (root / "data" / "tf_rainbow.json").read_bytes())
    rgb = "[0, 0, 0, 0, 0.5, 1, 0, 0, 1, 1, 1, 1]"
    for cs in ["RGB", "HSV", "Lab", "CIELAB", "Diverging", "Step"]:
        put("tf", "preset_%s.json" % cs.lower(),
            '{"Name": "p%s", "ColorSpace": "%s", "RGBPoints": %s, "Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}' % (cs, cs, rgb))
    put("tf", "hsvwrap.json", '[{"Name": "w", "ColorSpace": "HSV", "HSVWrap": true, "RGBPoints": [-5, 1, 0, 0, 5, 0, 0, 1]}]')
    put("tf", "many.json", '#preset Cool\n[\n // ParaView style\n {"Name": "a", "RGBPoints": [0,0,0,0, 1,1,1,1],},\n'
        ' /* two */ {"Name": "cool", "ColorSpace": "Diverging", "RGBPoints": [0,0.23,0.299,0.754, 1,0.706,0.016,0.15]},\n'
        ' {"Name": "cat", "IndexedColors": [1, 0, 0], "Annotations": ["0", "zero"]},\n]\n')
    put("tf", "project.json", '{"table_size": 2, "density": 0.5, "points": [{"x": 1, "rgba": [1, 1, 1, 1]}, {"x": 0, "rgba": [0, 0, 0, 0]}]}')
    put("tf", "unknown_name.json", '#preset nope\n[{"Name": "Viridis", "RGBPoints": [0,0,0,0,1,1,1,1]}]')


def request():
    tmp = tempfile.mkdtemp()
    try:
        subprocess.check_call(["protoc", "-I", str(root / "proto"), "--python_out=" + tmp,
                               str(root / "proto" / "vopt" / "v1" / "view_optimiser.proto")])
        sys.path.insert(0, tmp)
        from vopt.v1 import view_optimiser_pb2 as pb

        def req(kind, name, msg):
            put("request", name, bytes([kind]) + msg.SerializeToString())

        cfg = pb.SceneConfig()
        cfg.tf.points.add(x=0, rgba=[0, 0, 0, 0])
        cfg.tf.points.add(x=1, rgba=[1, 0.5, 0.2, 0.8])
        cfg.tf.table_size = 64
        cfg.tf.density = 2
        cfg.camera.distance = 3
        cfg.camera.fov_y_deg = 40
        cfg.camera.width = 16
        cfg.camera.height = 12
        cfg.metric.value_bins = 32
        cfg.metric.colour_levels = 4
        cfg.metric.step_factor = 0.5
        cfg.metric.count = pb.COUNT_MODE_ALL
        cfg.metric.estimator = pb.ESTIMATOR_PLUGIN
        cfg.metric.ert = 0.9
        cfg.metric.fixed_range.lo = -1
        cfg.metric.fixed_range.hi = 5
        cfg.metric.nan_policy = pb.NAN_POLICY_EMPTY
        cfg.metric.sampling = pb.SAMPLING_FAST
        cfg.optimiser.coarse_views.value = 8
        cfg.optimiser.max_evals.value = 10
        cfg.optimiser.tol_deg.value = 2
        cfg.history_size = 3
        req(0, "create.bin", pb.CreateSceneRequest(name="s-1.a_b", config=cfg))
        req(0, "create_default.bin", pb.CreateSceneRequest(name="s"))
        req(1, "update.bin", pb.UpdateSceneRequest(name="s", config=pb.SceneConfig(disable_auto_best_view=True)))
        req(2, "evaluate.bin", pb.EvaluateViewRequest(scene="s", poses=[pb.Pose(theta=0.1, phi=0.2),
                                                                         pb.Pose(theta=-7, phi=3)]))
        b = pb.BestViewRequest(scene="s", seeds=[pb.Pose(theta=1, phi=0.5)], reference=True)
        b.optimiser.objective = pb.OBJECTIVE_MINIMIZE
        b.optimiser.starts.value = 2
        b.optimiser.speculate.value = True
        b.optimiser.initial_step_deg.value = 5
        req(3, "bestview.bin", b)
        req(4, "map_grid.bin", pb.MapViewsRequest(scene="s", grid=pb.Grid(n_theta=4, n_phi=3)))
        req(4, "map_fib.bin", pb.MapViewsRequest(scene="s", fibonacci=20))
        req(5, "render.bin", pb.RenderViewRequest(scene="s", pose=pb.Pose(theta=0.5, phi=-0.3), width=8, height=6))
        h = pb.PushTimestepRequest()
        h.header.scene = "s"
        h.header.step = 3
        h.header.nx, h.header.ny, h.header.nz = 2, 2, 2
        h.header.dtype = pb.DataType.Value(pb.DataType.keys()[-1])
        h.header.origin.x = 1
        req(6, "push_header.bin", h)
        req(6, "push_chunk_f64.bin", pb.PushTimestepRequest(chunk=struct.pack("<8d", 0, 1, 2, 3, 4, 5, 6, float("nan")) + b"\0" * 5))
        req(6, "push_chunk_u8.bin", pb.PushTimestepRequest(chunk=bytes(range(24))))
        req(7, "sceneconfig.bin", cfg)
        req(8, "get.bin", pb.GetSceneRequest(name="bad name!"))
    finally:
        shutil.rmtree(tmp)


clean()
nrrd()
vtk()
vti()
metaimage()
tf()
request()
for d in sorted(corpus.iterdir()):
    files = list(d.iterdir())
    print(d.name, len(files), "files", sum(f.stat().st_size for f in files), "bytes")
