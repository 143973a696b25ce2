"""client/paraview/vopt_camera.py in a real ParaView (Debian's pvbatch on an
Xvfb display): it fetches the scene's steering pose from the server and sets the
view's camera; ParaView's image of the volume (loaded from a .vti with its
own spacing and origin) must have the silhouette of vopt's RenderView at the
same pose. Skipped, with the reason, where ParaView or Xvfb is missing."""
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import vopt

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT_DIR = os.path.normpath(os.path.join(HERE, "..", "..", "paraview"))
W, H = 128, 96
IOU_MIN = 0.97
# White, opacity 0 up to 0.30 and 1 from 0.32 over a pinned [0, 1] range:
# a crisp silhouette of where the field exceeds ~0.31, the same in both.
TF = {"table_size": 1024, "density": 1.0,
      "points": [{"x": 0.0, "rgba": [1, 1, 1, 0]}, {"x": 0.30, "rgba": [1, 1, 1, 0]},
                 {"x": 0.32, "rgba": [1, 1, 1, 1]}, {"x": 1.0, "rgba": [1, 1, 1, 1]}]}

DRIVER = r'''
import json, sys
from paraview import simple
import vopt_camera
server, scene, data, out, w, h = sys.argv[1:7]
w, h = int(w), int(h)
view = simple.GetActiveViewOrCreate("RenderView")
view.ViewSize = [w, h]
view.OrientationAxesVisibility = 0
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.Background = [0, 0, 0]
reader = simple.XMLImageDataReader(FileName=[data])
d = simple.Show(reader, view)
d.SetRepresentationType("Volume")
simple.ColorBy(d, ("POINTS", "f"))
ctf = simple.GetColorTransferFunction("f")
ctf.AutomaticRescaleRangeMode = "Never"
ctf.RGBPoints = [0.0, 1, 1, 1, 1.0, 1, 1, 1]
otf = simple.GetOpacityTransferFunction("f")
otf.Points = [0.0, 0, 0.5, 0, 0.30, 0, 0.5, 0, 0.32, 1, 0.5, 0, 1.0, 1, 0.5, 0]
d.ScalarOpacityUnitDistance = float(sys.argv[7])
d.ScalarOpacityFunction = otf
if len(sys.argv) > 8 and sys.argv[8] == "follow":
    got = []
    vopt_camera.follow(server, scene, view, count=1, on_pose=lambda p, v: got.append(p))
    pose = got[0]
else:
    pose = vopt_camera.apply(server, scene, view)
simple.SaveScreenshot(out, view, ImageResolution=[w, h])
print(json.dumps({"step": pose.step, "theta": pose.theta, "phi": pose.phi, "eye": list(pose.eye)}))
'''


def blob_field(shape):
    nz, ny, nx = shape
    z, y, x = np.mgrid[0:nz, 0:ny, 0:nx].astype(np.float64)
    f = np.exp(-(((x - 0.35 * nx) / (0.2 * nx)) ** 2 + ((y - 0.5 * ny) / (0.25 * ny)) ** 2 +
                 ((z - 0.6 * nz) / (0.3 * nz)) ** 2))
    f += 0.8 * np.exp(-(((x - 0.75 * nx) / (0.1 * nx)) ** 2 + ((y - 0.3 * ny) / (0.1 * ny)) ** 2 +
                        ((z - 0.3 * nz) / (0.15 * nz)) ** 2))
    return (f / f.max()).astype(np.float32)


def write_vti(path, data, spacing, origin):
    vtk = pytest.importorskip("vtk", reason="VTK (python3-paraview or python3-vtk9) writes the .vti ParaView reads")
    from vtk.util import numpy_support
    nz, ny, nx = data.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    arr = numpy_support.numpy_to_vtk(data.reshape(-1), deep=True)
    arr.SetName("f")
    img.GetPointData().SetScalars(arr)
    w = vtk.vtkXMLImageDataWriter()
    w.SetFileName(path)
    w.SetInputData(img)
    assert w.Write() == 1


