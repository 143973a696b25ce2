"""Certificates for mutual-TLS tests, made at run time with the openssl CLI
(no Python dependencies: the CLI's remote test imports it too)."""
import os
import subprocess


def make_certs(d):
    """ca, server (for localhost and 127.0.0.1, signed by ca), client (signed
    by ca), other-ca and other-client (signed by other-ca), as NAME.pem and
    NAME.key in d. False when openssl is missing or fails."""
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    ext = os.path.join(d, "server.ext")
    with open(ext, "w") as f:
        f.write("subjectAltName=DNS:localhost,IP:127.0.0.1\n")

    def path(n, e):
        return os.path.join(d, n + "." + e)

    def sh(*args):
        return subprocess.run(["openssl"] + list(args), capture_output=True).returncode == 0

    def leaf(n, by, serial, extra=()):
        return (sh("req", *ec, "-subj", "/CN=" + n, "-keyout", path(n, "key"), "-out", path(n, "csr")) and
                sh("x509", "-req", "-days", "1", "-in", path(n, "csr"), "-CA", path(by, "pem"), "-CAkey",
                   path(by, "key"), "-set_serial", str(serial), *extra, "-out", path(n, "pem")))
    try:
        return (all(sh("req", "-x509", *ec, "-days", "1", "-subj", "/CN=" + n, "-keyout", path(n, "key"),
                       "-out", path(n, "pem")) for n in ("ca", "other-ca")) and
                leaf("server", "ca", 2, ("-extfile", ext)) and leaf("client", "ca", 3) and
                leaf("other-client", "other-ca", 4))
    except FileNotFoundError:
        return False
