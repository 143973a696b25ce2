"""Fixtures: real vopt-server processes (the built binary, from
--server-bin or $VOPT_SERVER_BIN) on free loopback ports, CPU engine."""
import itertools
import os
import signal
import subprocess
import tempfile
import time

import numpy as np
import pytest

import vopt
from tls_certs import make_certs

TOKEN = "py-test-token-42"


def pytest_addoption(parser):
    parser.addoption("--server-bin", default=os.environ.get("VOPT_SERVER_BIN"),
                     help="path of the vopt-server binary (default: $VOPT_SERVER_BIN)")
    parser.addoption("--cli-bin", default=os.environ.get("VOPT_CLI_BIN"),
                     help="path of the vopt CLI (default: $VOPT_CLI_BIN), for vopt follow's CLI formats")


class Server:
    def __init__(self, binary, extra=()):
        self.dir = tempfile.TemporaryDirectory(prefix="vopt-pytest-")
        port_file = os.path.join(self.dir.name, "address")
        self.log_path = os.path.join(self.dir.name, "server.log")
        self.log = open(self.log_path, "w+")
        self.proc = subprocess.Popen([binary, "--engine", "cpu", "--engine-threads", "2", "--listen", "127.0.0.1:0",
                                      "--port-file", port_file, "--log-level", "warn"] + list(extra),
                                     stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while time.time() < deadline:
            if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
                with open(port_file) as f:
                    self.address = f.read().strip()
                return
            if self.proc.poll() is not None:
                raise RuntimeError("vopt-server exited during start-up: " + self.tail())
            time.sleep(0.05)
        self.proc.kill()
        raise RuntimeError("vopt-server did not start within 30 s")

    def tail(self):
        self.log.flush()
        with open(self.log_path) as f:
            return f.read()[-3000:]

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        log = self.tail()
        self.dir.cleanup()
        return rc, log


@pytest.fixture(scope="session")
def server_bin(request):
    path = request.config.getoption("--server-bin")
    if not path:
        raise pytest.UsageError("give --server-bin PATH (or $VOPT_SERVER_BIN): the vopt-server to test against")
    if not os.access(path, os.X_OK):
        raise pytest.UsageError("--server-bin %s: not an executable" % path)
    return path


@pytest.fixture(scope="session")
def vopt_cli(request):
    path = request.config.getoption("--cli-bin")
    if not path:
        raise pytest.UsageError("give --cli-bin PATH (or $VOPT_CLI_BIN): the vopt CLI")
    if not os.access(path, os.X_OK):
        raise pytest.UsageError("--cli-bin %s: not an executable" % path)
    return path


@pytest.fixture(scope="session")
def server(server_bin):
    s = Server(server_bin)
    yield s
    rc, log = s.stop()
    assert rc == 0, "vopt-server exited %d: %s" % (rc, log)


@pytest.fixture(scope="class")
def token_server(server_bin, tmp_path_factory):
    token_file = tmp_path_factory.mktemp("token") / "token"
    token_file.write_text(TOKEN + "\n")
    s = Server(server_bin, ["--auth-token-file", str(token_file)])
    s.token_file = str(token_file)
    yield s
    rc, log = s.stop()
    assert rc == 0, "vopt-server exited %d: %s" % (rc, log)


@pytest.fixture(scope="class")
def mtls_server(server_bin, tmp_path_factory):
    """A server asking client certificates (--tls-client-ca); .certs is the
    directory of tls_certs.make_certs's files."""
    d = str(tmp_path_factory.mktemp("certs"))
    if not make_certs(d):
        pytest.skip("openssl not available")
    s = Server(server_bin, ["--tls-cert", os.path.join(d, "server.pem"), "--tls-key", os.path.join(d, "server.key"),
                            "--tls-client-ca", os.path.join(d, "ca.pem")])
    s.certs = d
    yield s
    rc, log = s.stop()
    assert rc == 0, "vopt-server exited %d: %s" % (rc, log)


@pytest.fixture(scope="session")
def client(server):
    with vopt.Client(server.address) as c:
        yield c


_names = itertools.count()


@pytest.fixture
def scene(client):
    """A fresh small scene (32x32 images, a short search); deleted afterwards."""
    name = "t%d" % next(_names)
    # The plain search (none of issue 12's additions), small and quick.
    client.create_scene(name, width=32, height=32, value_bins=64, coarse_views=8, max_evals=12, plane_views=0,
                        evals_per_start=0, prune_rounds=0, polish_evals=0)
    yield name
    try:
        client.delete_scene(name)
    except vopt.NotFound:
        pass


def blobs(shape=(20, 22, 24), shift=0.0, dtype=np.float32):
    """Two Gaussian blobs, indexed [z, y, x]; not symmetric in any axis."""
    nz, ny, nx = shape
    z, y, x = np.meshgrid(np.linspace(-0.5, 0.5, nz), np.linspace(-0.5, 0.5, ny), np.linspace(-0.5, 0.5, nx),
                          indexing="ij")
    f = (np.exp(-40 * ((x - 0.2 - shift) ** 2 + (y - 0.1) ** 2 + z ** 2))
         + 0.6 * np.exp(-60 * ((x + 0.2) ** 2 + y ** 2 + (z - 0.15) ** 2)) + 0.05 * x)
    if np.issubdtype(np.dtype(dtype), np.integer):
        info = np.iinfo(dtype)
        lo, hi = max(info.min, -1000), min(info.max, 1000)
        f = lo + (f - f.min()) / (f.max() - f.min()) * (hi - lo)
        return np.round(f).astype(dtype)
    return f.astype(dtype)
