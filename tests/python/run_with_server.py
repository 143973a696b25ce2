#!/usr/bin/env python3
"""Runs a command against a vopt-server started for it.

    run_with_server.py [--mpi MPIEXEC N] VOPT_SERVER [SERVER_ARGS...] -- COMMAND [ARGS...]

The server listens on a free loopback port with the CPU engine; "{address}"
in the command's arguments is replaced by its address. With --mpi it is
`MPIEXEC -n N --oversubscribe VOPT_SERVER --mpi` (docs/service.md "MPI
service"), "{address}" is rank 0's and "{servers}" the file listing every
rank's. After the command the server gets SIGTERM and must exit 0. Exit
status: the command's, or 1.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time


def start_server(binary, extra, workdir, launcher=()):
    port_file = os.path.join(workdir, "address")
    log = open(os.path.join(workdir, "server.log"), "w")
    proc = subprocess.Popen(list(launcher) + [binary, "--engine", "cpu", "--listen", "127.0.0.1:0",
                                              "--port-file", port_file, "--log-level", "warn"] + extra,
                            stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + (60 if launcher else 20)
    while time.time() < deadline:
        if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
            with open(port_file) as f:
                return proc, f.readline().strip(), port_file
        if proc.poll() is not None:
            raise RuntimeError("vopt-server exited during start-up: see " + log.name)
        time.sleep(0.05)
    proc.kill()
    raise RuntimeError("vopt-server did not start within %d s" % (60 if launcher else 20))


def rank_zero(proc):
    """The pid of rank 0 under an mpirun (Linux /proc; OpenMPI sets
    OMPI_COMM_WORLD_RANK), or None."""
    pending, seen = [proc.pid], set()
    while pending:
        pid = pending.pop()
        if pid in seen:
            continue
        seen.add(pid)
        try:
            with open("/proc/%d/task/%d/children" % (pid, pid)) as f:
                pending.extend(int(c) for c in f.read().split())
            with open("/proc/%d/environ" % pid, "rb") as f:
                if pid != proc.pid and b"OMPI_COMM_WORLD_RANK=0\0" in f.read() + b"\0":
                    return pid
        except OSError:
            continue
    return None


def stop_server(proc, timeout=30, mpi=False):
    # Under mpirun: SIGTERM to rank 0, which drains and stops the other
    # ranks, so mpirun exits 0 (a signal to mpirun itself makes it exit 1).
    target = rank_zero(proc) if mpi else None
    if target is not None:
        os.kill(target, signal.SIGTERM)
    else:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -1


def main(argv):
    launcher = ()
    if len(argv) > 3 and argv[1] == "--mpi":
        launcher = (argv[2], "-n", argv[3], "--oversubscribe")
        argv = argv[:1] + argv[4:]
    if "--" not in argv or len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    sep = argv.index("--")
    binary, extra, command = argv[1], argv[2:sep], argv[sep + 1:]
    if launcher:
        extra = ["--mpi"] + extra
    with tempfile.TemporaryDirectory() as tmp:
        proc, address, servers = start_server(binary, extra, tmp, launcher)
        try:
            rc = subprocess.call([a.replace("{address}", address).replace("{servers}", servers) for a in command])
        finally:
            src = stop_server(proc, mpi=bool(launcher))
        if src != 0:
            print("run_with_server.py: vopt-server exited with %d" % src, file=sys.stderr)
            with open(os.path.join(tmp, "server.log")) as f:
                sys.stderr.write(f.read()[-4000:])
            return 1
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv))
