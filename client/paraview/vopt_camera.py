"""Point ParaView's camera where vopt says: the steering pose of a scene on a
vopt-server, as position, focal point, view-up and view angle; and show the
volume with the scene's own transfer function, so that the picture is the
one vopt optimised.

In pvpython or ParaView's Python shell (the vopt package importable: pip
install ./client/python, or add its folder to sys.path / PYTHONPATH):

    import vopt_camera
    vopt_camera.apply("127.0.0.1:50051", "run1")          # the latest steering pose
    vopt_camera.follow("127.0.0.1:50051", "run1")         # move on every new timestep
    vopt_camera.apply_tf("127.0.0.1:50051", "run1", display)   # the scene's TF on a volume display

From the command line, on an X display (Debian's ParaView renders through
X only, and crashes without one, --force-offscreen-rendering included: on a
machine without a display run it under Xvfb, `xvfb-run -a pvpython ...`):

    pvpython client/paraview/vopt_camera.py --server ADDR --scene NAME \\
        [--data FILE.vti | --data 'out_{step:04d}.vti'] [--array NAME] \\
        [--follow [--count N]] [--search] [--screenshot OUT.png --size W H]

The pose is the scene's latest steering pose (the server's search after its
last push); with none yet, or with --search, the server runs a best-view
search now. The camera terms are world coordinates (the volume's origin and
spacing included), so the volume must be loaded with its own origin and
spacing (a .vti or NRRD file carries them). `--data` is shown with the
scene's transfer function (colours and opacities over the scene's value
range: its fixed_range, else the timestep's min and max; the opacity per
smallest voxel spacing, as vopt composites it) on a black background, as
vopt renders it. With --follow, a `--data` holding `{step}` (Python format,
e.g. `out_{step:04d}.vti`) opens the file of each pose's timestep; a plain
file name is read again at every pose, so a file the simulation rewrites
shows its latest contents.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Dict, Optional, Tuple

# ParaView links its own C++ protobuf; the protobuf module's C++ backend in
# the same process crashes on its first message (SIGSEGV in
# AssignDescriptors). The pure-Python backend does not touch it. It must be
# chosen before google.protobuf is first imported, so here, before vopt.
os.environ.setdefault("PROTOCOL_BUFFERS_PYTHON_IMPLEMENTATION", "python")


def _client(server: Any, token: Optional[str] = None) -> Any:
    if hasattr(server, "get_scene"):  # a vopt.Client already
        return server
    import vopt  # the vopt Python package
    return vopt.Client(server, token=token)


def steering_pose(client: Any, scene: str, search: bool = False) -> Any:
    """The scene's latest steering pose, or a best-view search's answer when
    the scene has none yet (or `search`)."""
    if not search:
        info = client.get_scene(scene)
        if info.history and info.history[-1].eye is not None:
            return info.history[-1]
    return client.best_view(scene, include_views=False)


def set_camera(pose: Any, view: Any = None, render: bool = True) -> Any:
    """Sets the view's camera (the active view by default) from a pose with
    eye, focal_point, view_up and view_angle_deg."""
    from paraview import simple
    if pose.eye is None:
        raise ValueError("pose of step %s has no camera terms (server older than 0.2?)" % getattr(pose, "step", "?"))
    v = view or simple.GetActiveViewOrCreate("RenderView")
    # paraview.simple.Render resets the camera to fit the data the first
    # time a view renders: render once first, so the pose is not undone.
    simple.Render(v)
    v.CameraPosition = list(pose.eye)
    v.CameraFocalPoint = list(pose.focal_point)
    v.CameraViewUp = list(pose.view_up)
    v.CameraViewAngle = float(pose.view_angle_deg)
    v.CameraParallelProjection = 0
    if render:
        simple.Render(v)
    return v


# ------------------------------------------------------------ the scene's transfer function


def tf_tables(config: Dict[str, Any], value_range: Tuple[float, float],
              spacing: Optional[Tuple[float, float, float]] = None) -> Dict[str, Any]:
    """ParaView's terms for a scene's transfer function (docs/spec.md §3),
    from its resolved ``config`` (``SceneInfo.config``) and the value range
    the scene normalises by: ``RGBPoints`` (value, r, g, b, ...) and
    ``Points`` (value, opacity, midpoint 0.5, sharpness 0, ...) over data
    values, RGB interpolation, and ``ScalarOpacityUnitDistance`` (the
    smallest spacing: vopt's opacity is per that distance, its density
    applied). Needs no ParaView."""
    tf = config.get("tf") or {}
    points = sorted(tf.get("points") or [], key=lambda p: p["x"])
    if not points:
        raise ValueError("the scene reports no transfer function points")
    lo, hi = float(value_range[0]), float(value_range[1])
    if not hi > lo:
        hi = lo + 1.0  # a constant field: every value maps to x = 0
    density = float(tf.get("density") or 1.0)
    rgb, opacity = [], []
    for p in points:
        v = lo + float(p["x"]) * (hi - lo)
        r, g, b, a = (float(c) for c in p["rgba"])
        rgb += [v, r, g, b]
        opacity += [v, min(1.0, density * a), 0.5, 0.0]
    out = {"RGBPoints": rgb, "Points": opacity, "ColorSpace": "RGB", "range": (lo, hi)}
    if spacing is not None:
        out["ScalarOpacityUnitDistance"] = float(min(spacing))
    return out


def scene_range(info: Any) -> Tuple[float, float]:
    """The value range a scene's TF spans: its fixed_range, else its current
    timestep's min and max."""
    fixed = info.config.get("fixed_range")
    if fixed is not None:
        return float(fixed[0]), float(fixed[1])
    if info.current is None:
        raise ValueError("scene %s has no timestep yet: no value range to place its transfer function on" % info.name)
    return float(info.current.value_min), float(info.current.value_max)


