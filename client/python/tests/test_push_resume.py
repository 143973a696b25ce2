"""A push whose connection breaks mid-stream resumes from the offset the
server holds (docs/service.md "Resumable pushes"): a loopback proxy cuts its
first connection after a number of bytes; the push still lands, the same
timestep as an unbroken one, and only the rest went up again."""
import socket
import threading

import numpy as np

import vopt
from conftest import blobs


class CutProxy:
    """Forwards loopback connections to `port`; closes the first once
    `cut_after` bytes went up on it. Counts every byte sent up."""

    def __init__(self, port, cut_after):
        self.upstream, self.cut_after = port, cut_after
        self.bytes_up, self.connections, self.cut = 0, 0, False
        self._lock = threading.Lock()
        self._listen = socket.create_server(("127.0.0.1", 0))
        self.port = self._listen.getsockname()[1]
        self._socks, self._threads = [], []
        self._accept = threading.Thread(target=self._accept_loop, daemon=True)
        self._accept.start()

    def _accept_loop(self):
        while True:
            try:
                c, _ = self._listen.accept()
            except OSError:
                return
            u = socket.create_connection(("127.0.0.1", self.upstream))
            with self._lock:
                first = self.connections == 0
                self.connections += 1
                self._socks += [c, u]
            for args in ((c, u, True, first), (u, c, False, False)):
                t = threading.Thread(target=self._pump, args=args, daemon=True)
                t.start()
                self._threads.append(t)

    def _pump(self, src, dst, up, first):
        sent = 0
        try:
            while True:
                data = src.recv(16384)
                if not data:
                    break
                if up and first and sent + len(data) >= self.cut_after:
                    data = data[:self.cut_after - sent]
                    dst.sendall(data)
                    with self._lock:
                        self.bytes_up += len(data)
                        self.cut = True
                    break
                dst.sendall(data)
                sent += len(data)
                if up:
                    with self._lock:
                        self.bytes_up += len(data)
        except OSError:
            pass
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def close(self):
        self._listen.close()
        with self._lock:
            for s in self._socks:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
        for t in self._threads:
            t.join(10)
        for s in self._socks:
            s.close()


def small_scene(client, name):
    client.create_scene(name, width=32, height=32, value_bins=64, auto_search="never")


def test_a_broken_push_resumes_from_the_held_offset(server, client):
    a = blobs((96, 96, 96))  # 3.4 MiB of float32
    chunk, cut = 64 << 10, 2 << 20
    small_scene(client, "py-whole")
    client.push("py-whole", a, 5)
    want = client.evaluate("py-whole", [(0.4, 0.3)])[0]
    whole = client.get_scene("py-whole").current
    port = int(server.address.rsplit(":", 1)[1])
    # What the server held at the cut is what its reader had taken off the
    # connection (it can lag the bytes sent): a few tries until one resumed
    # from past 0; every one must land the same timestep.
    past_zero = 0
    for attempt in range(4):
        name = "py-resumed%d" % attempt
        small_scene(client, name)
        proxy = CutProxy(port, cut)
        try:
            with vopt.Client("127.0.0.1:%d" % proxy.port, chunk_bytes=chunk) as via:
                r = via.push(name, a, 5)
        finally:
            proxy.close()
        assert proxy.cut and proxy.connections == 2
        assert r.attempts == 2 and r.step == 5
        assert r.resumed_offset < cut and r.resumed_offset % chunk == 0
        got = client.get_scene(name).current
        assert (got.value_min, got.value_max) == (whole.value_min, whole.value_max)
        assert client.evaluate(name, [(0.4, 0.3)])[0] == want  # bit for bit
        if r.resumed_offset > 0:
            assert proxy.bytes_up <= cut + a.nbytes - r.resumed_offset + chunk  # only the rest again
            past_zero += 1
            break
    assert past_zero == 1


def test_upload_offset_of_nothing_held_is_zero(client):
    small_scene(client, "py-none")
    held = client.upload_offset("py-none", "no-such-upload")
    assert held == vopt.UploadOffset(offset=0, total_bytes=0)


def test_without_resumes_the_whole_push_is_sent_again(server, client):
    a = blobs((96, 96, 96))
    small_scene(client, "py-again")
    port = int(server.address.rsplit(":", 1)[1])
    proxy = CutProxy(port, 2 << 20)
    try:
        with vopt.Client("127.0.0.1:%d" % proxy.port, chunk_bytes=64 << 10, push_resumes=0, backoff=0.01) as via:
            r = via.push("py-again", a, 9)
    finally:
        proxy.close()
    assert r.attempts == 2 and r.resumed_offset == 0
    assert proxy.bytes_up >= (2 << 20) + a.nbytes  # the cut part, then all of it
    assert np.isclose(client.get_scene("py-again").current.value_max, float(a.max()))
