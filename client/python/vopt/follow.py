"""vopt follow: steer a simulation that writes one file per timestep.

    vopt follow DIR --pattern 'out_*.h5' --dataset /T --server ADDR --scene S

watches DIR (inotify, with a polling fallback), reads each new *complete*
file in order, pushes it as a timestep of scene S, asks the server for the
steering pose and writes it beside the file (``out_0042.pose.json``, camera
terms included) and/or as one JSON line per step to ``--stream`` (a file a
viewer can follow, or ``-`` for stdout).

A file counts as complete when its marker exists (``--marker SUFFIX``: the
simulation writes ``out_0042.h5.done`` after closing ``out_0042.h5``), or,
without a marker, when its size and modification time have not changed for
``--settle`` seconds and it opens. The timestep number is the last integer
in the file name (``out_0042.h5`` -> 42), else the file's place in the
order. Files are taken in order of that number, then name.

Formats: HDF5 (``.h5``, ``.hdf5``; ``--dataset PATH``, or the file's only
3-D dataset) through h5py; NetCDF (``.nc``, ``.nc4``; ``--dataset VAR``, or
the only 3-D variable; a leading time axis of length 1 is dropped) through
netCDF4; ``.npy``; and every format the ``vopt`` CLI reads (NRRD, VTK,
``.vti``, MetaImage), pushed by ``vopt push`` so they are read by the same
code as everywhere else. Arrays are ``[z, y, x]`` (x fastest), as the
simulation's C or numpy code writes them; ``spacing`` and ``origin``
attributes of an HDF5 dataset (or NetCDF variable), ``(x, y, z)``, are used
when present, else ``--spacing`` / ``--origin``.

Each pose file holds the pose, its camera terms, the search's facts and,
as ``vopt best --json`` has them, ``warm_started`` and ``move`` (how far
the pose turned and why). A file that fails is reported on stderr and
skipped; the exit status is then 1 (0: every file steered).

``--help`` needs nothing beyond the standard library, and this file also
runs as a script from a checkout (``python3 client/python/vopt/follow.py``),
finding the package in the folder it sits in.
"""
from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import fnmatch
import json
import os
import re
import select
import shutil
import subprocess
import sys
import time
import warnings
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, TextIO, Tuple

if __name__ == "__main__" and not __package__:
    # Run as a file (python3 client/python/vopt/follow.py): the package is
    # the folder this file sits in, not whatever else is on sys.path.
    _HERE = os.path.dirname(os.path.abspath(__file__))
    if sys.path and os.path.abspath(sys.path[0] or os.curdir) == _HERE:
        sys.path.pop(0)  # its siblings (_types.py, ...) are not top-level modules
    sys.path.insert(0, os.path.dirname(_HERE))

if TYPE_CHECKING:  # the package (grpc, numpy) is imported once the arguments are read: --help needs neither
    from vopt._client import Client


class InvalidArgument(ValueError):
    """A file or argument follow cannot use (named in the message)."""

NATIVE_SUFFIXES = (".h5", ".hdf5", ".nc", ".nc4", ".npy")
CLI_SUFFIXES = (".nrrd", ".nhdr", ".vtk", ".vti", ".mha", ".mhd")


def step_of(name: str) -> Optional[int]:
    """The last integer in a file name's stem: ``out_0042.h5`` -> 42."""
    digits = re.findall(r"\d+", os.path.basename(name).split(".")[0])
    return int(digits[-1]) if digits else None


def _vec3(value: Any, what: str) -> Tuple[float, float, float]:
    import numpy as np
    v = tuple(float(x) for x in np.asarray(value, dtype=float).reshape(-1))
    if len(v) != 3:
        raise InvalidArgument("%s has %d values: expected 3 (x, y, z)" % (what, len(v)))
    return v  # type: ignore[return-value]


def _pick(candidates: List[Tuple[str, Any]], dataset: Optional[str], kind: str) -> Tuple[str, Any]:
    """The candidate --dataset names, else the only one. Messages leave the
    file's name to the caller, which puts it in front once."""
    if dataset:
        for name, obj in candidates:
            if name == dataset or name == dataset.lstrip("/"):
                return name, obj
        raise InvalidArgument("no %s named %r (--dataset); its 3-D %ss: %s" %
                              (kind, dataset, kind, ", ".join(n for n, _ in candidates) or "none"))
    if len(candidates) != 1:
        raise InvalidArgument("%d 3-D %ss (%s): name one with --dataset" %
                              (len(candidates), kind, ", ".join(n for n, _ in candidates) or "none"))
    return candidates[0]


