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
