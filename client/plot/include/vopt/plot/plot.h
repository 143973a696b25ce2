// vopt's pictures: the MI sphere map and line plots, drawn with cairo into
// an engine::Image (straight RGBA8), with axes, ticks, labels, a title and a
// legend, text in DejaVu Sans (UTF-8: θ φ ² × · render).
//
// Sizes are in logical pixels; every figure is drawn at `scale` device
// pixels per logical pixel, so the image is (width * scale) x
// (height * scale). The default scale 2 gives readable text at 2x size:
//   line plot   720 x 440 logical -> 1440 x 880 pixels
//   sphere map  720 x 400 logical -> 1440 x 800 pixels (map 1120 x 560)
// Text is 14 (title), 12 (axis labels) and 11 (ticks, legend) logical
// pixels high, so 28 / 24 / 22 pixels at scale 2.
//
// Output depends only on the inputs (and the installed font): two draws of
// the same figure are byte-identical.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vopt/engine/types.h"

namespace vopt::plot {

using Rgb = std::array<uint8_t, 3>;

// Viridis (perceptual, monotone lightness): t in [0, 1], clamped; NaN gives
// the grey that non-finite values are drawn in.
Rgb ViridisColour(double t);
inline constexpr Rgb kNonFiniteColour{150, 150, 150};

// A categorical palette (tab10); i wraps.
Rgb PlotColour(int i);

// A rectangle in image pixels: columns [x, x + width), rows [y, y + height).
struct Frame {
  int x = 0, y = 0, width = 0, height = 0;
};

// ---- Line plots (MI over timestep, the accuracy study's curves).

struct PlotSeries {
  std::string label;  // empty: not in the legend
  // Points (x[i], y[i]); non-finite ones, and ones <= 0 on a log axis, are
  // left out (and take no part in the axis range).
  std::vector<double> x, y;
  Rgb colour{31, 119, 180};
};

struct PlotStyle {
  int width = 720;   // logical pixels (at least 240)
  int height = 440;  // logical pixels (at least 180)
  int scale = 2;     // device pixels per logical pixel, 1..8
  // Log axes over whole decades: ticks at each decade (1, 10, 100 or 10ⁿ),
  // and at 2 and 5 times each where the axis spans at most two decades.
  bool log_x = false;
  bool log_y = false;
  std::string title, x_label, y_label;
  bool point_markers = true;  // a dot at every point
};

// An axis as drawn: its range (in data units; on a log axis the
// range is still in data units, e.g. [1, 1000]) and its labelled ticks.
struct AxisScale {
  double lo = 0.0, hi = 1.0;
  bool log = false;
  std::vector<double> ticks;
  std::vector<std::string> labels;  // one per tick
};

struct LinePlotLayout {
  int image_width = 0, image_height = 0;
  Frame plot;    // the data area
  Frame legend;  // empty when no series has a label
  AxisScale x, y;
};

// Where DrawLinePlot puts things; ranges are always finite with lo < hi.
// Linear ticks are 1-2-5 steps spaced so their labels do not overlap; an
// axis whose values are all integers (timesteps) gets integer ticks.
LinePlotLayout LayOutLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style = {});

engine::Image DrawLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style = {});

// ---- The MI sphere map: MI over theta in [-180, 180) degrees (across) and
// phi in [-90, 90] degrees (up), with a colour bar, markers and the search
// path, each named in a legend.

// One evaluated view, angles in radians.
struct MapPoint {
  double theta = 0.0;
  double phi = 0.0;
  double value = 0.0;  // non-finite: drawn grey, left out of the colour range
};

enum MarkerKind : int {
  kMarkerCircle = 0,
  kMarkerCross = 1,
  kMarkerSquare = 2,
  kMarkerDiamond = 3,  // hollow, drawn around what it marks
};

// A marked view, angles in radians. A non-empty label puts it in the legend.
struct MapMarker {
  double theta = 0.0;
  double phi = 0.0;
  Rgb colour{255, 255, 255};
  int kind = kMarkerCircle;
  std::string label;
};

// The standard markers, with the colour, shape and legend label every
// picture uses: "best of map" (white circle), "median" (cyan square),
// "worst" (red cross), "search answer" (magenta hollow diamond).
enum class MarkerRole { kBestOfMap, kMedian, kWorst, kSearchAnswer };
MapMarker RoleMarker(MarkerRole role, double theta, double phi);

struct SphereMapStyle {
  int width = 720;   // logical pixels (at least 360)
  int height = 400;  // logical pixels (at least 200)
  int scale = 2;     // device pixels per logical pixel, 1..8
  std::string title;  // e.g. "ironprot.nrrd · step 3 · 256×256 · miller-madow"
  std::string value_label = "MI (bits)";  // the colour bar's label
  std::string path_label = "search path";  // legend entry of a non-empty path
  Rgb path_colour{255, 255, 255};
};

// The map's data area in the image: the largest 2:1 rectangle the margins
// leave (for the defaults at scale 2: 1120 x 560 pixels).
Frame SphereMapFrame(const SphereMapStyle& style = {});

// Image pixel (column, row) of (theta, phi) in radians: theta wrapped to
// [-pi, pi), phi clamped to [-pi/2, pi/2].
std::pair<int, int> SphereMapPixel(double theta, double phi, const SphereMapStyle& style = {});

// Each map pixel takes the value of the nearest view by great-circle angle
// (grid or scattered view sets); colours span the finite values' range (a
// constant map takes the middle colour), as the colour bar's ticks show.
// `path` is the optimiser's path of (theta, phi), a polyline that wraps
// across the theta = +-180 degree seam. No views: a grey map, markers and
// path still drawn.
engine::Image DrawSphereMap(const std::vector<MapPoint>& views, const std::vector<MapMarker>& markers,
                            const std::vector<std::pair<double, double>>& path,
                            const SphereMapStyle& style = {});

// ---- A contact sheet: views side by side in a grid, row by row, each
// with a one-line caption under it, under a title (vopt best --top --png).

struct SheetTile {
  engine::Image image;  // RGBA8, copied pixel for pixel (alpha dropped)
  std::string caption;
};

struct SheetStyle {
  int columns = 0;    // 0: ceil(sqrt(n)), at most 4
  std::string title;  // "" : none
};

// Where tile i's top-left pixel lands (centred in its cell).
std::pair<int, int> SheetTileOrigin(const std::vector<SheetTile>& tiles, size_t i, const SheetStyle& style = {});

// On white, at one device pixel per pixel: 10 px margins, a 28 px title
// band when there is a title, a 22 px caption band under each cell.
engine::Image DrawContactSheet(const std::vector<SheetTile>& tiles, const SheetStyle& style = {});

}  // namespace vopt::plot
