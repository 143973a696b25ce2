"""The README's steering loop, extracted and run against the real server,
so it cannot rot."""
import contextlib
import io
import os
import re
import warnings

import vopt

README = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "README.md")


def readme_loop():
    text = open(README).read()
    m = re.search(r"<!-- readme-loop:[^>]*-->\s*```python\n(.*?)```", text, re.S)
    assert m, "README.md lost its readme-loop block"
    return m.group(1)


def test_readme_loop_is_short():
    assert len(readme_loop().rstrip("\n").splitlines()) <= 15


def run_loop():
    out = io.StringIO()
    with contextlib.redirect_stdout(out), warnings.catch_warnings():
        warnings.simplefilter("error", vopt.VoptWarning)  # the README's loop says nothing it need not
        exec(compile(readme_loop(), "README.md", "exec"), {"__name__": "readme"})
    print(out.getvalue())
    return out.getvalue().splitlines()


def test_readme_loop_runs(server, monkeypatch, client):
    monkeypatch.setenv("VOPT_SERVER", server.address)
    lines = run_loop()
    assert len(lines) == 4
    for step, line in enumerate(lines):
        assert re.fullmatch(r"step %d: theta [+-]\d\.\d{3} phi [+-]\d\.\d{3} MI \d+\.\d{3} bits" % step, line), line
    s = client.get_scene("blobs")
    assert s.current.step == 3 and s.current.dims == (48, 48, 48)
    client.delete_scene("blobs")


def test_readme_loop_runs_twice(server, monkeypatch, client):
    # Issue 38 item 2: the second run met "AlreadyExists: scene 'blobs' already exists".
    monkeypatch.setenv("VOPT_SERVER", server.address)
    try:
        first = run_loop()
        second = run_loop()
        assert len(first) == len(second) == 4
        assert client.get_scene("blobs").current.step == 3
    finally:
        client.delete_scene("blobs")


def readme_block(tag):
    text = open(README).read()
    m = re.search(r"<!-- %s:[^>]*-->\s*```python\n(.*?)```" % tag, text, re.S)
    assert m, "README.md lost its %s block" % tag
    return m.group(1)


def test_readme_async_loop_gets_a_pose_every_second(server, monkeypatch, client):
    # Issue 35: an AsyncPusher at 10 Hz and a watcher; before the automatic
    # search kept to its budget the watcher got one pose, after the pushes.
    import time
    monkeypatch.setenv("VOPT_SERVER", server.address)
    printed = []
    def record(*args, **kwargs):
        printed.append((time.monotonic(), " ".join(str(a) for a in args)))
    g = {"__name__": "readme", "print": record}
    with warnings.catch_warnings():
        warnings.simplefilter("error", vopt.VoptWarning)
        exec(compile(readme_loop(), "README.md", "exec"), g)
        t0 = time.monotonic()
        exec(compile(readme_block("readme-async"), "README.md", "exec"), g)
        t1 = time.monotonic()
    try:
        poses = [t for t, line in printed if t >= t0 and re.fullmatch(r"step \d+: theta [+-]\d\.\d{3} phi [+-]\d\.\d{3}", line)]
        seconds = t1 - t0
        print("README async loop: %d poses in %.1f s while pushing at 10 Hz (%.2f a second)" %
              (len(poses), seconds, len(poses) / seconds))
        assert "pushed" in printed[-1][1], printed[-1]
        # At least a pose a second on an idle machine (docs/benchmarks.md);
        # two at the least here, where other tests share the cores.
        assert len(poses) >= 2, printed
    finally:
        client.delete_scene("orbit")
        client.delete_scene("blobs")
