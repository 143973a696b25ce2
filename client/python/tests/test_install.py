"""The README's install lines (issue 38, item 1), run as written -- from the
repository's root, `~` a fresh home -- with a python3 first on PATH that is
not Debian's (a pyenv or conda interpreter where one is installed, else a
stand-in that fails): the lines must not depend on which python3 PATH finds.
And what a user who gets it wrong sees: setup.py's own message naming the
fix, not setuptools' "invalid command 'bdist_wheel'"."""
import glob
import os
import re
import shutil
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE = os.path.normpath(os.path.join(HERE, ".."))
ROOT = os.path.normpath(os.path.join(PACKAGE, "..", ".."))  # the repository (or its copy with proto/)
README = os.path.join(PACKAGE, "README.md")
FIX = "/usr/bin/python3 -m venv --system-site-packages ~/vopt-env"


def install_blocks():
    text = open(README).read()
    m = re.search(r"<!-- readme-install:[^>]*-->(.*?)\n## ", text, re.S)
    assert m, "README.md lost its readme-install marker"
    blocks = re.findall(r"```\n(.*?)```", m.group(1), re.S)
    assert len(blocks) == 2, "expected the README's two install ways, found %d blocks" % len(blocks)
    return [[line.strip() for line in b.strip().splitlines()] for b in blocks]


def foreign_python():
    """A python3 that is not Debian's and cannot see Debian's packages:
    pyenv's or conda's where installed, else None."""
    which = shutil.which("python3")
    candidates = ([which] if which else []) + glob.glob(os.path.expanduser("~/.pyenv/versions/*/bin/python3")) + \
        glob.glob("/opt/conda/bin/python3") + glob.glob(os.path.expanduser("~/miniconda3/bin/python3"))
    for c in candidates:
        r = subprocess.run([c, "-c", "import sys; print(sys.executable)"], capture_output=True, text=True)
        real = r.stdout.strip()  # through pyenv's shim to the interpreter itself
        if r.returncode != 0 or not real or os.path.realpath(real).startswith("/usr/"):
            continue
        if subprocess.run([real, "-c", "import grpc_tools"], capture_output=True).returncode != 0:
            return real
    return None


def path_with_a_foreign_python3(tmp_path):
    """PATH with a python3 first that is not /usr/bin/python3."""
    shim = tmp_path / "foreign-bin"
    shim.mkdir()
    real = foreign_python()
    target = shim / "python3"
    if real:
        target.symlink_to(real)
    else:
        target.write_text("#!/bin/sh\necho 'python3 (a stand-in for pyenv or conda): not Debian'\"'\"'s interpreter' >&2\n"
                          "exit 3\n")
        target.chmod(0o755)
    return str(shim) + os.pathsep + os.environ.get("PATH", "/usr/bin:/bin")


def clean_env(home, path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "VOPT_PROTO_DIR", "PYTHONHOME", "PIP_REQUIRE_VIRTUALENV")}
    env.update(HOME=str(home), PATH=path, PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_CACHE_DIR="1")
    return env


def test_readme_install_lines_use_debians_interpreter():
    for lines in install_blocks():
        assert lines[0] == FIX, "the venv must be made by /usr/bin/python3 (Debian's), got %r" % lines[0]


@pytest.mark.parametrize("way", [1, 2])
def test_readme_install_lines_run_as_written(tmp_path, way):
    if not os.path.isfile(os.path.join(ROOT, "proto", "vopt", "v1", "view_optimiser.proto")):
        pytest.skip("no proto/ beside client/python: not a checkout")
    if not os.access("/usr/bin/python3", os.X_OK):
        pytest.skip("no /usr/bin/python3 (not a Debian machine)")
    home = tmp_path / "home"
    home.mkdir()
    env = clean_env(home, path_with_a_foreign_python3(tmp_path))
    for build in (os.path.join(PACKAGE, "build"), os.path.join(PACKAGE, "vopt.egg-info")):
        shutil.rmtree(build, ignore_errors=True)  # an in-tree build of another way must not help this one
    for line in install_blocks()[way - 1]:
        p = subprocess.run(["bash", "-c", line], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, "README line %r failed (exit %d):\n%s%s" % (line, p.returncode, p.stdout, p.stderr)
    py = str(home / "vopt-env" / "bin" / "python")
    p = subprocess.run([py, "-c", "import vopt, vopt._proto.view_optimiser_pb2 as m; print(vopt.__file__, m.__file__)"],
                       cwd=str(tmp_path), env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert str(home / "vopt-env") in p.stdout, "vopt imported from elsewhere: " + p.stdout


def test_a_python_without_debians_packages_is_told_the_fix(tmp_path):
    # /usr/bin/python3 -S sees no dist-packages, as pyenv's or conda's
    # python3 does not: setup.py names what is missing and the line to use.
    p = subprocess.run(["/usr/bin/python3", "-S", os.path.join(PACKAGE, "setup.py"), "bdist_wheel"],
                       cwd=str(tmp_path), capture_output=True, text=True, timeout=60)
    assert p.returncode != 0
    assert "vopt setup.py:" in p.stderr and "cannot import" in p.stderr and "grpc_tools" in p.stderr, p.stderr
    assert FIX in p.stderr, p.stderr
    assert "invalid command" not in p.stderr


def test_a_foreign_venv_install_says_the_fix(tmp_path):
    real = foreign_python()
    if not real:
        pytest.skip("no pyenv or conda python3 here to make a foreign venv from")
    venv = tmp_path / "foreign-env"
    env = clean_env(tmp_path, os.environ.get("PATH", "/usr/bin:/bin"))
    subprocess.run([real, "-m", "venv", "--system-site-packages", str(venv)], check=True, env=env, timeout=120)
    for build in (os.path.join(PACKAGE, "build"), os.path.join(PACKAGE, "vopt.egg-info")):
        shutil.rmtree(build, ignore_errors=True)
    p = subprocess.run([str(venv / "bin" / "pip"), "install", "--no-build-isolation", "--no-deps", "--no-index",
                        "./client/python"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    out = p.stdout + p.stderr
    assert p.returncode != 0
    if "vopt setup.py" not in out and ("setuptools.build_meta" in out or "No module named 'setuptools'" in out):
        pytest.skip("that venv has no setuptools: pip stops before setup.py runs (README says what it prints)")
    assert FIX in out, out
