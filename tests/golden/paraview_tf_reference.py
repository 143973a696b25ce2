#!/usr/bin/env python3
"""Reference colours for tests/tf_io_test.cc, computed independently of the
C++ from the formulas of ParaView's colour interpolation:

  * vtkColorTransferFunction::GetTable: the colour at x is the first node's
    at or below the first node, the last node's beyond the last, else it is
    interpolated in the ColorSpace over the segment (x_{k-1}, x_k] holding x,
    with s = (x - x_{k-1}) / (x_k - x_{k-1}) (midpoint 0.5, sharpness 0).
  * HSV: vtkMath::RGBToHSV / HSVToRGB; with HSVWrap the hue goes the short
    way round. ParaView applies a preset with HSVWrap = 0 unless it says so
    (vtkSMTransferFunctionProxy::ApplyPreset).
  * Lab: vtkMath::RGBToLab / LabToRGB (sRGB gamma, D65 white 0.9505, 1, 1.089,
    the 0.008856 / 7.787 toe; XYZ -> RGB divides by the largest channel when
    it exceeds 1 and clips negatives).
  * Diverging: Moreland, "Diverging Color Maps for Scientific Visualization"
    (2009), as vtkColorTransferFunctionInterpolateDiverging: Msh, a white
    midpoint (M = max(M1, M2, 88)) between distinct saturated ends, and the
    hue spin for an unsaturated end.

Positions are the table's x_m = m / (T - 1), T = 256, for the presets as the
test writes them (x already in [0, 1]).

  paraview_tf_reference.py            prints the C++ block
  paraview_tf_reference.py --check F  exits 1 unless F holds that block
"""
import math
import sys

T = 256
POSITIONS = [0, 1, 31, 64, 100, 127, 128, 129, 160, 191, 230, 254, 255]

COOL_TO_WARM = [0, 0.23137254902, 0.298039215686, 0.752941176471,
                0.5, 0.865, 0.865, 0.865,
                1, 0.705882352941, 0.0156862745098, 0.149019607843]
BLUE_TO_RED_RAINBOW = [0, 0, 0, 1, 1, 1, 0, 0]
# A Lab preset with a repeated x (a step at 0.5), the ends of ParaView's
# "Cool to Warm (Extended)".
LAB_STEP = [0, 0, 0, 0.34902,
            0.5, 0.988235, 0.960784, 0.901961,
            0.5, 0.941176, 0.984314, 0.988235,
            1, 0.34902, 0.070588, 0.211765]
# Two saturated ends of distinct hue: the diverging white midpoint.
DIVERGING_SATURATED = [0, 0.8, 0.1, 0.1, 1, 0.1, 0.2, 0.8]


# ------------------------------------------------------------------- HSV --
def rgb_to_hsv(r, g, b):
    cmax = max(r, g, b)
    cmin = min(r, g, b)
    v = cmax
    s = (cmax - cmin) / cmax if cmax > 0 else 0.0
    if s <= 0:
        return 0.0, s, v
    d = cmax - cmin
    if r == cmax:
        h = (g - b) / d / 6.0
    elif g == cmax:
        h = 1.0 / 3.0 + (b - r) / d / 6.0
    else:
        h = 2.0 / 3.0 + (r - g) / d / 6.0
    if h < 0:
        h += 1.0
    return h, s, v


def hsv_to_rgb(h, s, v):
    # The hue wheel in sixths: red 0, yellow 1/6, green 1/3, cyan 1/2,
    # blue 2/3, magenta 5/6.
    if 1 / 6 < h <= 1 / 3:
        r, g, b = (1 / 3 - h) * 6, 1.0, 0.0
    elif 1 / 3 < h <= 0.5:
        r, g, b = 0.0, 1.0, (h - 1 / 3) * 6
    elif 0.5 < h <= 2 / 3:
        r, g, b = 0.0, (2 / 3 - h) * 6, 1.0
    elif 2 / 3 < h <= 5 / 6:
        r, g, b = (h - 2 / 3) * 6, 0.0, 1.0
    elif 5 / 6 < h <= 1.0:
        r, g, b = 1.0, 0.0, (1.0 - h) * 6
    else:
        r, g, b = 1.0, h * 6, 0.0
    return tuple((s * c + 1 - s) * v for c in (r, g, b))


# ------------------------------------------------------------------- Lab --
WHITE = (0.9505, 1.0, 1.089)


def rgb_to_lab(rgb):
    lin = [math.pow((c + 0.055) / 1.055, 2.4) if c > 0.04045 else c / 12.92 for c in rgb]
    m = [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]
    xyz = [sum(m[i][j] * lin[j] for j in range(3)) for i in range(3)]
    f = [math.pow(t, 1 / 3) if t > 0.008856 else 7.787 * t + 16 / 116
         for t in (xyz[i] / WHITE[i] for i in range(3))]
    return (116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2]))


def lab_to_rgb(lab):
    fy = (lab[0] + 16) / 116
    f = (lab[1] / 500 + fy, fy, fy - lab[2] / 200)
    xyz = [WHITE[i] * (f[i] ** 3 if f[i] ** 3 > 0.008856 else (f[i] - 16 / 116) / 7.787)
           for i in range(3)]
    m = [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]]
    lin = [sum(m[i][j] * xyz[j] for j in range(3)) for i in range(3)]
    rgb = [1.055 * math.pow(c, 1 / 2.4) - 0.055 if c > 0.0031308 else 12.92 * c for c in lin]
    top = max(rgb)
    if top > 1:
        rgb = [c / top for c in rgb]
    return tuple(max(c, 0.0) for c in rgb)