def read_native(path: str, dataset: Optional[str]) -> Tuple[Any, Dict[str, Any]]:
    """Reads an HDF5, NetCDF or .npy file: the ``[z, y, x]`` array and its
    ``spacing`` / ``origin`` attributes where it has them."""
    import numpy as np
    lower = path.lower()
    attrs: Dict[str, Any] = {}
    if lower.endswith(".npy"):
        return np.load(path, allow_pickle=False), attrs
    if lower.endswith((".h5", ".hdf5")):
        import h5py  # python3-h5py
        with h5py.File(path, "r") as f:
            found: List[Tuple[str, Any]] = []
            f.visititems(lambda n, o: found.append(("/" + n, o))
                         if isinstance(o, h5py.Dataset) and o.ndim == 3 else None)
            name, ds = _pick(found, "/" + dataset.lstrip("/") if dataset else None, "dataset")
            for key in ("spacing", "origin"):
                if key in ds.attrs:
                    attrs[key] = _vec3(ds.attrs[key], "%s attribute %s" % (name, key))
            return np.asarray(ds[()]), attrs
    import netCDF4  # python3-netcdf4
    with netCDF4.Dataset(path, "r") as f:
        found = []
        for name, var in f.variables.items():
            shape = tuple(d for d in var.shape)
            if len(shape) == 4 and shape[0] == 1:
                shape = shape[1:]
            if len(shape) == 3:
                found.append((name, var))
        name, var = _pick(found, dataset, "variable")
        var.set_auto_mask(False)
        data = np.asarray(var[:])
        if data.ndim == 4:
            data = data[0]
        for key in ("spacing", "origin"):
            if key in var.ncattrs():
                attrs[key] = _vec3(var.getncattr(key), "%s attribute %s" % (name, key))
        return data, attrs


class Inotify:
    """Linux inotify through libc (no module needed); None where unavailable."""

    IN_CLOSE_WRITE, IN_MOVED_TO, IN_CREATE = 0x8, 0x80, 0x100

    def __init__(self, directory: str) -> None:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        self.fd = libc.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
        if self.fd < 0:
            raise OSError(ctypes.get_errno(), "inotify_init1")
        mask = self.IN_CLOSE_WRITE | self.IN_MOVED_TO | self.IN_CREATE
        if libc.inotify_add_watch(self.fd, os.fsencode(directory), mask) < 0:
            err = ctypes.get_errno()
            os.close(self.fd)
            raise OSError(err, "inotify_add_watch " + directory)

    def wait(self, timeout: float) -> None:
        """Returns when something happened in the directory or after timeout."""
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if ready:
            try:
                while os.read(self.fd, 65536):
                    pass
            except BlockingIOError:
                pass

    def close(self) -> None:
        os.close(self.fd)