def silhouette(rgb, eps=10):
    return rgb[..., :3].astype(np.float64).max(axis=2) > eps


def read_png(path):
    with open(path, "rb") as f:
        return np.asarray(vopt.decode_png(f.read()))


def run_on_xvfb(cmd, env, timeout):
    """Runs cmd on an Xvfb of our own. Xvfb picks a free display and names it
    on a pipe once it accepts connections (-displayfd); the pipe stays open
    while it runs (Xvfb writes the number again when it resets, and dies if
    it cannot), and -noreset keeps it from resetting when a client leaves."""
    r, w = os.pipe()
    proc = subprocess.Popen([shutil.which("Xvfb"), "-displayfd", str(w), "-screen", "0", "1024x768x24",
                             "-nolisten", "tcp", "-noreset"], pass_fds=(w,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    os.close(w)
    try:
        number = b""
        while not number.endswith(b"\n"):
            chunk = os.read(r, 16)
            if not chunk:
                break
            number += chunk
        if not number.strip().isdigit():
            pytest.fail("Xvfb did not start (exit %s)" % proc.poll())
        return subprocess.run(cmd, capture_output=True, text=True,
                              env=dict(env, DISPLAY=":" + number.strip().decode()), timeout=timeout)
    finally:
        proc.terminate()
        proc.wait(10)
        os.close(r)


@pytest.mark.parametrize("mode", ["apply", "follow"])
def test_paraview_camera_matches_vopts_render(server, tmp_path, mode):
    pvbatch = shutil.which("pvbatch")
    if not pvbatch or not shutil.which("Xvfb"):
        pytest.skip("ParaView's pvbatch (Debian: paraview, python3-paraview) or Xvfb (xvfb) not installed")
    spacing, origin = (1.0, 2.0, 0.5), (-10.0, 5.0, 100.0)
    data = blob_field((20, 30, 40))
    vti = str(tmp_path / "blob.vti")
    write_vti(vti, data, spacing, origin)
    c = vopt.Client(server.address)
    scene = "pv-" + mode
    c.create_scene(scene, tf=TF, width=W, height=H, fixed_range=(0.0, 1.0),
                   step_factor=0.25, auto_best_view=True)
    c.push(scene, data, 0, spacing=spacing, origin=origin)
    deadline = time.time() + 60
    while time.time() < deadline and not c.get_scene(scene).history:
        time.sleep(0.1)
    assert c.get_scene(scene).history, "the server's search after the push did not finish"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    shot = str(tmp_path / "paraview.png")
    vopt_pkg = os.path.dirname(os.path.dirname(os.path.abspath(vopt.__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SCRIPT_DIR, vopt_pkg]))
    env.pop("XAUTHORITY", None)
    p = run_on_xvfb([pvbatch, str(driver), server.address, scene, vti, shot, str(W), str(H),
                     str(min(spacing)), mode], env, timeout=180)
    assert p.returncode == 0, p.stdout + p.stderr
    pose = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    latest = c.get_scene(scene).history[-1]
    assert pose["theta"] == latest.theta and pose["phi"] == latest.phi  # the steering pose, not another
    ours = c.render(scene, (pose["theta"], pose["phi"]))
    theirs = read_png(shot)
    assert theirs.shape[:2] == (H, W)
    a, b = silhouette(np.asarray(ours)), silhouette(theirs)
    assert a.sum() > 200, "vopt's image shows almost nothing: the test volume or TF is wrong"
    iou = float(np.logical_and(a, b).sum()) / float(np.logical_or(a, b).sum())
    print("ParaView silhouette IoU %.4f at theta %.4f phi %.4f (%d px)" % (iou, pose["theta"], pose["phi"], a.sum()))
    assert iou >= IOU_MIN, "IoU %.4f < %.2f (vopt %d px, ParaView %d px)" % (iou, IOU_MIN, a.sum(), b.sum())