# ------------------------------------------------------------- Diverging --
def lab_to_msh(lab):
    m = math.sqrt(sum(c * c for c in lab))
    s = math.acos(lab[0] / m) if m > 0.001 else 0.0
    h = math.atan2(lab[2], lab[1]) if s > 0.001 else 0.0
    return [m, s, h]


def msh_to_lab(msh):
    m, s, h = msh
    return (m * math.cos(s), m * math.sin(s) * math.cos(h), m * math.sin(s) * math.sin(h))


def signed_angle_diff(a1, a2):
    # a1 - a2 brought into [-pi, pi]
    d = math.fmod(a1 - a2, 2 * math.pi)
    if d > math.pi:
        d = 2 * math.pi - d  # (as vtk does: the magnitude, kept positive)
    elif d < -math.pi:
        d += 2 * math.pi
    return d


def adjust_hue(msh, unsat_m):
    m, s, h = msh
    if m >= unsat_m - 0.1:
        return h
    spin = s * math.sqrt(unsat_m ** 2 - m ** 2) / (m * math.sin(s))
    return h + spin if h > -0.3 * math.pi else h - spin


def diverging(s, rgb1, rgb2):
    msh1 = lab_to_msh(rgb_to_lab(rgb1))
    msh2 = lab_to_msh(rgb_to_lab(rgb2))
    if msh1[1] > 0.05 and msh2[1] > 0.05 and \
            abs(signed_angle_diff(msh1[2], msh2[2])) > 0.33 * math.pi:
        mid = max(msh1[0], msh2[0], 88.0)
        if s < 0.5:
            msh2 = [mid, 0.0, 0.0]
            s = 2 * s
        else:
            msh1 = [mid, 0.0, 0.0]
            s = 2 * s - 1
    if msh1[1] < 0.05 and msh2[1] > 0.05:
        msh1[2] = adjust_hue(msh2, msh1[0])
    elif msh2[1] < 0.05 and msh1[1] > 0.05:
        msh2[2] = adjust_hue(msh1, msh2[0])
    msh = [(1 - s) * msh1[0] + s * msh2[0], (1 - s) * msh1[1] + s * msh2[1],
           msh1[2] + s * signed_angle_diff(msh2[2], msh1[2])]
    return lab_to_rgb(msh_to_lab(msh))


# ---------------------------------------------------------------- GetTable --
def interpolate(space, wrap, s, c1, c2):
    if space == "RGB":
        return tuple((1 - s) * a + s * b for a, b in zip(c1, c2))
    if space == "HSV":
        h1 = list(rgb_to_hsv(*c1))
        h2 = list(rgb_to_hsv(*c2))
        if wrap and abs(h1[0] - h2[0]) > 0.5:
            if h1[0] > h2[0]:
                h1[0] -= 1
            else:
                h2[0] -= 1
        h = [(1 - s) * a + s * b for a, b in zip(h1, h2)]
        if h[0] < 0:
            h[0] += 1
        return hsv_to_rgb(*h)
    if space == "Lab":
        l1, l2 = rgb_to_lab(c1), rgb_to_lab(c2)
        return lab_to_rgb(tuple((1 - s) * a + s * b for a, b in zip(l1, l2)))
    if space == "Diverging":
        return diverging(s, c1, c2)
    raise ValueError(space)


def colour_at(points, space, wrap, x):
    nodes = [(points[i], tuple(points[i + 1:i + 4])) for i in range(0, len(points), 4)]
    nodes.sort(key=lambda n: n[0])  # stable: repeated x keep their order
    if x > nodes[-1][0]:
        return nodes[-1][1]
    if x <= nodes[0][0]:
        return nodes[0][1]
    k = next(i for i, n in enumerate(nodes) if n[0] >= x)
    (x1, c1), (x2, c2) = nodes[k - 1], nodes[k]
    rgb = interpolate(space, wrap, (x - x1) / (x2 - x1), c1, c2)
    return tuple(min(max(c, 0.0), 1.0) for c in rgb)


CASES = [
    ("kCoolToWarm", COOL_TO_WARM, "Diverging", False),
    ("kBlueToRedRainbow", BLUE_TO_RED_RAINBOW, "HSV", False),
    ("kBlueToRedWrapped", BLUE_TO_RED_RAINBOW, "HSV", True),
    ("kLabStep", LAB_STEP, "Lab", False),
    ("kDivergingSaturated", DIVERGING_SATURATED, "Diverging", False),
]


def block():
    lines = ["// BEGIN generated by tests/golden/paraview_tf_reference.py (do not edit)"]
    for name, points, space, wrap in CASES:
        lines.append("const std::vector<ReferenceColour> %s = {  // %s%s" %
                     (name, space, ", HSVWrap" if wrap else ""))
        for m in POSITIONS:
            rgb = colour_at(points, space, wrap, m / (T - 1))
            lines.append("    {%d, %.12f, %.12f, %.12f}," % ((m,) + tuple(rgb)))
        lines.append("};")
    lines.append("// END generated by tests/golden/paraview_tf_reference.py")
    return "\n".join(lines) + "\n"


def main():
    text = block()
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        with open(sys.argv[2]) as f:
            source = f.read()
        if text not in source:
            sys.stderr.write("%s does not hold the block this script prints; regenerate it\n" %
                             sys.argv[2])
            return 1
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
