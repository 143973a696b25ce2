#!/usr/bin/env python3
"""The vopt Python package (client/python) as a user installs it: copied
with proto/ into WORK (so its build reads ../../proto, as from a checkout,
and nothing is written into the source tree), installed into a fresh venv
made with --system-site-packages by `pip install --no-build-isolation
--no-deps --no-index`, then its pytest suite run against SERVER.

    python_package_test.py --source REPO --server PATH/vopt-server --work DIR
"""
import argparse
import os
import shutil
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source", required=True)
    ap.add_argument("--server", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--cli", required=True, help="the vopt CLI (vopt follow pushes the formats it reads)")
    a = ap.parse_args()
    for module, package in (("venv", "python3-venv"), ("ensurepip", "python3-venv"), ("pytest", "python3-pytest"),
                            ("grpc", "python3-grpcio"), ("grpc_tools", "python3-grpc-tools"),
                            ("numpy", "python3-numpy"), ("setuptools", "python3-setuptools"),
                            ("wheel", "python3-wheel")):
        try:
            __import__(module)
        except ImportError:
            print("FAIL: %s has no %s module: install Debian's %s" % (sys.executable, module, package))
            return 1
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    tree = os.path.join(a.work, "tree")
    ignore = shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".pytest_cache", "*_pb2.py", "*_pb2_grpc.py")
    shutil.copytree(os.path.join(a.source, "client", "python"), os.path.join(tree, "client", "python"), ignore=ignore)
    shutil.copytree(os.path.join(a.source, "proto"), os.path.join(tree, "proto"))
    shutil.copytree(os.path.join(a.source, "client", "paraview"), os.path.join(tree, "client", "paraview"))
    # The README's lines the suite runs as written (the ColorMaps.json line on data/ironprot.nrrd).
    shutil.copy(os.path.join(a.source, "README.md"), os.path.join(tree, "README.md"))
    os.makedirs(os.path.join(tree, "data"))
    shutil.copy(os.path.join(a.source, "data", "ironprot.nrrd"), os.path.join(tree, "data", "ironprot.nrrd"))
    venv = os.path.join(a.work, "venv")
    env = dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_CACHE_DIR="1")
    env.pop("VOPT_PROTO_DIR", None)
    env.pop("PYTHONPATH", None)

    def run(cmd, cwd=None):
        print("+ " + " ".join(cmd), flush=True)
        return subprocess.call(cmd, cwd=cwd, env=env)

    if run([sys.executable, "-m", "venv", "--system-site-packages", venv]) != 0:
        print("FAIL: venv creation")
        return 1
    py = os.path.join(venv, "bin", "python")
    if run([py, "-m", "pip", "install", "--no-build-isolation", "--no-deps", "--no-index", "./client/python"],
           cwd=tree) != 0:
        print("FAIL: pip install")
        return 1
    # The suite from a folder outside the tree: `import vopt` must find the installed package.
    rc = run([py, "-m", "pytest", "-v", "-rs", "-p", "no:cacheprovider", os.path.join(tree, "client", "python", "tests"),
              "--server-bin", a.server, "--cli-bin", a.cli], cwd=a.work)
    if rc == 5:
        print("FAIL: pytest collected no tests")
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
