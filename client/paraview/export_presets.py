"""Writes ParaView's colour-map presets as a ColorMaps.json file, the form
`vopt --tf FILE [--tf-name NAME]` reads. Debian's ParaView compiles its
presets in and ships no ColorMaps.json; this exports them (no display
needed):

    pvpython client/paraview/export_presets.py ColorMaps.json              # every preset
    pvpython client/paraview/export_presets.py cool.json "Cool to Warm"    # the ones named

The file is a JSON list of preset objects (Name, ColorSpace, RGBPoints,
...), as ParaView's own Remoting/Views/ColorMaps.json. Categorical presets
(IndexedColors), which vopt refuses, are left out unless named.
"""
import argparse
import json
import os
import sys


def presets():
    """{name: preset dict} of every preset this ParaView knows."""
    from paraview import servermanager as sm
    p = sm.vtkSMTransferFunctionPresets.GetInstance() if hasattr(sm.vtkSMTransferFunctionPresets, "GetInstance") \
        else sm.vtkSMTransferFunctionPresets()
    out = {}
    for i in range(p.GetNumberOfPresets()):
        out.setdefault(p.GetPresetName(i), json.loads(p.GetPresetAsString(i)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="export_presets.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="the JSON file to write ('-': stdout)")
    ap.add_argument("names", nargs="*", help="the presets to write (default: every one but categorical ones)")
    a = ap.parse_args(argv)
    known = presets()
    if a.names:
        missing = [n for n in a.names if n not in known]
        if missing:
            lower = {k.lower(): k for k in known}
            hints = ["%r (did you mean %r?)" % (n, lower[n.lower()]) if n.lower() in lower else repr(n)
                     for n in missing]
            print("export_presets: no preset named %s; this ParaView has %d, e.g. %s" %
                  (", ".join(hints), len(known), ", ".join(sorted(known)[:8])), file=sys.stderr)
            return 1
        chosen = [known[n] for n in a.names]
    else:
        chosen = [v for v in known.values() if "IndexedColors" not in v]
    text = json.dumps(chosen, indent=1) + "\n"
    if a.out == "-":
        sys.stdout.write(text)
    else:
        with open(a.out, "w") as f:
            f.write(text)
        print("export_presets: %d presets written to %s" % (len(chosen), a.out))
    return 0


if __name__ == "__main__":
    rc = main()
    sys.stdout.flush()
    sys.stderr.flush()
    if rc:
        os._exit(rc)  # not sys.exit: SystemExit under pvpython can crash it on the way out
