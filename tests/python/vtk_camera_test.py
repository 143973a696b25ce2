#!/usr/bin/env python3
"""vopt's camera terms checked with a real VTK (docs/spec.md §2).

    vtk_camera_test.py VOPT [WORKDIR]

For three volumes with different dims, spacings and origins (made here; two
written as NRRD by hand, one as .vti by VTK's own writer), and three poses
each (one near each pole, one non-canonical), runs

    vopt render FILE --theta T --phi P --png OUT --json --width 128 --height 96

takes the camera terms from its JSON (eye, focal_point, view_up,
view_angle_deg), renders the same volume with VTK (vtkGPUVolumeRayCastMapper
on Mesa under Xvfb, else vtkFixedPointVolumeRayCastMapper; the image data at
the file's origin and spacing, a vtkCamera set from those terms, perspective,
clipping range reset only), reads the window back and compares the
silhouettes (luminance > EPS) of the two images: IoU >= 0.97.

Two negative controls per volume show the comparison can fail: the same
render with the view-up negated, and with the camera placed as if the origin
were ignored, must both stay far below the bound.

Exit 77 (ctest SKIP_RETURN_CODE) with the reason when vtk cannot be imported
or no display is available (without $DISPLAY it starts an Xvfb of its own).
"""
import json
import os
import subprocess
import sys
import tempfile

SKIP = 77
IOU_MIN = 0.97
CONTROL_MAX = 0.8  # a wrong camera must be far from the bound
W, H = 128, 96
EPS = 10  # luminance (0..255) above which a pixel is part of the silhouette

try:
    import numpy as np
except ImportError as e:  # pragma: no cover
    print(f"SKIP: numpy not available ({e})")
    sys.exit(SKIP)
try:
    import vtk
    from vtk.util import numpy_support
except ImportError as e:
    print(f"SKIP: python vtk not available ({e}); install python3-paraview (or python3-vtk9) and run with /usr/bin/python3")
    sys.exit(SKIP)

# The transfer function, the same for both renderers: value range pinned to
# [0, 1], white, opacity 0 up to 0.30 and 1 from 0.32 (a crisp silhouette of
# the region where the field exceeds ~0.31).
TF = {
    "table_size": 1024,
    "density": 1.0,
    "points": [
        {"x": 0.0, "rgba": [1.0, 1.0, 1.0, 0.0]},
        {"x": 0.30, "rgba": [1.0, 1.0, 1.0, 0.0]},
        {"x": 0.32, "rgba": [1.0, 1.0, 1.0, 1.0]},
        {"x": 1.0, "rgba": [1.0, 1.0, 1.0, 1.0]},
    ],
}


def gauss(x, y, z, c, r):
    return np.exp(-(((x - c[0]) / r[0]) ** 2 + ((y - c[1]) / r[1]) ** 2 + ((z - c[2]) / r[2]) ** 2))


def field(dims, blobs):
    """float32 array of shape (nz, ny, nx): the max of Gaussian blobs given in
    index coordinates, so the shape sits off-centre and has no symmetry."""
    nx, ny, nz = dims
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx].astype(np.float64)
    f = np.zeros((nz, ny, nx))
    for c, r, a in blobs:
        f = np.maximum(f, a * gauss(x, y, z, c, r))
    return f.astype("<f4")


VOLUMES = [
    # name, dims, spacing, origin, blobs (centre, radii in index units, amplitude), format
    ("blob_nrrd", (40, 30, 20), (1.0, 2.0, 0.5), (-10.0, 5.0, 100.0),
     [((26, 10, 8), (6, 5, 4), 1.0), ((12, 20, 12), (3, 3, 3), 0.8)], "nrrd"),
    ("lshape_vti", (24, 36, 28), (0.7, 0.4, 1.3), (250.0, -40.0, 7.5),
     [((8, 12, 14), (4, 10, 4), 1.0), ((15, 6, 14), (6, 3, 3), 1.0), ((18, 26, 20), (2.5, 2.5, 2.5), 0.9)], "vti"),
    ("bar_nrrd", (32, 28, 48), (3.0, 2.5, 1.0), (0.0, -1000.0, -50.0),
     [((10, 14, 30), (3, 3, 12), 1.0), ((22, 9, 12), (5, 4, 6), 1.0)], "nrrd"),
]

# The second and third within 0.12 rad of a pole; the last outside
# phi in [-pi/2, pi/2] (vopt renders, and reports the terms of, its canonical
# form (theta + pi, pi - phi)).
POSES = [(0.7, 0.35), (1.2, 1.45), (-2.0, -1.5), (0.5, 2.0)]