class Follower:
    """Finds complete files in order and steers each (see the module doc)."""

    def __init__(self, args: argparse.Namespace, client: Client, out: Optional[TextIO]) -> None:
        self.a = args
        self.client = client
        self.out = out
        self.done: set = set()
        self.seen: Dict[str, Tuple[int, float, float]] = {}  # path: (size, mtime, first time seen so)
        self.counter = 0
        self.attempts: Dict[str, int] = {}
        self.failed: List[str] = []  # the files that failed, in order

    def candidates(self) -> List[str]:
        names = [n for n in os.listdir(self.a.directory) if fnmatch.fnmatch(n, self.a.pattern)]
        paths = [os.path.join(self.a.directory, n) for n in names]
        return sorted((p for p in paths if p not in self.done and os.path.isfile(p)),
                      key=lambda p: (step_of(p) if step_of(p) is not None else -1, p))

    def complete(self, path: str, now: float) -> bool:
        if self.a.marker:
            return os.path.exists(path + self.a.marker)
        st = os.stat(path)
        key = (st.st_size, st.st_mtime)
        prev = self.seen.get(path)
        if prev is None or prev[:2] != key:
            self.seen[path] = (key[0], key[1], now)
            return False
        return now - prev[2] >= self.a.settle

    def steer(self, path: str) -> Dict[str, Any]:
        step = step_of(path)
        if step is None:
            step = self.counter
        self.counter = step + 1
        if path.lower().endswith(NATIVE_SUFFIXES):
            array, attrs = read_native(path, self.a.dataset)
            self.client.push(self.a.scene, array, step, spacing=attrs.get("spacing", self.a.spacing),
                             origin=attrs.get("origin", self.a.origin))
        else:
            cmd = [self.a.vopt, "push", path, "--scene", self.a.scene, "--server", self.client.address,
                   "--timestep", str(step), "--quiet", "--json"]
            if self.a.token_file:
                cmd += ["--token-file", self.a.token_file]
            if self.a.dataset:
                cmd += ["--array", self.a.dataset]
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                message = p.stderr.strip().removeprefix("vopt: ") or "vopt push failed (exit %d)" % p.returncode
                for name in (path, os.path.abspath(path)):  # the caller names the file once
                    message = message.removeprefix(name + ": ")
                raise InvalidArgument(message)
        from vopt._warnings import VoptWarning
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always", VoptWarning)
            best = self.client.best_view(self.a.scene, include_views=False)
        for w in said:  # one line each, with the file's name, as the errors
            print("vopt follow: %s: warning: %s" % (path, w.message), file=sys.stderr)
        move = None
        if best.move is not None:
            m = best.move
            move = {"warm": m.warm, "moved_deg": m.moved_deg, "switched_basin": m.switched_basin,
                    "turn_limited": m.turn_limited, "searched": m.searched, "reason": m.reason,
                    "path": [{"theta": t, "phi": f} for t, f in m.path]}
        record = {"file": os.path.abspath(path), "scene": self.a.scene, "step": best.step,
                  "theta": best.theta, "phi": best.phi, "mi_bits": best.mi_bits,
                  "eye": list(best.eye) if best.eye is not None else None,
                  "focal_point": list(best.focal_point) if best.focal_point is not None else None,
                  "view_up": list(best.view_up) if best.view_up is not None else None,
                  "view_angle_deg": best.view_angle_deg,
                  "evaluations": best.evaluations, "converged": best.converged,
                  "noise_bits": best.noise_bits, "margin_bits": best.margin_bits,
                  "warm_started": best.warm_started, "move": move, "flat_landscape": best.flat_landscape}
        if not self.a.no_pose_files:
            stem = path[: -len(os.path.splitext(path)[1])] if os.path.splitext(path)[1] else path
            target = stem + ".pose.json"
            tmp = target + ".tmp"
            with open(tmp, "w") as f:
                json.dump(record, f, indent=1)
                f.write("\n")
            os.replace(tmp, target)
            record["pose_file"] = target
        if self.out is not None:
            self.out.write(json.dumps(record) + "\n")
            self.out.flush()
        return record

    def finish(self, steered: int) -> int:
        """The exit status: 0 when every file steered, else 1 (with a count)."""
        if not self.failed:
            return 0
        print("vopt follow: %d of %d files failed (the first: %s)" % (len(self.failed), steered, self.failed[0]),
              file=sys.stderr)
        return 1

    def run(self) -> int:
        from vopt._errors import Error
        watcher: Optional[Inotify] = None
        if not self.a.poll_only:
            try:
                watcher = Inotify(self.a.directory)
            except (OSError, AttributeError):
                watcher = None  # polling only
        steered = 0
        idle_since = time.monotonic()
        try:
            while True:
                now = time.monotonic()
                progressed = False
                for path in self.candidates():
                    if not self.complete(path, now):
                        break  # in order: a later file waits for this one
                    try:
                        self.steer(path)
                    except OSError as e:
                        # A file that looked complete but does not read
                        # (an HDF5 file still open for writing): look again
                        # after another settle time, three times at most.
                        tries = self.attempts.get(path, 0) + 1
                        self.attempts[path] = tries
                        if tries < 3:
                            self.seen.pop(path, None)
                            break
                        print("vopt follow: %s: %s" % (path, e), file=sys.stderr)
                        self.failed.append(path)
                        if self.a.stop_on_error:
                            return 1
                    except (Error, ValueError) as e:
                        msg = "%s: %s" % (path, e.message if isinstance(e, Error) else e)
                        print("vopt follow: " + msg.replace("\n", "; "), file=sys.stderr)
                        self.failed.append(path)
                        if self.a.stop_on_error:
                            return 1
                    self.done.add(path)
                    steered += 1
                    progressed = True
                    idle_since = now
                    if self.a.count and steered >= self.a.count:
                        return self.finish(steered)
                if self.a.idle_exit and not progressed and now - idle_since >= self.a.idle_exit:
                    return self.finish(steered)
                if progressed:
                    continue
                # A pending file is re-checked after its settle time even if
                # nothing else happens in the directory.
                wait = min(self.a.poll, self.a.settle / 2) if self.seen else self.a.poll
                if watcher is not None:
                    watcher.wait(wait)
                else:
                    time.sleep(wait)
        finally:
            if watcher is not None:
                watcher.close()


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Appends "(default: X)" where a default says something: not for
    None or False, nor where the help names its default itself."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("default" not in text and action.default not in (None, False, "", argparse.SUPPRESS)
                and action.option_strings and action.nargs != 0):
            text += " (default: %(default)s)"
        return text


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="vopt follow", description=__doc__.split("\n\n")[0],
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]).strip(),
                                 formatter_class=_HelpFormatter)
    ap.add_argument("directory", metavar="DIR", help="the folder the simulation writes its timesteps into")
    ap.add_argument("--pattern", default="*", help="file names to take (shell pattern)")
    ap.add_argument("--dataset", default=None,
                    help="HDF5 dataset path / NetCDF variable / VTK array name (default: the only 3-D one)")
    ap.add_argument("--server", default=os.environ.get("VOPT_SERVER", ""), help="vopt-server address (default: $VOPT_SERVER)")
    ap.add_argument("--scene", required=True, help="the scene to push into (created when missing)")
    ap.add_argument("--token-file", default=None, help="bearer token file (default $VOPT_TOKEN)")
    ap.add_argument("--spacing", type=float, nargs=3, default=(1.0, 1.0, 1.0), metavar=("SX", "SY", "SZ"),
                    help="voxel spacing when the file has none (default: 1 1 1)")
    ap.add_argument("--origin", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("OX", "OY", "OZ"),
                    help="origin when the file has none (default: 0 0 0)")
    ap.add_argument("--marker", default="", help="a file counts as complete once FILE+MARKER exists (e.g. .done)")
    ap.add_argument("--settle", type=float, default=1.0,
                    help="without a marker: seconds a file's size and time must stay unchanged")
    ap.add_argument("--poll", type=float, default=1.0, help="seconds between directory scans")
    ap.add_argument("--poll-only", action="store_true", help="no inotify: poll only")
    ap.add_argument("--stream", default=None, help="also write one JSON line per step here ('-': stdout)")
    ap.add_argument("--no-pose-files", action="store_true", help="no FILE.pose.json beside each file")
    ap.add_argument("--count", type=int, default=0, help="stop after this many files (0: never)")
    ap.add_argument("--idle-exit", type=float, default=0.0,
                    help="stop after this many seconds without a new file (0: never)")
    ap.add_argument("--stop-on-error", action="store_true", help="stop at the first file that fails")
    ap.add_argument("--vopt", default=os.environ.get("VOPT_CLI", shutil.which("vopt") or "vopt"),
                    help="the vopt CLI, which pushes the formats it reads (NRRD, VTK, .vti, MetaImage)")
    ap.add_argument("--create", default="", metavar="JSON",
                    help="scene config for create_scene when the scene is missing, e.g. '{\"width\": 128}'")
    a = ap.parse_args(list(argv))
    if not a.server:
        ap.error("no server: give --server ADDR or set VOPT_SERVER")
    if not os.path.isdir(a.directory):
        ap.error("DIR %s is not a folder" % a.directory)
    for name in ("settle", "poll"):
        if not getattr(a, name) > 0:
            ap.error("--%s must be > 0 seconds" % name)
    try:
        a.create_config = json.loads(a.create) if a.create else {}
    except ValueError as e:
        ap.error("--create %s: not JSON (%s)" % (a.create, e))
    if not isinstance(a.create_config, dict):
        ap.error("--create %s: expected a JSON object of scene options, e.g. '{\"width\": 128}'" % a.create)
    return a


