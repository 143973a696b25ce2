#!/usr/bin/env python3
"""The CLI's remote mode against a vopt-server started for the test:
push (creating the scene from command-line options), scenes, eval, best,
map, render, watch, each with --json (one JSON object on stdout), and the
one-line error on stderr with a non-zero exit.

    cli_remote_test.py --server PATH/vopt-server --vopt PATH/vopt --volume FILE.nrrd
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "client", "python", "tests"))
from tls_certs import make_certs  # noqa: E402


def wait_for_address(port_file):
    """The address a starting server writes to its --port-file (up to 20 s)."""
    for _ in range(400):
        if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
            break
        time.sleep(0.05)
    return open(port_file).read().strip()


def mutual_tls(a, tmp, token_file, run, check):
    """--tls-client-ca: the CLI with --tls-cert/--tls-key signed by the CA is
    served; without a certificate, or with another CA's, one-line refusal;
    --tls-client-ca without TLS stops the server naming the flag."""
    d = os.path.join(tmp, "certs")
    os.makedirs(d)
    if not make_certs(d):
        print("skip: openssl not available, mutual TLS not tested")
        return
    pem = lambda n: os.path.join(d, n + ".pem")
    key = lambda n: os.path.join(d, n + ".key")
    p = subprocess.run([a.server, "--engine", "cpu", "--listen", "127.0.0.1:0", "--tls-client-ca", pem("ca")],
                       capture_output=True, text=True, timeout=30)
    check(p.returncode == 2 and "--tls-client-ca" in p.stderr and len(p.stderr.strip().splitlines()) == 1,
          "--tls-client-ca without TLS: exit 2, one line naming it (%s)" % p.stderr.strip())
    port_file = os.path.join(tmp, "mtls-address")
    log = open(os.path.join(tmp, "mtls-server.log"), "w+")
    proc = subprocess.Popen([a.server, "--engine", "cpu", "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--auth-token-file", token_file, "--tls-cert", pem("server"), "--tls-key",
                             key("server"), "--tls-client-ca", pem("ca")], stdout=log, stderr=subprocess.STDOUT)
    try:
        address = wait_for_address(port_file)
        base = ["scenes", "--server", address, "--token-file", token_file, "--tls-ca", pem("ca"), "--timeout", "5"]
        out = run(*base, "--tls-cert", pem("client"), "--tls-key", key("client"), "--json")
        check(out is not None and "scenes" in json.loads(out or "{}"), "mutual TLS: a client certificate the CA signed is served")
        err = run(*base, ok=False)
        check(err is not None and address in err, "mutual TLS: no client certificate, one-line refusal (%s)" % (err or "").strip())
        err = run(*base, "--tls-cert", pem("other-client"), "--tls-key", key("other-client"), ok=False)
        check(err is not None and address in err, "mutual TLS: another CA's certificate, one-line refusal (%s)" % (err or "").strip())
        err = run("scenes", "--server", address, "--tls-cert", pem("client"), "--tls-key", key("client"), ok=False)
        check(err is not None and "--tls-ca" in err, "--tls-cert without --tls-ca: one line naming --tls-ca (%s)" % (err or "").strip())
    finally:
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(30)
    check(rc == 0, "mutual TLS server drained and exited 0")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--vopt", required=True)
    ap.add_argument("--volume", required=True)
    a = ap.parse_args()
    tmp = tempfile.TemporaryDirectory()
    port_file = os.path.join(tmp.name, "address")
    token_file = os.path.join(tmp.name, "token")
    with open(token_file, "w") as f:
        f.write("cli-token\n")
    log = open(os.path.join(tmp.name, "server.log"), "w+")
    proc = subprocess.Popen([a.server, "--engine", "cpu", "--listen", "127.0.0.1:0", "--port-file", port_file,
                             "--auth-token-file", token_file], stdout=log, stderr=subprocess.STDOUT)
    failures = []

    def run(*args, ok=True, env_extra=None):
        env = dict(os.environ)
        env.pop("VOPT_TOKEN", None)
        env["VOPT_SERVER"] = address
        env.update(env_extra or {})
        p = subprocess.run([a.vopt] + list(args), capture_output=True, text=True, env=env, timeout=120)
        if ok and p.returncode != 0:
            failures.append("%s: exit %d: %s" % (" ".join(args), p.returncode, p.stderr.strip()))
            return None
        if not ok:
            one_line = p.returncode != 0 and len(p.stderr.strip().splitlines()) == 1
            if "--json" in args:  # the same message as one error object on stdout
                try:
                    e = json.loads(p.stdout)["error"]
                    one_line = one_line and "vopt: " + e["message"] == p.stderr.strip() and e["code"].isupper()
                except (ValueError, KeyError, TypeError):
                    one_line = False
            elif p.stdout.strip():
                one_line = False
            if not one_line:
                failures.append("%s: expected one-line failure, got exit %d stdout %r stderr %r" %
                                (" ".join(args), p.returncode, p.stdout, p.stderr))
            return p.stderr
        return p.stdout

    def check(cond, what):
        print(("ok: " if cond else "FAIL: ") + what)
        if not cond:
            failures.append(what)

    try:
        address = wait_for_address(port_file)
        tok = ["--token-file", token_file]

        err = run("scenes", "--json", ok=False)
        check(err is not None and "token" in err and address in err, "no token: one-line error naming the server and the token (%s)" % (err or "").strip())
        err = run("scenes", "--server", "127.0.0.1:1", "--timeout", "5", ok=False)
        check(err is not None and "127.0.0.1:1" in err and "running" in err and "failed to connect" not in err,
              "unreachable server: the address and what to check, not gRPC's words (%s)" % (err or "").strip())

        out = run("push", a.volume, "--scene", "cli", "--width", "40", "--height", "40", "--max-evals", "16",
                  "--coarse", "6", "--starts", "1", "--json", *tok)
        j = json.loads(out) if out else {}
        check(j.get("created") is True and j.get("step") == 0 and j.get("bytes", 0) > 0, "push creates the scene")
        out = run("push", a.volume, "--scene", "cli", "--json", *tok)
        j = json.loads(out) if out else {}
        check(j.get("created") is False and j.get("step") == 1, "second push: step current + 1")

        out = run("scenes", "--json", *tok)
        j = json.loads(out) if out else {}
        check([s["name"] for s in j.get("scenes", [])] == ["cli"] and j["scenes"][0]["width"] == 40,
              "scenes lists the scene with its options")

        out = run("eval", "--scene", "cli", "--theta", "0.3", "--phi", "0.1", "--json", *tok)
        j = json.loads(out) if out else {}
        need = ["theta", "phi", "mi_bits", "mi_plugin_bits", "h_x_bits", "h_y_bits", "h_xy_bits", "samples",
                "occupied_cells", "samples_marched", "samples_skipped", "empty", "engine", "elapsed_ms"]
        check(all(k in j for k in need) and j.get("step") == 1, "eval --json has docs/interface.md's fields")
        m = j.get("metric", {})
        check(m.get("binning") in ("nearest", "linear") and m.get("sample_offset") in ("centre", "r2")
              and m.get("estimator") in ("miller-madow", "plugin"), "eval --json names the scene's metric (%s)" % m)

        out = run("best", "--scene", "cli", "--json", *tok)
        j = json.loads(out) if out else {}
        need = ["theta", "phi", "mi_bits", "evaluations", "starts", "converged", "engine", "elapsed_ms", "views"]
        check(all(k in j for k in need) and len(j["views"]) == j["evaluations"], "best --json has docs/interface.md's fields")
        check(isinstance(j.get("noise_bits"), float) and j["noise_bits"] >= 0 and "margin_bits" in j
              and (j["margin_bits"] is None or isinstance(j["margin_bits"], float)) and "metric" in j,
              "remote best --json says how sure the answer is (noise_bits, margin_bits) and names the metric")

        png = os.path.join(tmp.name, "map.png")
        out = run("map", "--scene", "cli", "--grid", "6x3", "--png", png, "--json", *tok)
        j = json.loads(out) if out else {}
        check(j.get("grid") == "6x3" and len(j.get("views", [])) == 18 and "best" in j and "worst" in j
              and os.path.getsize(png) > 100, "map --grid 6x3 --png")
        check(j.get("metric", {}).get("estimator") in ("miller-madow", "plugin"), "map --json names the metric")

        png = os.path.join(tmp.name, "view.png")
        out = run("render", "--scene", "cli", "--best", "--png", png, "--json", *tok)
        check(out is not None and open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", "render --best --png")

        # watch: a pose arrives once a timestep lands.
        env = dict(os.environ, VOPT_SERVER=address)
        w = subprocess.Popen([a.vopt, "watch", "--scene", "cli", "--count", "1", "--json", *tok],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(0.5)
        run("push", a.volume, "--scene", "cli", "--timestep", "9", "--quiet", *tok)
        try:
            wout, werr = w.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            w.kill()
            wout, werr = w.communicate()
        lines = [l for l in wout.splitlines() if l.strip()]
        check(w.returncode == 0 and len(lines) == 1 and json.loads(lines[0])["step"] == 9,
              "watch --count 1 prints the steering pose of step 9")
        wj = json.loads(lines[0]) if len(lines) == 1 else {}
        check(isinstance(wj.get("noise_bits"), float) and "margin_bits" in wj,
              "watch lines carry noise_bits and margin_bits")

        # --timestep numbers the step and leaves the ray step alone: the scene
        # still marches at the default step, as local eval does.
        remote = json.loads(run("eval", "--scene", "cli", "--theta", "0.3", "--phi", "0.1", "--json", *tok) or "{}")
        local = json.loads(run("eval", a.volume, "--width", "40", "--height", "40", "--theta", "0.3", "--phi", "0.1",
                               "--engine", "cpu", "--json") or "{}")
        check(remote.get("step") == 9 and remote.get("samples") == local.get("samples")
              and remote.get("mi_bits") == local.get("mi_bits"),
              "push --timestep 9: step 9, same samples and MI as local eval at the default ray step")
        p = subprocess.run([a.vopt, "push", a.volume, "--scene", "cli", "--step", "3", "--timestep", "10",
                            *tok], capture_output=True, text=True, env=dict(os.environ, VOPT_SERVER=address))
        check(p.returncode == 0 and "warning" in p.stderr and "--step" in p.stderr,
              "push to an existing scene with a scene option: pushed, with a warning that it does not apply")
        # The step after INT64_MAX: refused with a message, not a signed overflow.
        last = 9223372036854775807
        out = run("push", a.volume, "--scene", "cli", "--timestep", str(last), "--json", *tok)
        j = json.loads(out) if out else {}
        check(j.get("step") == last, "push --timestep INT64_MAX")
        err = run("push", a.volume, "--scene", "cli", *tok, ok=False)
        check(err is not None and "last timestep number %d" % last in err and "--timestep" in err,
              "push after INT64_MAX without --timestep: one-line error asking for --timestep (%s)" % (err or "").strip())
        err = run("eval", a.volume, "--scene", "cli", "--theta", "0", "--phi", "0", *tok, ok=False)
        check(err is not None and "not both" in err, "a FILE and --scene: one-line error")
        err = run("eval", "--scene", "nope", "--theta", "0", "--phi", "0", "--json", *tok, ok=False)
        check(err is not None and "not found" in err, "unknown scene under --json: error object and one line")
        err = run("eval", "--scene", "nope", "--theta", "0", "--phi", "0", *tok, ok=False)
        check(err is not None and "not found" in err, "unknown scene: one-line error")
        err = run("eval", "--scene", "cli", "--theta", "0", "--phi", "0", "--bins", "3", *tok, ok=False)
        check(err is not None and "--bins" in err, "scene option on eval: one-line error naming it")
    finally:
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(30)
    check(rc == 0, "server drained and exited 0")
    mutual_tls(a, tmp.name, token_file, run, check)
    if failures:
        print("\n".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
