"""Stubs generated at build time (setup.py) from the repository's proto/:
view_optimiser_pb2(_grpc) for vopt.v1, and health_pb2(_grpc) for
grpc.health.v1 (used only when grpcio's own grpc_health is not installed).
Their imports point into this package, so nothing lands at top level.

Run from a checkout that was never built (``PYTHONPATH=client/python``, or
``vopt follow`` finding the package beside the CLI), the stubs are not
here: they are generated from the checkout's proto/ once, into
``$XDG_CACHE_HOME/vopt/stubs-HASH`` (default ``~/.cache``; a temporary
folder where that is not writable), which this package's path then
includes. That needs grpc_tools (Debian: python3-grpc-tools)."""
import hashlib
import os
import tempfile

_HERE = os.path.dirname(os.path.abspath(__file__))


def _stubs_from_checkout() -> str:
    from . import _generate
    package_root = os.path.dirname(os.path.dirname(_HERE))
    proto_dir = _generate.find_proto_dir(package_root)
    if proto_dir is None:
        raise ImportError(
            "vopt: the gRPC stubs were never built (no %s here) and no proto/ folder was found to build them from "
            "(looked in %s): install the package (client/python/README.md) or set VOPT_PROTO_DIR"
            % (_generate.MODULES[0], ", ".join(os.path.abspath(d) for d in _generate.proto_candidates(package_root))))
    digest = hashlib.sha256()
    for proto in sorted(_generate.PROTOS):
        path = os.path.join(proto_dir, proto)
        if os.path.isfile(path):
            with open(path, "rb") as f:
                digest.update(proto.encode() + b"\0" + f.read())
    with open(os.path.join(_HERE, "_generate.py"), "rb") as f:
        digest.update(f.read())
    key = "stubs-" + digest.hexdigest()[:16]
    roots = [os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
             tempfile.gettempdir()]
    last = None
    for root in roots:
        out = os.path.join(root, "vopt", key)
        if all(os.path.isfile(os.path.join(out, m)) for m in _generate.MODULES):
            return out
        try:
            _generate.generate_stubs(proto_dir, out)
            return out
        except OSError as e:
            last = e
        except _generate.StubError as e:
            raise ImportError("vopt: the gRPC stubs were never built (running from the checkout %s): %s; or "
                              "install the package (client/python/README.md)" % (package_root, e)) from None
    raise ImportError("vopt: cannot write the gRPC stubs generated from %s: %s" % (proto_dir, last))


if not os.path.isfile(os.path.join(_HERE, "view_optimiser_pb2.py")):
    __path__.append(_stubs_from_checkout())  # type: ignore[name-defined]  # noqa: F821