def main(argv: Optional[Sequence[str]] = None) -> int:
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        from vopt._client import Client
        from vopt._errors import Error
    except ImportError as e:
        print("vopt follow: %s cannot import the vopt package (%s). Install it into a venv made by Debian's "
              "interpreter (/usr/bin/python3 -m venv --system-site-packages ~/vopt-env; ~/vopt-env/bin/pip install "
              "--no-build-isolation --no-deps ./client/python; see client/python/README.md) and name that "
              "interpreter in $VOPT_PYTHON" % (sys.executable, e), file=sys.stderr)
        return 1
    token = None
    if a.token_file:
        try:
            with open(a.token_file) as f:
                token = f.read().strip()
        except OSError as e:
            print("vopt follow: --token-file %s: %s" % (a.token_file, e.strerror or e), file=sys.stderr)
            return 2
    try:
        client = Client(a.server, token=token)
        try:
            client.get_scene(a.scene)
        except Error as e:
            if e.code != "NOT_FOUND":
                raise
            client.create_scene(a.scene, **a.create_config)
        out: Optional[TextIO] = None
        if a.stream == "-":
            out = sys.stdout
        elif a.stream:
            out = open(a.stream, "a")
        return Follower(a, client, out).run()
    except Error as e:
        print("vopt follow: %s (%s)" % (e.message, e.code), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
