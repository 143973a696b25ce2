#!/usr/bin/env python3
"""Interoperability: drives vopt-server from Python (Debian's python3-grpcio)
with stubs generated from the .proto inside the test, so the API is proven
usable without the C++ client.

    interop_test.py --server PATH/vopt-server --proto-dir PATH/proto
"""
import argparse
import math
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time

TOKEN = "interop-token-123"


def crc32c(data, crc=0):
    """CRC-32C (Castagnoli), table-driven; fine for test-sized data."""
    table = crc32c.table
    if table is None:
        table = []
        for i in range(256):
            c = i
            for _ in range(8):
                c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
            table.append(c)
        crc32c.table = table
    crc ^= 0xFFFFFFFF
    for b in data:
        crc = table[(crc ^ b) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


crc32c.table = None


def generate_stubs(proto_dir, out_dir):
    from grpc_tools import protoc
    import grpc_tools
    include = os.path.join(os.path.dirname(grpc_tools.__file__), "_proto")
    # The health proto goes under another path: a generated "grpc" package
    # would shadow grpcio's own (the wire name grpc.health.v1 is unchanged).
    health_dir = os.path.join(out_dir, "_protos", "vopt_health", "v1")
    os.makedirs(health_dir)
    with open(os.path.join(proto_dir, "grpc", "health", "v1", "health.proto")) as src, \
            open(os.path.join(health_dir, "health.proto"), "w") as dst:
        dst.write(src.read())
    args = ["protoc", "-I" + proto_dir, "-I" + os.path.join(out_dir, "_protos"), "--python_out=" + out_dir,
            "--grpc_python_out=" + out_dir, "vopt/v1/view_optimiser.proto", "vopt_health/v1/health.proto"]
    if os.path.isdir(include):
        args.insert(1, "-I" + include)
    if os.path.exists("/usr/include/google/protobuf/wrappers.proto"):
        args.insert(1, "-I/usr/include")
    if protoc.main(args) != 0:
        raise RuntimeError("grpc_tools.protoc failed")
    for d in ("vopt", "vopt/v1", "vopt_health", "vopt_health/v1"):
        open(os.path.join(out_dir, d, "__init__.py"), "a").close()
    sys.path.insert(0, out_dir)


def volume(n, shift=0.0):
    nx, ny, nz = n, n - 2, n + 2
    vals = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                x, y, z = (i - 0.5 * nx) / nx - shift, (j - 0.5 * ny) / ny, (k - 0.5 * nz) / nz
                vals.append(math.exp(-20 * (x * x + 2 * y * y + 0.5 * z * z)) + 0.1 * x)
    return (nx, ny, nz), struct.pack("<%df" % len(vals), *vals)


class Failure(Exception):
    pass


def wait_for_address(proc, port_file):
    """The address a starting server writes to its --port-file (up to 20 s)."""
    for _ in range(400):
        if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
            break
        if proc.poll() is not None:
            raise Failure("server exited during start-up")
        time.sleep(0.05)
    return open(port_file).read().strip()


def check(cond, what):
    if not cond:
        raise Failure(what)
    print("ok:", what)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--proto-dir", required=True)
    a = ap.parse_args()

    try:
        import grpc
        import grpc_tools  # noqa: F401
    except ImportError as e:
        print("SKIP: python3-grpcio / python3-grpc-tools not installed (%s)" % e)
        return 77  # ctest SKIP_RETURN_CODE
    tmp = tempfile.TemporaryDirectory()
    generate_stubs(a.proto_dir, tmp.name)
    from vopt.v1 import view_optimiser_pb2 as pb
    from vopt.v1 import view_optimiser_pb2_grpc as pbg
    from vopt_health.v1 import health_pb2, health_pb2_grpc
    from google.protobuf import wrappers_pb2 as wrappers

    token_file = os.path.join(tmp.name, "token")
    with open(token_file, "w") as f:
        f.write(TOKEN + "\n")
    port_file = os.path.join(tmp.name, "address")
    log = open(os.path.join(tmp.name, "server.log"), "w+")
    proc = subprocess.Popen([a.server, "--engine", "cpu", "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--auth-token-file", token_file, "--log-level", "info"],
                            stdout=log, stderr=subprocess.STDOUT)
    try:
        address = wait_for_address(proc, port_file)
        channel = grpc.insecure_channel(address)
        stub = pbg.ViewOptimiserStub(channel)
        health = health_pb2_grpc.HealthStub(channel)
        md = [("authorization", "Bearer " + TOKEN)]

        h = health.Check(health_pb2.HealthCheckRequest(service="vopt.v1.ViewOptimiser"), timeout=10)
        check(h.status == health_pb2.HealthCheckResponse.SERVING, "health SERVING without a token")

        # Server reflection, spoken with hand-encoded bytes (no reflection
        # package needed): ServerReflectionRequest{list_services: ""}.
        reflect = channel.stream_stream("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                        request_serializer=None, response_deserializer=None)
        try:
            list(reflect(iter([b"\x3a\x00"]), timeout=10))
            raise Failure("server reflection without a token answered")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.UNAUTHENTICATED, "server reflection without a token: UNAUTHENTICATED")
        replies = list(reflect(iter([b"\x3a\x00"]), metadata=md, timeout=10))
        check(replies and b"vopt.v1.ViewOptimiser" in replies[0], "server reflection lists vopt.v1.ViewOptimiser")

        try:
            stub.ListScenes(pb.ListScenesRequest(), timeout=10)
            raise Failure("ListScenes without a token succeeded")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.UNAUTHENTICATED, "no token: UNAUTHENTICATED")

        cfg = pb.SceneConfig(camera=pb.Camera(width=32, height=32),
                             metric=pb.MetricOptions(value_bins=64),
                             optimiser=pb.OptimiserOptions(max_evals=wrappers.Int32Value(value=12),
                                                           coarse_views=wrappers.Int32Value(value=8),
                                                           starts=wrappers.Int32Value(value=1),
                                                           # the plain search: none of issue 12's additions
                                                           plane_views=wrappers.Int32Value(value=0),
                                                           evals_per_start=wrappers.Int32Value(value=0),
                                                           prune_rounds=wrappers.Int32Value(value=0),
                                                           polish_evals=wrappers.Int32Value(value=0)))
        scene = stub.CreateScene(pb.CreateSceneRequest(name="py", config=cfg), metadata=md, timeout=10)
        check(scene.config.camera.width == 32 and scene.config.camera.distance == 4.0,
              "CreateScene returns the resolved config (docs/spec.md defaults filled in)")
        check(scene.config.metric.estimator == pb.ESTIMATOR_PLUGIN and scene.config.metric.binning == pb.BINNING_LINEAR
              and scene.config.metric.sample_offset == pb.SAMPLE_OFFSET_R2,
              "default estimator PLUGIN (AUTO under the default LINEAR binning, R2 offsets)")

        try:
            stub.CreateScene(pb.CreateSceneRequest(name="bad", config=pb.SceneConfig(camera=pb.Camera(width=-3))),
                             metadata=md, timeout=10)
            raise Failure("bad width accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.INVALID_ARGUMENT and "config.camera.width -3" in e.details(),
                  "INVALID_ARGUMENT names the field and value: " + e.details())

        try:
            stub.EvaluateView(pb.EvaluateViewRequest(scene="py", poses=[pb.Pose()]), metadata=md, timeout=10)
            raise Failure("query before a timestep succeeded")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.FAILED_PRECONDITION, "query before a timestep: FAILED_PRECONDITION")

        # A watcher, then a push in 1000-byte chunks.
        poses = []
        watch = stub.WatchBestView(pb.WatchBestViewRequest(scene="py"), metadata=md)

        def read_watch():
            try:
                for p in watch:
                    poses.append(p)
            except grpc.RpcError:
                pass

        t = threading.Thread(target=read_watch)
        t.start()
        time.sleep(0.2)

        dims, data = volume(14)

        def push_messages(step, data, crc):
            yield pb.PushTimestepRequest(header=pb.TimestepHeader(
                scene="py", step=step, nx=dims[0], ny=dims[1], nz=dims[2], dtype=pb.DATA_TYPE_F32,
                total_bytes=len(data), crc32c=crc))
            for off in range(0, len(data), 1000):
                yield pb.PushTimestepRequest(chunk=data[off:off + 1000])

        r = stub.PushTimestep(push_messages(5, data, crc32c(data)), metadata=md, timeout=30)
        check(r.timestep.step == 5 and r.timestep.bytes == len(data), "PushTimestep in %d chunks" % ((len(data) + 999) // 1000))

        try:
            stub.PushTimestep(push_messages(6, data, crc32c(data) ^ 1), metadata=md, timeout=30)
            raise Failure("bad checksum accepted")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.DATA_LOSS, "checksum mismatch: DATA_LOSS")

        ev = stub.EvaluateView(pb.EvaluateViewRequest(scene="py", poses=[pb.Pose(theta=0.3, phi=0.2)]),
                               metadata=md, timeout=30)
        check(len(ev.views) == 1 and ev.views[0].mi_bits > 0 and ev.step == 5, "EvaluateView on step 5")

        best = stub.BestView(pb.BestViewRequest(scene="py"), metadata=md, timeout=60)
        check(0 < best.evaluations <= 20 and len(best.views) == best.evaluations, "BestView")
        check(best.scan_evaluations == 8 and best.effective_options.max_evals.value == 12
              and best.effective_options.starts.value == 1, "BestView: scan_evaluations, effective_options")
        # One field set: it alone replaces the scene's (tol), the rest stay.
        one = stub.BestView(pb.BestViewRequest(scene="py", no_warm_start=True,
                                               optimiser=pb.OptimiserOptions(tol_deg=wrappers.DoubleValue(value=3.0))),
                            metadata=md, timeout=60)
        eff = one.effective_options
        check(eff.tol_deg.value == 3.0 and eff.max_evals.value == 12 and eff.coarse_views.value == 8
              and one.scan_evaluations == 8 and one.evaluations - one.scan_evaluations <= 12,
              "BestView: a query's one field overrides only that field")

        events = list(stub.BestViewStream(pb.BestViewRequest(scene="py", omit_views=True), metadata=md, timeout=60))
        check(events and events[-1].HasField("result") and any(e.HasField("progress") for e in events),
              "BestViewStream: progress then result")

        m = stub.MapViews(pb.MapViewsRequest(scene="py", grid=pb.Grid(n_theta=6, n_phi=3)), metadata=md, timeout=60)
        check(len(m.views) == 18 and m.label == "6x3", "MapViews grid 6x3")

        img = stub.RenderView(pb.RenderViewRequest(scene="py", pose=pb.Pose(theta=0.5), width=24, height=16),
                              metadata=md, timeout=30)
        check(img.png[:8] == b"\x89PNG\r\n\x1a\n" and img.width == 24 and img.height == 16, "RenderView PNG")

        for _ in range(200):
            if poses:
                break
            time.sleep(0.02)
        check(poses and poses[0].step == 5, "WatchBestView streamed the steering pose of step 5")

        st = stub.GetStats(pb.GetStatsRequest(), metadata=md, timeout=10)
        check(st.pushes == 1 and st.pushes_failed == 1 and st.evaluations > 0 and st.staging_bytes == 0, "GetStats")

        lst = stub.ListScenes(pb.ListScenesRequest(), metadata=md, timeout=10)
        check([s.name for s in lst.scenes] == ["py"] and lst.scenes[0].history, "ListScenes with history")

        stub.DeleteScene(pb.DeleteSceneRequest(name="py"), metadata=md, timeout=10)
        try:
            stub.GetScene(pb.GetSceneRequest(name="py"), metadata=md, timeout=10)
            raise Failure("deleted scene still there")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.NOT_FOUND, "DeleteScene, then NOT_FOUND")
        t.join(5)
        watch.cancel()
        channel.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = -1
    log.seek(0)
    text = log.read()
    check(rc == 0 and "event=stopped clean=true" in text, "SIGTERM: drained and exited 0")
    closed_health(a.server, tmp.name, token_file, health_pb2, health_pb2_grpc)
    return 0


def closed_health(server, tmp, token_file, health_pb2, health_pb2_grpc):
    """--no-open-health: health needs the token (the executable's flag)."""
    import grpc
    port_file = os.path.join(tmp, "closed-health-address")
    proc = subprocess.Popen([server, "--engine", "cpu", "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--auth-token-file", token_file, "--no-open-health"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        channel = grpc.insecure_channel(wait_for_address(proc, port_file))
        health = health_pb2_grpc.HealthStub(channel)
        try:
            health.Check(health_pb2.HealthCheckRequest(), timeout=10)
            raise Failure("--no-open-health: health without a token answered")
        except grpc.RpcError as e:
            check(e.code() == grpc.StatusCode.UNAUTHENTICATED, "--no-open-health: health without a token UNAUTHENTICATED")
        h = health.Check(health_pb2.HealthCheckRequest(), metadata=[("authorization", "Bearer " + TOKEN)], timeout=10)
        check(h.status == health_pb2.HealthCheckResponse.SERVING, "--no-open-health: health with the token SERVING")
        channel.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        check(proc.wait(30) == 0, "--no-open-health server: SIGTERM, exit 0")


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Failure as e:
        print("FAIL:", e, file=sys.stderr)
        sys.exit(1)
