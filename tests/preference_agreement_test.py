#!/usr/bin/env python3
"""preference/agreement.py on made-up kits: a ranking in a metric's own
order agrees with it fully (100 %, tau 1, its top-1), the reverse order
not at all, ties count half, a minimised metric's order is lowest first,
and bad rankings are refused naming the file, line and what was wrong."""
import os
import subprocess
import sys
import tempfile

SCRIPT = os.path.join(sys.argv[1], "preference", "agreement.py")
KEY = """volume,folder,view,source,theta,phi,data_colour_mi:max,vmi:min
"v1",v1,A,x,0,0,0.9,0.5
"v1",v1,B,x,0,0,0.5,0.1
"v1",v1,C,x,0,0,0.1,0.9
"""


def run(tmp, rankings):
    key = os.path.join(tmp, "key.csv")
    open(key, "w").write(KEY)
    paths = []
    for i, text in enumerate(rankings):
        p = os.path.join(tmp, f"r{i}.csv")
        open(p, "w").write(text)
        paths.append(p)
    return subprocess.run([sys.executable, SCRIPT, key, *paths], capture_output=True, text=True)


def row(out, metric):
    for line in out.splitlines():
        if line.startswith(f"| {metric}:"):
            return [c.strip() for c in line.strip("|").split("|")]
    raise AssertionError(f"no row for {metric} in {out}")


def check(cond, what):
    if not cond:
        raise SystemExit("FAIL: " + what)


with tempfile.TemporaryDirectory() as tmp:
    # The MI's order A > B > C; vmi (minimised) prefers B > A > C.
    r = run(tmp, ["folder,view,rank\nv1,A,1\nv1,B,2\nv1,C,3\n"])
    check(r.returncode == 0, r.stderr)
    mi, vmi = row(r.stdout, "data_colour_mi"), row(r.stdout, "vmi")
    check(mi[1:4] == ["100.0 %", "1.00", "1/1"], f"mi in its own order: {mi}")
    check(vmi[1:4] == ["66.7 %", "0.33", "0/1"], f"vmi: pairs AB disagree, AC and BC agree: {vmi}")
    r = run(tmp, ["folder,view,rank\nv1,A,3\nv1,B,2\nv1,C,1\n"])
    check(row(r.stdout, "data_colour_mi")[1:4] == ["0.0 %", "-1.00", "0/1"], r.stdout)
    # A tie (A and B both 1) counts half; two people average.
    r = run(tmp, ["folder,view,rank\nv1,A,1\nv1,B,1\nv1,C,3\n", "folder,view,rank\nv1,a,1\nv1,b,2\nv1,c,3\n"])
    check(row(r.stdout, "data_colour_mi")[1] == f"{100 * (2.5 / 3 + 1) / 2:.1f} %", r.stdout)
    check(row(r.stdout, "data_colour_mi")[4] == "2", r.stdout)
    for bad, says in [("folder,view\nv1,A\n", "header must name folder, view, rank"),
                      ("folder,view,rank\nv1,Q,1\n", "r0.csv:2: no picture v1/view_Q.png"),
                      ("folder,view,rank\nv1,A,one\n", "r0.csv:2: rank 'one' is not a number"),
                      ("folder,view,rank\nv1,A,1\nv1,A,2\n", "r0.csv:3: v1/A ranked twice")]:
        r = run(tmp, [bad])
        check(r.returncode != 0 and says in r.stderr, f"{bad!r}: {r.stderr}")
print("preference agreement: ok")
