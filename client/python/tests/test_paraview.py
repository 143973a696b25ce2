"""client/paraview/vopt_camera.py in a real ParaView (Debian's pvbatch on an
Xvfb display): it fetches the scene's steering pose from the server and sets the
view's camera; ParaView's image of the volume (loaded from a .vti with its
own spacing and origin) must have the silhouette of vopt's RenderView at the
same pose. Skipped, with the reason, where ParaView or Xvfb is missing."""
import json
import math
import random
import os
import shutil
import signal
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


# ------------------------------------------------------------ issue 38, items 10 to 13 and 18

SCRIPT = os.path.join(SCRIPT_DIR, "vopt_camera.py")
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))


def paraview_env(tmp_path):
    vopt_pkg = os.path.dirname(os.path.dirname(os.path.abspath(vopt.__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SCRIPT_DIR, vopt_pkg]),
               XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop("XAUTHORITY", None)
    return env


def xvfb_run(cmd, **kw):
    """`xvfb-run -a CMD`, the way the docs say to run the script without a
    display. Two xvfb-run -a starting at once both take the first free
    display (:99) and one loses ("bad X server connection"): start the
    search at a random number, and try once more on that race."""
    for attempt in range(2):
        full = ["xvfb-run", "-a", "-n", str(random.randint(100, 30000))] + list(cmd)
        if kw.get("background"):
            return subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=kw["env"],
                                    start_new_session=True)  # killed as a group: Xvfb too
        p = subprocess.run(full, capture_output=True, text=True, env=kw["env"], timeout=kw.get("timeout", 180))
        if "bad X server connection" not in p.stderr:
            return p
    return p


def need(*programs):
    missing = [p for p in programs if not shutil.which(p)]
    if missing:
        pytest.skip("%s not installed (Debian: paraview, python3-paraview, xvfb, xauth)" % ", ".join(missing))


def scene_with(c, name, data, spacing=(1.0, 2.0, 0.5), origin=(-10.0, 5.0, 100.0), **config):
    try:
        c.delete_scene(name)
    except vopt.NotFound:
        pass
    c.create_scene(name, width=W, height=H, auto_search="always", **config)
    c.push(name, data, 0, spacing=spacing, origin=origin)
    deadline = time.time() + 60
    while time.time() < deadline and not c.get_scene(name).history:
        time.sleep(0.1)
    assert c.get_scene(name).history, "the server's search after the push did not finish"
    return c.get_scene(name).history[-1]


def compare(ours, theirs):
    """(silhouette IoU, mean |RGB difference| over the union) of two images."""
    a, b = silhouette(np.asarray(ours)), silhouette(theirs)
    union = np.logical_or(a, b)
    iou = float(np.logical_and(a, b).sum()) / max(1.0, float(union.sum()))
    diff = np.abs(np.asarray(ours)[..., :3].astype(float) - theirs[..., :3].astype(float))[union].mean()
    return iou, float(diff), int(a.sum())


@pytest.mark.parametrize("program", ["pvpython", "pvbatch"])
def test_the_script_exits_0_after_its_work(server, tmp_path, program):
    # Item 10: sys.exit(main()) made pvpython and pvbatch crash on the way
    # out (139) after a successful screenshot. Run under xvfb-run (item 11).
    need(program, "xvfb-run", "xauth")
    c = vopt.Client(server.address)
    scene_with(c, "pv-exit", blob_field((12, 14, 16)))
    shot = str(tmp_path / "shot.png")
    p = xvfb_run([program, SCRIPT, "--server", server.address, "--scene", "pv-exit",
                  "--screenshot", shot, "--size", str(W), str(H)], env=paraview_env(tmp_path))
    assert p.returncode == 0, (p.returncode, p.stdout + p.stderr)
    assert os.path.getsize(shot) > 0 and "step 0:" in p.stdout
    # A failure after ParaView started: its own status (1) and one line, not a crash
    p = xvfb_run([program, SCRIPT, "--server", server.address, "--scene", "pv-nope"], env=paraview_env(tmp_path))
    assert p.returncode == 1 and "vopt_camera: scene 'pv-nope' not found" in p.stderr, (p.returncode, p.stderr)


def test_without_a_display_it_says_to_use_xvfb_run(server, tmp_path):
    # Item 11: Debian's ParaView renders through X only and crashed (XSync,
    # SIGSEGV) without a display; now the script says what to run instead.
    need("pvpython")
    env = paraview_env(tmp_path)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    p = subprocess.run(["pvpython", SCRIPT, "--server", server.address, "--scene", "pv-exit"], capture_output=True,
                       text=True, env=env, timeout=180)
    if p.returncode == 0:
        pytest.skip("this ParaView renders without a display (EGL or OSMesa)")
    assert p.returncode == 1, (p.returncode, p.stderr)
    assert "no X display" in p.stderr and "xvfb-run -a pvpython" in p.stderr, p.stderr


def make_tf_scene(c, name, data, tf_kind):
    if tf_kind == "default":
        return scene_with(c, name, data)
    # Colour over value, partly transparent, denser than 1, over a pinned range
    tf = {"table_size": 256, "density": 2.0,
          "points": [{"x": 0.0, "rgba": [1, 0, 0, 0]}, {"x": 0.25, "rgba": [1, 0, 0, 0]},
                     {"x": 0.5, "rgba": [1, 0.5, 0, 0.05]}, {"x": 1.0, "rgba": [0, 1, 0.3, 0.4]}]}
    return scene_with(c, name, data, tf=tf, fixed_range=(0.0, 1.2))