def write_nrrd(path, data, spacing, origin):
    nz, ny, nx = data.shape
    sx, sy, sz = spacing
    ox, oy, oz = origin
    header = (
        "NRRD0004\n"
        "type: float\n"
        "dimension: 3\n"
        f"sizes: {nx} {ny} {nz}\n"
        "space: left-posterior-superior\n"
        f"space directions: ({sx!r},0,0) (0,{sy!r},0) (0,0,{sz!r})\n"
        f"space origin: ({ox!r},{oy!r},{oz!r})\n"
        "endian: little\n"
        "encoding: raw\n"
        "\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(data.tobytes())


def image_data(data, spacing, origin):
    nz, ny, nx = data.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    arr = numpy_support.numpy_to_vtk(data.ravel(order="C"), deep=True, array_type=vtk.VTK_FLOAT)
    arr.SetName("density")
    img.GetPointData().SetScalars(arr)
    return img


def write_vti(path, img):
    w = vtk.vtkXMLImageDataWriter()
    w.SetFileName(path)
    w.SetInputData(img)
    if not w.Write():
        raise RuntimeError("vtkXMLImageDataWriter failed on " + path)


class VtkRenderer:
    def __init__(self, img, spacing):
        self.win = vtk.vtkRenderWindow()
        self.win.SetOffScreenRendering(1)
        self.win.SetSize(W, H)
        self.win.SetMultiSamples(0)
        self.ren = vtk.vtkRenderer()
        self.ren.SetBackground(0, 0, 0)
        self.win.AddRenderer(self.ren)
        mapper = vtk.vtkGPUVolumeRayCastMapper()
        mapper.SetInputData(img)
        mapper.SetBlendModeToComposite()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetSampleDistance(0.1 * min(spacing))
        opacity = vtk.vtkPiecewiseFunction()
        for p in TF["points"]:
            opacity.AddPoint(p["x"], p["rgba"][3])
        colour = vtk.vtkColorTransferFunction()
        colour.AddRGBPoint(0.0, 1.0, 1.0, 1.0)
        colour.AddRGBPoint(1.0, 1.0, 1.0, 1.0)
        prop = vtk.vtkVolumeProperty()
        prop.SetScalarOpacity(opacity)
        prop.SetColor(colour)
        prop.SetInterpolationTypeToLinear()
        prop.ShadeOff()
        prop.SetScalarOpacityUnitDistance(min(spacing))
        vol = vtk.vtkVolume()
        vol.SetMapper(mapper)
        vol.SetProperty(prop)
        self.ren.AddVolume(vol)
        # The OpenGL ray caster (Mesa's llvmpipe under Xvfb) samples the
        # silhouette as vopt does. Where it cannot run, the fixed-point CPU
        # ray caster stands in: it leaves a faint sub-pixel halo (luminance
        # well under half) round every silhouette, so its silhouette is
        # taken at half luminance instead.
        self.eps = EPS
        self.mapper_name = "vtkGPUVolumeRayCastMapper"
        if not mapper.IsRenderSupported(self.win, prop):
            mapper = vtk.vtkFixedPointVolumeRayCastMapper()
            mapper.SetInputData(img)
            mapper.SetBlendModeToComposite()
            mapper.SetAutoAdjustSampleDistances(0)
            mapper.SetSampleDistance(0.1 * min(spacing))
            mapper.SetImageSampleDistance(1.0)
            vol.SetMapper(mapper)
            self.eps = 128
            self.mapper_name = "vtkFixedPointVolumeRayCastMapper"

    def render(self, eye, focal, up, angle):
        cam = self.ren.GetActiveCamera()
        cam.ParallelProjectionOff()
        cam.SetPosition(*eye)
        cam.SetFocalPoint(*focal)
        cam.SetViewUp(*up)
        cam.SetViewAngle(angle)  # vertical, like docs/spec.md's fov_y
        self.ren.ResetCameraClippingRange()
        self.win.Render()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(self.win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        out = grab.GetOutput()
        w, h, _ = out.GetDimensions()
        a = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)
        return a  # row 0 at the bottom


def read_png(path):
    r = vtk.vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    out = r.GetOutput()
    w, h, _ = out.GetDimensions()
    return numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)  # row 0 at the bottom


def silhouette(rgb, eps=EPS):
    lum = rgb[..., :3].astype(np.float64).max(axis=2)
    return lum > eps


def iou(a, b):
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum()) / union if union else 1.0


