#!/usr/bin/env python3
"""Runs a command against a vopt-server started for it.

    run_with_server.py VOPT_SERVER [SERVER_ARGS...] -- COMMAND [ARGS...]

The server listens on a free loopback port with the CPU engine; "{address}"
in the command's arguments is replaced by its address. After the command the
server gets SIGTERM and must exit 0. Exit status: the command's, or 1.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time


def start_server(binary, extra, workdir):
    port_file = os.path.join(workdir, "address")
    log = open(os.path.join(workdir, "server.log"), "w")
    proc = subprocess.Popen([binary, "--engine", "cpu", "--listen", "127.0.0.1:0",
                             "--port-file", port_file, "--log-level", "warn"] + extra,
                            stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 20
    while time.time() < deadline:
        if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
            with open(port_file) as f:
                return proc, f.read().strip()
        if proc.poll() is not None:
            raise RuntimeError("vopt-server exited during start-up: see " + log.name)
        time.sleep(0.05)
    proc.kill()
    raise RuntimeError("vopt-server did not start within 20 s")


def stop_server(proc, timeout=30):
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -1


def main(argv):
    if "--" not in argv or len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    sep = argv.index("--")
    binary, extra, command = argv[1], argv[2:sep], argv[sep + 1:]
    with tempfile.TemporaryDirectory() as tmp:
        proc, address = start_server(binary, extra, tmp)
        try:
            rc = subprocess.call([a.replace("{address}", address) for a in command])
        finally:
            src = stop_server(proc)
        if src != 0:
            print("run_with_server.py: vopt-server exited with %d" % src, file=sys.stderr)
            with open(os.path.join(tmp, "server.log")) as f:
                sys.stderr.write(f.read()[-4000:])
            return 1
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv))
