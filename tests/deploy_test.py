#!/usr/bin/env python3
"""Keeps the container's package lists in step with the developer's.

A grep-level check of three things:
  1. deploy/Dockerfile's build stage copies scripts/packages.txt and installs
     it (the list scripts/install_deps.sh installs too);
  2. scripts/install_deps.sh reads both scripts/packages.txt and
     scripts/packages-test.txt;
  3. every lib*-dev package of scripts/packages.txt whose library has a
     shared runtime has a runtime package in the Dockerfile's runtime stage
     (the container is Ubuntu, the lists Debian: runtime names are matched
     by pattern). A lib*-dev package this file does not know fails the test
     until it is classified below.

    deploy_test.py [REPO_ROOT]
"""
import os
import re
import sys

# lib*-dev (or other -dev) package -> patterns of which the runtime stage must
# install at least one match each (shared libraries the binaries load).
RUNTIME = {
    "libgrpc++-dev": [r"libgrpc\+\+\d[\w.]*", r"libgrpc\d+[\w.]*"],
    "libprotobuf-dev": [r"libprotobuf\d+[\w.]*"],
    "libspdlog-dev": [r"libspdlog\d[\w.]*", r"libfmt\d+[\w.]*"],
    "libpng-dev": [r"libpng16-16[\w.]*"],
    "zlib1g-dev": [r"zlib1g"],
    "libbz2-dev": [r"libbz2-1\.0"],
    "libcairo2-dev": [r"libcairo2"],
    # vopt-server's /metrics (libcivetweb comes in as their dependency).
    "prometheus-cpp-dev": [r"libprometheus-cpp-core[\w.]*", r"libprometheus-cpp-pull[\w.]*"],
}
# -dev packages with nothing to load at run time: header-only, or static and
# only linked into the tests (which the container does not build).
NO_RUNTIME = {
    "libglm-dev",        # header-only
    "libcli11-dev",      # header-only
    "nlohmann-json3-dev",  # header-only
    "libgtest-dev",      # static, tests only
    "libgmock-dev",      # static, tests only
}

failures = []


def fail(message):
    failures.append(message)
    print("FAIL: " + message)


def ok(message):
    print("ok: " + message)


def read(root, path):
    with open(os.path.join(root, path)) as f:
        return f.read()


def package_list(text):
    """One package a line; '#' starts a comment."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            out.append(line)
    return out


def dockerfile_stages(text):
    """[(from_line, [instructions])] with continuation lines joined and
    comments dropped."""
    logical, current = [], ""
    for line in text.splitlines():
        if line.lstrip().startswith("#") and not current:
            continue
        if line.rstrip().endswith("\\"):
            current += line.rstrip()[:-1] + " "
            continue
        current += line
        if current.strip():
            logical.append(current.strip())
        current = ""
    stages = []
    for ins in logical:
        if ins.upper().startswith("FROM "):
            stages.append((ins, []))
        elif stages:
            stages[-1][1].append(ins)
    return stages


def apt_installed(instructions):
    """Package names given to `apt-get install` in RUN instructions."""
    names = []
    for ins in instructions:
        if not ins.upper().startswith("RUN "):
            continue
        for part in re.split(r"&&|;|\|", ins):
            words = part.split()
            if "apt-get" in words and "install" in words:
                after = words[words.index("install") + 1:]
                names += [w for w in after if not w.startswith("-") and "=" not in w]
    return names


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    dockerfile = read(root, "deploy/Dockerfile")
    install_deps = read(root, "scripts/install_deps.sh")
    packages = package_list(read(root, "scripts/packages.txt"))
    test_packages = package_list(read(root, "scripts/packages-test.txt"))
    if not packages or not test_packages:
        fail("scripts/packages.txt and scripts/packages-test.txt must each list packages")

    stages = dockerfile_stages(dockerfile)
    build = [s for s in stages if re.search(r"\bAS\s+build\b", s[0], re.I)]
    if len(stages) < 2 or not build:
        fail("deploy/Dockerfile needs a build stage (FROM ... AS build) and a runtime stage after it")
        return
    build_ins = build[0][1]
    runtime_from, runtime_ins = stages[-1]
    if stages[-1] is build[0]:
        fail("deploy/Dockerfile's last stage is the build stage: no runtime stage")
        return

    # 1. The build stage installs scripts/packages.txt itself.
    copy = [i for i in build_ins if re.match(r"COPY\s", i, re.I) and "scripts/packages.txt" in i]
    if not copy:
        fail("deploy/Dockerfile's build stage does not COPY scripts/packages.txt")
    else:
        dest = copy[0].split()[-1]
        runs = [i for i in build_ins if i.upper().startswith("RUN ") and "apt-get" in i and
                "install" in i and (dest in i or os.path.basename(dest) in i)]
        if runs:
            ok("build stage installs scripts/packages.txt (as %s)" % dest)
        else:
            fail("deploy/Dockerfile's build stage copies scripts/packages.txt to %s but no "
                 "RUN apt-get install reads it" % dest)
    stray = [p for p in apt_installed(build_ins) if p in packages]
    if stray:
        fail("build stage names packages of scripts/packages.txt by hand (%s): install the list"
             % ", ".join(stray))

    # 2. install_deps.sh reads both lists (in its code, not a comment).
    code = "\n".join(l for l in install_deps.splitlines() if not l.lstrip().startswith("#"))
    for lst in ("packages.txt", "packages-test.txt"):
        if re.search(r"(?<![\w-])%s\b" % re.escape(lst), code):
            ok("scripts/install_deps.sh reads %s" % lst)
        else:
            fail("scripts/install_deps.sh does not read scripts/%s" % lst)

    # 3. Runtime packages for the libraries the binaries load.
    runtime = apt_installed(runtime_ins)
    if not runtime:
        fail("deploy/Dockerfile's runtime stage (%s) installs no packages" % runtime_from)
    for p in packages:
        if not p.endswith("-dev"):
            continue
        if p in NO_RUNTIME:
            continue
        if p not in RUNTIME:
            fail("%s (scripts/packages.txt) is not classified in tests/deploy_test.py: add its "
                 "runtime package pattern to RUNTIME, or to NO_RUNTIME if nothing is loaded at "
                 "run time" % p)
            continue
        for pattern in RUNTIME[p]:
            hits = [r for r in runtime if re.fullmatch(pattern, r)]
            if hits:
                ok("%s: runtime stage installs %s" % (p, hits[0]))
            else:
                fail("%s (scripts/packages.txt) has no runtime package matching %s in "
                     "deploy/Dockerfile's runtime stage" % (p, pattern))

    for p in sorted(set(RUNTIME) | NO_RUNTIME):
        if p not in packages:
            print("note: %s is classified here but no longer in scripts/packages.txt" % p)


if __name__ == "__main__":
    main()
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("package lists in step")