def apply_tf(server: Any, scene: str, display: Any, array: Optional[str] = None, token: Optional[str] = None,
             info: Any = None) -> Dict[str, Any]:
    """Colours a volume display with the scene's transfer function (colour
    and opacity maps of ``array``, default the display's coloured array or
    its reader's first point array) over the scene's value range; returns
    ``tf_tables``'s terms. ``server``: an address or a ``vopt.Client``."""
    from paraview import simple
    if info is None:
        info = _client(server, token).get_scene(scene)
    # vopt's opacity is per the smallest spacing of the timestep it holds:
    # the same world distance in ParaView, whatever the file's resolution.
    spacing = tuple(info.current.spacing) if info.current is not None else None
    source = getattr(display, "Input", None)
    terms = tf_tables(info.config, scene_range(info), spacing)
    if array is None:
        color = list(getattr(display, "ColorArrayName", []) or [])
        array = color[1] if len(color) > 1 and color[1] else None
    if array is None and source is not None:
        keys = source.PointData.keys()
        if not keys:
            raise ValueError("the data shown has no point array to colour")
        array = keys[0]
    simple.ColorBy(display, ("POINTS", array))
    ctf = simple.GetColorTransferFunction(array)
    ctf.AutomaticRescaleRangeMode = "Never"
    ctf.ColorSpace = terms["ColorSpace"]
    ctf.RGBPoints = terms["RGBPoints"]
    try:
        ctf.ScalarRangeInitialized = 1
    except AttributeError:
        pass
    otf = simple.GetOpacityTransferFunction(array)
    otf.Points = terms["Points"]
    try:
        otf.ScalarRangeInitialized = 1
    except AttributeError:
        pass
    display.LookupTable = ctf
    display.ScalarOpacityFunction = otf
    if "ScalarOpacityUnitDistance" in terms:
        display.ScalarOpacityUnitDistance = terms["ScalarOpacityUnitDistance"]
    return terms