@pytest.mark.parametrize("tf_kind", ["default", "custom"])
def test_the_picture_is_the_one_vopt_optimised(server, tmp_path, tf_kind):
    # Item 13: --data was shown in ParaView's own colours and opacities;
    # now with the scene's transfer function, range, density and vopt's
    # black background. The test sets nothing up in ParaView itself.
    need("pvbatch", "xvfb-run", "xauth")
    spacing, origin = (1.0, 2.0, 0.5), (-10.0, 5.0, 100.0)
    data = blob_field((20, 30, 40))
    vti = str(tmp_path / "blob.vti")
    write_vti(vti, data, spacing, origin)
    c = vopt.Client(server.address)
    pose = make_tf_scene(c, "pv-tf-" + tf_kind, data, tf_kind)
    shot = str(tmp_path / "pv.png")
    p = xvfb_run(["pvbatch", SCRIPT, "--server", server.address, "--scene", "pv-tf-" + tf_kind, "--data", vti,
                  "--screenshot", shot, "--size", str(W), str(H)], env=paraview_env(tmp_path))
    assert p.returncode == 0, p.stdout + p.stderr
    ours = c.render("pv-tf-" + tf_kind, (pose.theta, pose.phi))
    iou, diff, n = compare(ours, read_png(shot))
    print("TF %s: IoU %.3f, mean |RGB diff| %.2f over %d px" % (tf_kind, iou, diff, n))
    assert n > 100, "vopt's image shows almost nothing: the test volume or TF is wrong"
    assert iou >= 0.9 and diff <= 12.0, (iou, diff)


@pytest.mark.parametrize("data_form", ["rewritten", "per_step"])
def test_follow_shows_the_timestep_of_each_pose(server, tmp_path, data_form):
    # Item 12: --follow's screenshots showed the volume --data named at the
    # start, whatever the pose's timestep. Now a plain --data file is read
    # again at every pose (a simulation that rewrites it), and a --data
    # name with {step} opens each pose's own file.
    need("pvbatch", "xvfb-run", "xauth")
    spacing, origin = (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)
    first = blob_field((20, 30, 40))
    second = np.ascontiguousarray(first[:, ::-1, ::-1])  # the blobs on the other side
    name = "pv-follow-" + data_form

    def file_of(step):
        return str(tmp_path / ("data.vti" if data_form == "rewritten" else "data_%04d.vti" % step))

    c = vopt.Client(server.address)
    write_vti(file_of(0), first, spacing, origin)
    pose0 = scene_with(c, name, first, spacing, origin)
    vopt0 = c.render(name, (pose0.theta, pose0.phi))
    data_arg = file_of(0) if data_form == "rewritten" else str(tmp_path / "data_{step:04d}.vti")
    shots = str(tmp_path / "shot.png")
    proc = xvfb_run(["pvbatch", SCRIPT, "--server", server.address, "--scene", name, "--follow", "--count", "2",
                     "--data", data_arg, "--screenshot", shots, "--size", str(W), str(H)],
                    env=paraview_env(tmp_path), background=True)
    try:
        shot0 = str(tmp_path / "shot_0.png")
        deadline = time.time() + 120
        while time.time() < deadline and not os.path.exists(shot0) and proc.poll() is None:
            time.sleep(0.1)
        assert os.path.exists(shot0), "no screenshot of the first pose: %s" % (proc.communicate(timeout=30),)
        time.sleep(0.5)
        write_vti(file_of(1), second, spacing, origin)
        c.push(name, second, 1, spacing=spacing, origin=origin)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, out + err
    pose1 = c.get_scene(name).history[-1]
    assert pose1.step == 1
    vopt1 = c.render(name, (pose1.theta, pose1.phi))
    for step, ours in ((0, vopt0), (1, vopt1)):
        iou, diff, n = compare(ours, read_png(str(tmp_path / ("shot_%d.png" % step))))
        print("%s step %d: IoU %.3f, mean |RGB diff| %.2f over %d px" % (data_form, step, iou, diff, n))
        assert n > 100 and iou >= 0.9, (step, iou, diff)


def test_readme_colormaps_line_works(tmp_path, vopt_cli):
    # Item 18: the README pointed at ColorMaps.json, which Debian's ParaView
    # does not ship as a file; it now says how to export it, and the line
    # that uses it runs.
    readme = os.path.join(ROOT, "README.md")
    if not os.path.isfile(readme) or not os.path.isfile(os.path.join(ROOT, "data", "ironprot.nrrd")):
        pytest.skip("the repository's README.md and data/ are not beside client/python")
    lines = [l.strip() for l in open(readme).read().splitlines()]
    export = [l for l in lines if "export_presets.py" in l and l.startswith("pvpython ")]
    use = [l for l in lines if "--tf ColorMaps.json" in l and l.startswith("$vopt ")]
    assert export, "README.md says nowhere how to get ColorMaps.json (pvpython client/paraview/export_presets.py)"
    assert use, "README.md lost its --tf ColorMaps.json line"
    need("pvpython")
    cmd = export[0].split("#")[0].replace("client/paraview/", SCRIPT_DIR + "/")
    p = subprocess.run(["bash", "-c", cmd], cwd=str(tmp_path), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    presets = json.load(open(str(tmp_path / "ColorMaps.json")))
    assert any(p.get("Name") == "Cool to Warm" for p in presets)
    # The README's line as written, with a small image and search for speed
    cmd = use[0].split("#")[0].replace("$vopt", vopt_cli).replace("data/", os.path.join(ROOT, "data") + "/")
    cmd += " --width 32 --height 32 --coarse 16 --plane-views 0 --max-evals 10"
    p = subprocess.run(["bash", "-c", cmd], cwd=str(tmp_path), capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
