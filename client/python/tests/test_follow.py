"""vopt follow against a real server: a writer script produces HDF5,
NetCDF and NRRD timesteps while follow watches the folder; every step is
pushed in order, once complete, and its pose written beside it."""
import json
import os
import subprocess
import sys

import pytest

import vopt

HERE = os.path.dirname(os.path.abspath(__file__))
WRITER = os.path.join(HERE, "..", "examples", "write_series.py")
STEPS = 4


def run_follow(server, directory, pattern, scene, extra=(), writer_args=None, timeout=120, cli=None):
    # Through the vopt CLI (`vopt follow` hands over to this interpreter) or
    # the module itself.
    env = dict(os.environ, VOPT_PYTHON=sys.executable)
    head = [cli, "follow"] if cli else [sys.executable, "-m", "vopt.follow"]
    follow = subprocess.Popen(head + [str(directory), "--pattern", pattern,
                               "--server", server.address, "--scene", scene, "--poll", "0.1", "--settle", "0.4",
                               "--count", str(STEPS), "--stream", "-", *extra],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if writer_args is not None:
        subprocess.run([sys.executable, WRITER, str(directory), *writer_args], check=True, timeout=timeout)
    out, err = follow.communicate(timeout=timeout)
    return follow.returncode, out, err


@pytest.mark.parametrize("fmt,through_cli", [("h5", True), ("nc", False)])
def test_follow_steers_a_series_as_it_is_written(server, tmp_path, fmt, through_cli, vopt_cli):
    scene = "follow-" + fmt
    rc, out, err = run_follow(server, tmp_path, "out_*." + fmt, scene,
                              writer_args=["--format", fmt, "--steps", str(STEPS), "--first", "40",
                                           "--interval", "0.3"], cli=vopt_cli if through_cli else None)
    assert rc == 0, err
    assert "vopt follow:" not in err, err  # no file read half-done, none failed
    lines = [json.loads(l) for l in out.splitlines() if l.strip()]
    assert [l["step"] for l in lines] == [40, 41, 42, 43]  # every step, in order
    for rec in lines:
        pose_file = os.path.join(str(tmp_path), "out_%04d.pose.json" % rec["step"])
        assert os.path.exists(pose_file)
        with open(pose_file) as f:
            on_disk = json.load(f)
        assert on_disk["theta"] == rec["theta"] and on_disk["step"] == rec["step"]
        assert len(on_disk["eye"]) == 3 and len(on_disk["view_up"]) == 3 and on_disk["view_angle_deg"] > 0
        assert on_disk["mi_bits"] > 0
        # The move and its reason, as `vopt best --json` has them (issue 38, item 8)
        move = on_disk["move"]
        assert set(move) == {"warm", "moved_deg", "switched_basin", "turn_limited", "searched", "reason", "path"}
        assert isinstance(move["reason"], str) and move["reason"]
        assert move["warm"] == (rec["step"] != 40) and on_disk["warm_started"] == move["warm"]
        assert move["moved_deg"] >= 0 and isinstance(move["path"], list)
        assert on_disk["flat_landscape"] is False
        assert rec["move"] == move
    c = vopt.Client(server.address)
    info = c.get_scene(scene)
    assert info.current.step == 43
    # The file's spacing and origin attributes reached the server.
    assert tuple(info.current.spacing) == (1.0, 1.5, 0.5)
    assert tuple(info.current.origin) == (-3.0, 2.0, 10.0)
    # The pose written for the last step is the server's answer for it (the
    # scene's history entry of that step).
    last = info.history[-1]
    assert last.step == 43
    assert last.mi_bits == lines[-1]["mi_bits"] and last.theta == lines[-1]["theta"]


def test_follow_with_a_marker_and_files_already_there(server, tmp_path, vopt_cli):
    # NRRD files, read by the vopt CLI's own reader; written before follow
    # starts; complete only once FILE.done exists.
    subprocess.run([sys.executable, WRITER, str(tmp_path), "--format", "nrrd", "--steps", str(STEPS),
                    "--interval", "0"], check=True)
    for k in range(STEPS - 1):
        open(os.path.join(str(tmp_path), "out_%04d.nrrd.done" % k), "w").close()
    follow = subprocess.Popen([sys.executable, "-m", "vopt.follow", str(tmp_path), "--pattern", "out_*.nrrd",
                               "--server", server.address, "--scene", "follow-nrrd", "--marker", ".done",
                               "--poll", "0.1", "--count", str(STEPS), "--stream", "-", "--vopt", vopt_cli,
                               "--create", '{"width": 64, "height": 64}'],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    import time
    c = vopt.Client(server.address)

    def current():
        try:
            info = c.get_scene("follow-nrrd")
        except vopt.NotFound:
            return None
        return info.current.step if info.has_timestep else None

    deadline = time.time() + 60
    while time.time() < deadline and current() != STEPS - 2:
        time.sleep(0.1)
    assert current() == STEPS - 2
    time.sleep(1.0)
    assert current() == STEPS - 2  # the last file has no marker yet: not taken
    open(os.path.join(str(tmp_path), "out_%04d.nrrd.done" % (STEPS - 1)), "w").close()
    out, err = follow.communicate(timeout=60)
    assert follow.returncode == 0, err
    steps = [json.loads(l)["step"] for l in out.splitlines() if l.strip()]
    assert steps == list(range(STEPS))
    assert tuple(c.get_scene("follow-nrrd").current.origin) == (-3.0, 2.0, 10.0)


def test_follow_refuses_bad_arguments(server, tmp_path):
    p = subprocess.run([sys.executable, "-m", "vopt.follow", str(tmp_path / "missing"), "--server", server.address,
                        "--scene", "x"], capture_output=True, text=True)
    assert p.returncode != 0 and "missing" in p.stderr
    (tmp_path / "two.h5").write_bytes(b"")
    import h5py
    import numpy as np
    with h5py.File(str(tmp_path / "out_0001.h5"), "w") as f:
        f["a"] = np.zeros((4, 4, 4), np.float32)
        f["b"] = np.ones((4, 4, 4), np.float32)
    p = subprocess.run([sys.executable, "-m", "vopt.follow", str(tmp_path), "--pattern", "out_*.h5",
                        "--server", server.address, "--scene", "bad", "--settle", "0.2", "--poll", "0.1",
                        "--count", "1"], capture_output=True, text=True, timeout=60)
    assert "2 3-D datasets" in p.stderr and "--dataset" in p.stderr, p.stderr


# ------------------------------------------------------------ issue 38, items 6 and 7

SCRIPT = os.path.normpath(os.path.join(HERE, "..", "vopt", "follow.py"))  # the checkout's file


def test_follow_help_needs_only_the_standard_library():
    # -I -S: no site-packages at all (no grpc, no numpy, no vopt installed):
    # what `vopt follow --help` meets on a machine without the package.
    p = subprocess.run(["/usr/bin/python3", "-I", "-S", SCRIPT, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: vopt follow") and "--dataset" in p.stdout and "--pattern" in p.stdout
    assert "(default: None)" not in p.stdout
    assert "(default: the only 3-D one) (default" not in p.stdout.replace("\n", " ")
    for line in p.stdout.replace("\n                        ", " ").splitlines():
        assert line.count("default") <= 1, line
    # Without the package, the arguments are read and the message says what to install, in one line.
    p = subprocess.run(["/usr/bin/python3", "-I", "-S", SCRIPT, "/", "--scene", "x", "--server", "127.0.0.1:1"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "cannot import the vopt package" in p.stderr and "/usr/bin/python3 -m venv" in p.stderr
    assert "Traceback" not in p.stderr


def test_follow_runs_from_a_checkout_as_a_script(server, tmp_path):
    np = pytest.importorskip("numpy")
    pytest.importorskip("grpc_tools", reason="generating the stubs from proto/ needs python3-grpc-tools")
    if not os.path.isfile(os.path.join(HERE, "..", "..", "..", "proto", "vopt", "v1", "view_optimiser.proto")):
        pytest.skip("no proto/ beside client/python")
    from conftest import blobs
    np.save(str(tmp_path / "out_0007.npy"), blobs((12, 14, 16)))
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    # /usr/bin/python3 -I: no PYTHONPATH, no venv: the script finds the package in the folder it sits in
    p = subprocess.run(["/usr/bin/python3", "-I", SCRIPT, str(tmp_path), "--pattern", "out_*.npy", "--server",
                        server.address, "--scene", "follow-script", "--settle", "0.2", "--poll", "0.1", "--count", "1",
                        "--stream", "-", "--create", '{"width": 32, "height": 32}'],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout.splitlines()[-1])
    assert rec["step"] == 7 and os.path.exists(str(tmp_path / "out_0007.pose.json"))
    assert os.listdir(str(tmp_path / "cache" / "vopt")), "the stubs were not generated into the cache"


def test_follow_wrong_dataset_fails_with_a_clear_status(server, tmp_path):
    h5py = pytest.importorskip("h5py")
    import numpy as np
    for k in range(2):
        with h5py.File(str(tmp_path / ("out_%04d.h5" % k)), "w") as f:
            f["T"] = np.random.default_rng(k).random((6, 6, 6), dtype=np.float32)
    p = subprocess.run([sys.executable, "-m", "vopt.follow", str(tmp_path), "--pattern", "out_*.h5", "--dataset",
                        "/nope", "--server", server.address, "--scene", "bad-dataset", "--settle", "0.2",
                        "--poll", "0.1", "--count", "2"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, (p.returncode, p.stderr)  # every file failed: not 0
    lines = p.stderr.splitlines()
    for k in range(2):
        name = str(tmp_path / ("out_%04d.h5" % k))
        line = [l for l in lines if name in l and "files failed" not in l]
        assert len(line) == 1 and line[0].count("out_%04d.h5" % k) == 1, lines  # the name once
        assert "no dataset named '/nope'" in line[0] and "/T" in line[0], line[0]
    assert "2 of 2 files failed" in p.stderr
    # One good file and one bad: still 1, and the summary counts the bad one
    with h5py.File(str(tmp_path / "out_0002.h5"), "w") as f:
        f["other"] = np.zeros((6, 6, 6), np.float32)
    p = subprocess.run([sys.executable, "-m", "vopt.follow", str(tmp_path), "--pattern", "out_000[12].h5",
                        "--dataset", "/T", "--server", server.address, "--scene", "bad-dataset", "--settle", "0.2",
                        "--poll", "0.1", "--count", "2", "--no-pose-files"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "1 of 2 files failed" in p.stderr, p.stderr
    # --create that is not JSON is an argument error, not a traceback
    p = subprocess.run([sys.executable, "-m", "vopt.follow", str(tmp_path), "--server", server.address, "--scene",
                        "x", "--create", "{width: 1}"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--create" in p.stderr and "Traceback" not in p.stderr