class Shown:
    """A volume file shown volume-rendered in a view with a scene's transfer
    function. ``data``: a file, or a name holding ``{step}`` (Python format,
    e.g. ``out_{step:04d}.vti``) for the file of each timestep. ``update``
    (called with each pose) opens the pose's file, or reads a plain file
    again (a file rewritten in place shows its new contents), and places
    the TF on the scene's value range again."""

    def __init__(self, data: str, view: Any, client: Any, scene: str, array: Optional[str] = None) -> None:
        self.data, self.view, self.client, self.scene, self.array = data, view, client, scene, array
        self.per_step = "{" in data
        self.reader: Any = None
        self.display: Any = None
        self.path: Optional[str] = None

    def path_of(self, step: Any) -> str:
        if not self.per_step:
            return self.data
        try:
            return self.data.format(step=step)
        except (KeyError, IndexError, ValueError) as e:
            raise ValueError("--data %s: not a file name with {step} in it (%s)" % (self.data, e)) from None

    def update(self, step: Any = None) -> str:
        from paraview import simple
        path = self.path_of(step)
        if not os.path.isfile(path):
            raise ValueError("--data %s: no such file%s" % (path, " (step %s)" % step if self.per_step else ""))
        if self.reader is not None and path == self.path:
            simple.ReloadFiles(self.reader)
        else:
            if self.reader is not None:
                simple.Hide(self.reader, self.view)
                simple.Delete(self.reader)
            self.reader = simple.OpenDataFile(path)
            if self.reader is None:
                raise ValueError("ParaView cannot read %s" % path)
            self.display = simple.Show(self.reader, self.view)
            self.display.SetRepresentationType("Volume")
            self.path = path
        self.reader.UpdatePipeline()
        apply_tf(self.client, self.scene, self.display, self.array)
        return path


def apply(server: Any, scene: str, view: Any = None, token: Optional[str] = None, search: bool = False,
          data: Optional[str] = None, array: Optional[str] = None) -> Any:
    """Fetches the scene's steering pose and sets the camera; returns the
    pose. ``data``: also show that volume file with the scene's TF."""
    client = _client(server, token)
    pose = steering_pose(client, scene, search)
    if data:
        from paraview import simple
        Shown(data, view or simple.GetActiveViewOrCreate("RenderView"), client, scene, array).update(pose.step)
    set_camera(pose, view)
    return pose


def follow(server: Any, scene: str, view: Any = None, token: Optional[str] = None, count: int = 0,
           on_pose: Any = None, data: Optional[str] = None, array: Optional[str] = None) -> int:
    """Moves the camera on every steering pose the server streams for the
    scene (each time a timestep lands), until `count` poses (0: until the
    stream ends). ``data``: a volume file shown with the scene's TF, opened
    (a name with ``{step}``) or read again for every pose (see ``Shown``).
    on_pose(pose, view) runs after each move."""
    from paraview import simple
    client = _client(server, token)
    shown = Shown(data, view or simple.GetActiveViewOrCreate("RenderView"), client, scene, array) if data else None
    seen = 0
    with client.watch(scene, latest=True) as poses:
        for pose in poses:
            if shown is not None:
                shown.update(pose.step)
            v = set_camera(pose, view)
            seen += 1
            if on_pose is not None:
                on_pose(pose, v)
            if count and seen >= count:
                break
    return seen


# ------------------------------------------------------------ the command line


def x_display_problem() -> Optional[str]:
    """Why ParaView cannot render here, before it crashes trying: its render
    window is X's (Debian's build) and there is no $DISPLAY. None: fine."""
    if os.environ.get("DISPLAY"):
        return None
    try:
        import vtkmodules.vtkRenderingOpenGL2  # noqa: F401 - registers the platform's render window
        from vtkmodules.vtkRenderingCore import vtkRenderWindow
        kind = vtkRenderWindow().GetClassName()
    except ImportError:
        return None
    if kind != "vtkXOpenGLRenderWindow":
        return None  # EGL or OSMesa: renders without a display
    return ("no X display ($DISPLAY is not set) and this ParaView renders through X only (%s): it would crash "
            "(in XSync, --force-offscreen-rendering too). Run it on a display, or under Xvfb: "
            "xvfb-run -a pvpython %s" % (kind, " ".join(sys.argv) if sys.argv and sys.argv[0] else __file__))