def main():
    if len(sys.argv) < 2:
        print("usage: vtk_camera_test.py VOPT [WORKDIR]")
        return 2
    vopt = sys.argv[1]
    xvfb = None
    if not os.environ.get("DISPLAY"):
        xvfb = start_xvfb()
        if xvfb is None:
            print("SKIP: no X display for VTK's render window and no Xvfb to start one (package xvfb)")
            return SKIP
        os.environ["DISPLAY"] = xvfb[1]
    try:
        return run_cases(vopt)
    finally:
        if xvfb is not None:
            xvfb[0].terminate()
            xvfb[0].wait(10)
            os.close(xvfb[2])


def start_xvfb():
    """An Xvfb of our own, which picks a free display and names it on a pipe
    once it accepts connections (-displayfd): no race with another X server
    starting beside it. The pipe stays open while Xvfb runs (it writes the
    number again on a reset and dies if it cannot; -noreset avoids resets).
    (process, ":N", pipe fd), or None without Xvfb."""
    import shutil
    binary = shutil.which("Xvfb")
    if binary is None:
        return None
    r, w = os.pipe()
    proc = subprocess.Popen([binary, "-displayfd", str(w), "-screen", "0", "1024x768x24", "-nolisten", "tcp",
                             "-noreset"], pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    number = b""
    while not number.endswith(b"\n"):
        chunk = os.read(r, 16)
        if not chunk:
            break
        number += chunk
    if not number.strip().isdigit():
        proc.kill()
        os.close(r)
        return None
    os.environ.pop("XAUTHORITY", None)
    return proc, ":" + number.strip().decode(), r


def run_cases(vopt):
    work = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="vopt_vtk_camera_")
    os.makedirs(work, exist_ok=True)
    tf_path = os.path.join(work, "tf_step.json")
    with open(tf_path, "w") as f:
        json.dump(TF, f)
    failures = []
    for name, dims, spacing, origin, blobs, fmt in VOLUMES:
        data = field(dims, blobs)
        img = image_data(data, spacing, origin)
        path = os.path.join(work, name + "." + fmt)
        if fmt == "nrrd":
            write_nrrd(path, data, spacing, origin)
        else:
            write_vti(path, img)
        renderer = VtkRenderer(img, spacing)
        worst_control = 0.0
        for theta, phi in POSES:
            png = os.path.join(work, f"{name}_{theta:+.2f}_{phi:+.2f}.png")
            cmd = [vopt, "render", path, "--plain", "--theta", repr(theta), "--phi", repr(phi), "--png", png, "--json",
                   "--width", str(W), "--height", str(H), "--tf", tf_path, "--range", "0:1", "--step", "0.25",
                   "--engine", "cpu", "--quiet"]
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                failures.append(f"{name} pose ({theta}, {phi}): vopt render failed: {p.stdout}{p.stderr}")
                continue
            j = json.loads(p.stdout)
            missing = [k for k in ("eye", "focal_point", "view_up", "view_angle_deg") if k not in j]
            if missing:
                failures.append(f"{name}: vopt render --json lacks {missing}")
                continue
            eye, focal, up, angle = j["eye"], j["focal_point"], j["view_up"], j["view_angle_deg"]
            e = renderer.eps
            mine = silhouette(read_png(png), e)
            theirs = silhouette(renderer.render(eye, focal, up, angle), e)
            score = iou(mine, theirs)
            # Negative controls: a flipped view-up, and the origin ignored
            # (the camera where it would be for a volume at 0, 0, 0).
            flipped = iou(mine, silhouette(renderer.render(eye, focal, [-u for u in up], angle), e))
            no_origin = iou(mine, silhouette(renderer.render([x - o for x, o in zip(eye, origin)],
                                                             [c - o for c, o in zip(focal, origin)], up, angle), e))
            worst_control = max(worst_control, flipped, no_origin)
            print(f"{name:11s} [{renderer.mapper_name}] spacing {spacing} origin {origin} theta {theta:+.2f} phi {phi:+.2f}: "
                  f"IoU {score:.4f} ({mine.sum()} vs {theirs.sum()} px); controls: flipped up {flipped:.4f}, "
                  f"origin ignored {no_origin:.4f}")
            if mine.sum() < 50:
                failures.append(f"{name} ({theta}, {phi}): vopt's silhouette has only {mine.sum()} pixels")
            if score < IOU_MIN:
                failures.append(f"{name} ({theta}, {phi}): IoU {score:.4f} < {IOU_MIN}")
            if flipped >= CONTROL_MAX or no_origin >= CONTROL_MAX:
                failures.append(f"{name} ({theta}, {phi}): a wrong camera still matches (flipped {flipped:.4f}, "
                                f"origin ignored {no_origin:.4f}): the comparison cannot tell")
    for f in failures:
        print("FAIL:", f)
    print("vtk_camera_test:", "FAILED" if failures else "OK", f"(VTK {vtk.vtkVersion.GetVTKVersion()})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
