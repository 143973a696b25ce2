#!/usr/bin/env python3
"""The house's function length (≤ 120 lines) in engine/, core/, server/ and
model/: a brace-matching scan of the C++ and CUDA sources.

A body starts at a '{' whose text since the last ';', '{' or '}' ends with
')' and optional qualifiers (const, override, noexcept, mutable, a trailing
return type) and is not an if/for/while/switch/catch: a function, method or
lambda. Comments and string literals are blanked first. A body counts from
its '{' line to its '}' line; lambdas are counted inside the function that
holds them. A crude scan, not a parser: a false report names the place.

    function_length_test.py REPO_ROOT [--limit N] [--report N] [DIR...]
"""
import argparse
import os
import re
import sys

HEAD = re.compile(r'\)\s*(?:const|override|noexcept|final|mutable|->\s*[\w:<>,\s*&]+|\s)*$')
CONTROL = re.compile(r'\b(?:if|for|while|switch|catch)\s*\(')


def blank(src):
    src = re.sub(r'/\*.*?\*/', lambda m: '\n' * m.group(0).count('\n'), src, flags=re.S)
    src = re.sub(r'//[^\n]*', '', src)
    src = re.sub(r'R"(\w*)\((?:.|\n)*?\)\1"', lambda m: '""' + '\n' * m.group(0).count('\n'), src)
    src = re.sub(r'"(?:\\.|[^"\\\n])*"', '""', src)
    return re.sub(r"'(?:\\.|[^'\\\n])+'", "''", src)


def bodies(path):
    """(lines, first line, head text) of every outermost function body."""
    src = blank(open(path, encoding="utf-8", errors="replace").read())
    stack, last, line = [], 0, 1
    for i, ch in enumerate(src):
        if ch == '\n':
            line += 1
        elif ch == '{':
            pre = src[last:i].rstrip()
            tail = pre.split('\n')[-1] if pre else ''
            is_fn = bool(HEAD.search(pre)) and not CONTROL.search(tail)
            stack.append((is_fn, line, tail.strip()[:80]))
            last = i + 1
        elif ch == '}':
            if stack:
                is_fn, first, head = stack.pop()
                if is_fn and not any(s[0] for s in stack):
                    yield line - first + 1, first, head
            last = i + 1
        elif ch == ';':
            last = i + 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("--limit", type=int, default=120)
    ap.add_argument("--report", type=int, default=0, help="also list bodies longer than this")
    ap.add_argument("dirs", nargs="*", default=["engine", "core", "server", "model"])
    a = ap.parse_args()
    found, longest = [], (0, "")
    for d in a.dirs:
        for dp, _, names in os.walk(os.path.join(a.root, d)):
            for name in sorted(names):
                if not name.endswith((".cc", ".cu", ".h", ".cuh")):
                    continue
                p = os.path.join(dp, name)
                for n, first, head in bodies(p):
                    where = "%s:%d %s" % (os.path.relpath(p, a.root), first, head)
                    longest = max(longest, (n, where))
                    if n > min(a.limit, a.report or a.limit):
                        found.append((n, where))
    for n, where in sorted(found, reverse=True):
        print("%4d lines  %s%s" % (n, where, "  (over the limit)" if n > a.limit else ""))
    print("longest: %d lines, %s" % longest)
    over = [f for f in found if f[0] > a.limit]
    if over:
        print("FAIL: %d function(s) over %d lines" % (len(over), a.limit))
        return 1
    print("ok: no function over %d lines in %s" % (a.limit, ", ".join(a.dirs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