def main(argv: Optional[list] = None) -> int:
    ap = argparse.ArgumentParser(prog="vopt_camera.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--server", default=os.environ.get("VOPT_SERVER", "127.0.0.1:50051"))
    ap.add_argument("--scene", required=True)
    ap.add_argument("--token-file", default=None)
    ap.add_argument("--data", default=None,
                    help="a volume file to show with the scene's transfer function (its own origin and spacing); "
                         "with --follow, a name with {step} (e.g. out_{step:04d}.vti) opens each pose's timestep, "
                         "a plain name is read again at every pose")
    ap.add_argument("--array", default=None, help="the point array of --data to show (default: its first)")
    ap.add_argument("--follow", action="store_true", help="move the camera on every new steering pose")
    ap.add_argument("--count", type=int, default=0, help="with --follow: stop after this many poses")
    ap.add_argument("--search", action="store_true", help="run a best-view search now instead of the latest pose")
    ap.add_argument("--screenshot", default=None, help="save the view here (with --follow: one per pose, _STEP added)")
    ap.add_argument("--size", type=int, nargs=2, default=None, metavar=("W", "H"), help="screenshot size")
    a = ap.parse_args(argv)
    if a.count < 0:
        ap.error("--count must be >= 0")
    if a.size and (a.size[0] < 1 or a.size[1] < 1):
        ap.error("--size W H: both must be >= 1")
    if a.data and "{" in a.data and not a.follow:
        ap.error("--data %s: {step} needs --follow (without it, give the file itself)" % a.data)
    try:
        token = None
        if a.token_file:
            with open(a.token_file) as f:
                token = f.read().strip()
        problem = x_display_problem()
        if problem:
            raise RuntimeError(problem)
        from paraview import simple
        view = simple.GetActiveViewOrCreate("RenderView")
        if a.size:
            view.ViewSize = list(a.size)
        if a.data:  # the picture as vopt renders it: over black, nothing else in it
            try:
                view.UseColorPaletteForBackground = 0
            except AttributeError:
                pass
            view.Background = [0, 0, 0]
            view.OrientationAxesVisibility = 0
        client = _client(a.server, token)
        shown = Shown(a.data, view, client, a.scene, a.array) if a.data else None

        def shoot(pose: Any, v: Any, path: Optional[str]) -> None:
            if a.screenshot:
                out = a.screenshot
                if a.follow:
                    root, ext = os.path.splitext(out)
                    out = "%s_%s%s" % (root, pose.step, ext or ".png")
                kwargs = {"ImageResolution": list(a.size)} if a.size else {}
                simple.SaveScreenshot(out, v, **kwargs)
            print("step %s: theta %.6f phi %.6f  eye %s%s" % (pose.step, pose.theta, pose.phi,
                                                               ", ".join("%.4f" % x for x in pose.eye),
                                                               "  data %s" % path if path else ""), flush=True)

        if a.follow:
            seen = 0
            with client.watch(a.scene, latest=True) as poses:
                for pose in poses:
                    path = shown.update(pose.step) if shown is not None else None
                    v = set_camera(pose, view)
                    shoot(pose, v, path)
                    seen += 1
                    if a.count and seen >= a.count:
                        break
        else:
            pose = steering_pose(client, a.scene, a.search)
            path = shown.update(pose.step) if shown is not None else None
            set_camera(pose, view)
            shoot(pose, view, path)
    except Exception as e:  # one line for the user, whatever failed
        print("vopt_camera: %s" % getattr(e, "message", e), file=sys.stderr)
        return 1
    return 0


def _run_as_script() -> None:
    """main(), leaving the way pvpython and pvbatch survive: a SystemExit
    (sys.exit) once ParaView has rendered makes them crash on the way out
    (exit 139, after the work is done). Success falls off the end of the
    script; a failure leaves with its status at once (os._exit, after
    flushing), before the interpreter tears ParaView down."""
    try:
        rc = main()
    except SystemExit as e:  # argparse: --help (0) or a usage error (2)
        rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if not isinstance(e.code, (int, type(None))):
            print(e.code, file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    if rc:
        os._exit(rc)


if __name__ == "__main__":
    _run_as_script()
