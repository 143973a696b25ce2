// ParaView's colour interpolation between the RGBPoints of a preset
// (vtkColorTransferFunction with midpoint 0.5 and sharpness 0, which is what
// a preset's RGBPoints carry). Internal to vopt_io.
//
// Colour conversions follow vtkMath: sRGB gamma, the D65 white point
// (0.9505, 1.0, 1.089), CIE L*a*b* with the 0.008856 / 7.787 linear toe, and
// XYZ -> RGB that scales an out-of-gamut colour down by its largest channel
// and clips negatives to 0.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace vopt::engine::colour {

using Rgb = std::array<double, 3>;

// ParaView's ColorSpace values a volume TF can use. "Lab/CIEDE2000" (a
// path search over the CIEDE2000 metric) is not among them.
enum class Space { kRgb, kHsv, kLab, kDiverging, kStep };

// "RGB", "HSV", "Lab" (also "CIELAB"), "Diverging", "Step"; matched ignoring
// case. nullopt for anything else.
std::optional<Space> ParseSpace(const std::string& name);
const char* SpaceName(Space s);

Rgb RgbToHsv(const Rgb& rgb);  // h, s, v each in [0, 1]
Rgb HsvToRgb(const Rgb& hsv);
Rgb RgbToLab(const Rgb& rgb);
Rgb LabToRgb(const Rgb& lab);

// vtkColorTransferFunctionInterpolateDiverging: Moreland's Msh
// interpolation, a white (M >= 88) midpoint between two distinct saturated
// colours, and the hue spin towards an unsaturated end.
Rgb InterpolateDiverging(double s, const Rgb& rgb1, const Rgb& rgb2);

// One interpolation step in `space` at s in [0, 1] between two colours.
// hsv_wrap: take the hue the short way round (vtk's HSVWrap).
Rgb Interpolate(Space space, bool hsv_wrap, double s, const Rgb& rgb1, const Rgb& rgb2);

struct Node {
  double x;
  Rgb rgb;
};

// The colour vtkColorTransferFunction::GetTable gives at x for nodes sorted
// by x (duplicates kept in their order): the first node's colour at or
// below the first x, the last node's beyond the last x, else the segment
// (x_{k-1}, x_k] that holds x, interpolated in `space`. Step gives the
// colour of the segment's right node.
Rgb ColourAt(const std::vector<Node>& nodes, Space space, bool hsv_wrap, double x);

}  // namespace vopt::engine::colour
