"""Builds the vopt Python package. The gRPC stubs are generated here, at
build time, from the repository's proto/ (found as ../../proto from this
folder, or $VOPT_PROTO_DIR) with grpc_tools.protoc, into vopt/_proto/, and
their imports rewritten into that namespace (no top-level vopt.v1 or grpc
package). No pyproject.toml on purpose: pip then builds with the installed
setuptools, so `pip install ./client/python` needs no package index."""
import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def _load_generator():
    """vopt/_proto/_generate.py (the stub generator the package shares),
    loaded by path: the vopt package itself is not importable yet."""
    spec = importlib.util.spec_from_file_location("_vopt_generate", os.path.join(HERE, "vopt", "_proto", "_generate.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_gen = _load_generator()


def check_build_modules():
    """What building needs and Debian's packages give /usr/bin/python3
    only: refused with the fix named, before setuptools' own error
    ("invalid command 'bdist_wheel'") says nothing of the cause."""
    if any(a in ("sdist", "--help", "-h", "--version", "--name", "clean") for a in sys.argv[1:]):
        return
    needed = [("setuptools", "python3-setuptools"), ("grpc_tools", "python3-grpc-tools")]
    if any(cmd in sys.argv for cmd in ("bdist_wheel", "dist_info")):
        needed.append(("wheel", "python3-wheel"))
    missing = []
    for module, package in needed:
        try:
            __import__(module)
        except ImportError:
            missing.append((module, package))
    if missing:
        sys.exit("vopt setup.py: %s cannot import %s (Debian: %s). Debian's Python packages serve /usr/bin/python3 "
                 "only; a python3 from pyenv or conda, and a venv made from it, cannot see them. Make the venv with "
                 "Debian's interpreter:\n    /usr/bin/python3 -m venv --system-site-packages ~/vopt-env\n"
                 "    ~/vopt-env/bin/pip install --no-build-isolation --no-deps ./client/python"
                 % (sys.executable, ", ".join(m for m, _ in missing), " ".join(p for _, p in missing)))


def generate_stubs(out_dir):
    """Generates vopt/_proto/*_pb2.py and *_pb2_grpc.py into out_dir."""
    proto_dir = _gen.find_proto_dir(HERE)
    if proto_dir is None:
        sys.exit("vopt setup.py: proto/vopt/v1/view_optimiser.proto not found (looked in %s); build from the "
                 "repository's client/python or set VOPT_PROTO_DIR to its proto/ folder"
                 % ", ".join(os.path.abspath(d) for d in _gen.proto_candidates(HERE)))
    try:
        _gen.generate_stubs(proto_dir, out_dir)
    except _gen.StubError as e:
        sys.exit("vopt setup.py: %s" % e)


check_build_modules()

from setuptools import setup  # noqa: E402 - after the check, which names what is missing
from setuptools.command.build_py import build_py  # noqa: E402
from setuptools.command.develop import develop  # noqa: E402


class BuildPy(build_py):
    """build_py, then the stubs into the build tree."""

    def run(self):
        super().run()
        if not self.dry_run:
            generate_stubs(os.path.join(self.build_lib, "vopt", "_proto"))


class Develop(develop):
    """Editable installs: the stubs into the source tree (git-ignored)."""

    def run(self):
        generate_stubs(os.path.join(HERE, "vopt", "_proto"))
        super().run()


with open(os.path.join(HERE, "README.md")) as f:
    long_description = f.read()

setup(
    name="vopt",
    version="0.1.0",
    description="Python client of vopt-server: best views of a resident simulation volume by mutual information",
    long_description=long_description,
    long_description_content_type="text/markdown",
    license="see the repository",
    packages=["vopt", "vopt._proto"],
    package_data={"vopt": ["py.typed"]},
    python_requires=">=3.8",
    # Debian: python3-grpcio python3-protobuf python3-numpy python3-crc32c
    # (crc32c is optional at run time: a pure-Python fallback is built in).
    install_requires=["grpcio", "protobuf", "numpy", "crc32c"],
    cmdclass={"build_py": BuildPy, "develop": Develop},
    zip_safe=False,
)
