"""Point ParaView's camera where vopt says: the steering pose of a scene on a
vopt-server, as position, focal point, view-up and view angle.

In pvpython or ParaView's Python shell (the vopt package importable: pip
install ./client/python, or add its folder to sys.path / PYTHONPATH):

    import vopt_camera
    vopt_camera.apply("127.0.0.1:50051", "run1")          # the latest steering pose
    vopt_camera.follow("127.0.0.1:50051", "run1")         # move on every new timestep

From the command line:

    pvpython client/paraview/vopt_camera.py --server ADDR --scene NAME \\
        [--data FILE.vti] [--follow [--count N]] [--search] [--screenshot OUT.png --size W H]

The pose is the scene's latest steering pose (the server's search after its
last push); with none yet, or with --search, the server runs a best-view
search now. The camera terms are world coordinates (the volume's origin and
spacing included), so the volume must be loaded with its own origin and
spacing (a .vti or NRRD file carries them).
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Optional

# ParaView links its own C++ protobuf; the protobuf module's C++ backend in
# the same process crashes on its first message (SIGSEGV in
# AssignDescriptors). The pure-Python backend does not touch it. It must be
# chosen before google.protobuf is first imported, so here, before vopt.
os.environ.setdefault("PROTOCOL_BUFFERS_PYTHON_IMPLEMENTATION", "python")


def _client(server: str, token: Optional[str] = None) -> Any:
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


def apply(server: str, scene: str, view: Any = None, token: Optional[str] = None, search: bool = False) -> Any:
    """Fetches the scene's steering pose and sets the camera; returns the pose."""
    pose = steering_pose(_client(server, token), scene, search)
    set_camera(pose, view)
    return pose


def follow(server: str, scene: str, view: Any = None, token: Optional[str] = None, count: int = 0,
           on_pose: Any = None) -> int:
    """Moves the camera on every steering pose the server streams for the
    scene (each time a timestep lands), until `count` poses (0: until the
    stream ends). on_pose(pose, view) runs after each move."""
    client = _client(server, token)
    seen = 0
    with client.watch(scene, latest=True) as poses:
        for pose in poses:
            v = set_camera(pose, view)
            seen += 1
            if on_pose is not None:
                on_pose(pose, v)
            if count and seen >= count:
                break
    return seen


def _show(data: str, view: Any) -> None:
    """Loads a volume and shows it volume-rendered."""
    from paraview import simple
    reader = simple.OpenDataFile(data)
    if reader is None:
        raise ValueError("ParaView cannot read %s" % data)
    display = simple.Show(reader, view)
    display.SetRepresentationType("Volume")
    arrays = reader.PointData.keys()
    if arrays:
        simple.ColorBy(display, ("POINTS", arrays[0]))
        display.RescaleTransferFunctionToDataRange(True, False)


def main(argv: Optional[list] = None) -> int:
    ap = argparse.ArgumentParser(prog="vopt_camera.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--server", default=os.environ.get("VOPT_SERVER", "127.0.0.1:50051"))
    ap.add_argument("--scene", required=True)
    ap.add_argument("--token-file", default=None)
    ap.add_argument("--data", default=None, help="a volume file to show (its own origin and spacing)")
    ap.add_argument("--follow", action="store_true", help="move the camera on every new steering pose")
    ap.add_argument("--count", type=int, default=0, help="with --follow: stop after this many poses")
    ap.add_argument("--search", action="store_true", help="run a best-view search now instead of the latest pose")
    ap.add_argument("--screenshot", default=None, help="save the view here (with --follow: one per pose, _STEP added)")
    ap.add_argument("--size", type=int, nargs=2, default=None, metavar=("W", "H"), help="screenshot size")
    a = ap.parse_args(argv)
    token = open(a.token_file).read().strip() if a.token_file else None
    from paraview import simple
    view = simple.GetActiveViewOrCreate("RenderView")
    if a.size:
        view.ViewSize = list(a.size)
    if a.data:
        _show(a.data, view)

    def shoot(pose: Any, v: Any) -> None:
        if a.screenshot:
            out = a.screenshot
            if a.follow:
                root, ext = os.path.splitext(out)
                out = "%s_%s%s" % (root, pose.step, ext or ".png")
            kwargs = {"ImageResolution": list(a.size)} if a.size else {}
            simple.SaveScreenshot(out, v, **kwargs)
        print("step %s: theta %.6f phi %.6f  eye %s" % (pose.step, pose.theta, pose.phi,
                                                        ", ".join("%.4f" % x for x in pose.eye)))

    try:
        if a.follow:
            follow(a.server, a.scene, view, token, a.count, shoot)
        else:
            pose = apply(a.server, a.scene, view, token, a.search)
            shoot(pose, view)
    except Exception as e:  # one line for the user, whatever failed
        print("vopt_camera: %s" % getattr(e, "message", e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
