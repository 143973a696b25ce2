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
#include <optional>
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

// A transfer function's colour bar (annotated views, contact sheets): its table (docs/spec.md §3, RGBA in
// [0, 1]; empty: no bar) and the value range it spans (unset: unknown, the
// bar is labelled in normalised values 0 and 1).
struct TfBar {
  std::vector<std::array<float, 4>> table;
  std::optional<std::pair<double, double>> range;
};

// The TF's colour at normalised value v in [0, 1] (clamped) by §3's lookup
// (f = v (T-1), m = min(floor f, T-2), linear between m and m+1), each
// channel round(255 clamp(c, 0, 1)), opacity left out.
Rgb TfColour(const std::vector<std::array<float, 4>>& table, double v);

// ---- A contact sheet: views side by side in a grid, row by row, each
// with a one-line caption under it, under a title (vopt best --top --png).

struct SheetTile {
  engine::Image image;  // RGBA8, copied pixel for pixel (alpha dropped)
  std::string caption;
};

struct SheetStyle {
  int columns = 0;    // 0: ceil(sqrt(n)), at most 4
  std::string title;  // "" : none
  TfBar bar;          // the views' transfer function, drawn under the grid (empty table: none)
};

// Where tile i's top-left pixel lands (centred in its cell).
std::pair<int, int> SheetTileOrigin(const std::vector<SheetTile>& tiles, size_t i, const SheetStyle& style = {});

// On white, at one device pixel per pixel: 10 px margins, a 28 px title
// band when there is a title, a 22 px caption band under each cell, and
// with a colour bar (style.bar) a kSheetBarBand px band under the grid
// holding it.
engine::Image DrawContactSheet(const std::vector<SheetTile>& tiles, const SheetStyle& style = {});

// ---- An annotated view (vopt render / best --png): the engine's rendered
// image with, drawn over it, the volume box's outline, an axes triad, the
// transfer function's colour bar and a title line.

// Where a world point lands in a width x height image seen by the camera
// whose docs/spec.md §2 terms are `camera` (eye, focal point, view-up,
// vertical view angle): fwd = normalize(focal - eye), up = view_up,
// right = fwd x up, a = tan(angle / 2), and with q = p - eye the inverse of
// §2's pixel rays, u = q.right / q.fwd, w = q.up / q.fwd:
//   x = W/2 (1 + u H / (a W)),  y = H/2 (1 - w / a),
// continuous image coordinates (x right, y down: pixel (i, j) covers
// [i, i+1) x [j, j+1), its ray through (i + 0.5, j + 0.5)). nullopt for a
// point not in front of the eye (q.fwd <= 0).
std::optional<std::array<double, 2>> ProjectToImage(const engine::CameraTerms& camera, int width, int height,
                                                    const std::array<double, 3>& p);

struct ViewAnnotation {
  // The render's camera (world coordinates); unset: no outline, no triad.
  std::optional<engine::CameraTerms> camera;
  // The volume box in world coordinates, {lo, hi} per axis; unset: no outline.
  std::optional<std::array<std::array<double, 3>, 2>> box;
  bool triad = true;
  TfBar bar;
  std::string title;  // "" : none
};

// Where AnnotateView puts things in a width x height picture. Sizes scale
// with k = clamp(sqrt(min(W, H) / 256), 0.7, 6) (1 at 256 x 256); a part
// that does not fit is left out (its frame empty): the title needs
// W >= 100 and H >= 60, the triad min(W, H) >= 80, the bar W >= 120 and
// H >= 80.
struct AnnotationLayout {
  double k = 1.0;
  Frame title;                    // the band across the top (two lines when one does not fit)
  Frame bar;                      // the colour bar's strip (bottom right): column bar.x is the
                                  // TF at the range's low end, bar.x + bar.width - 1 its high end
  Frame bar_panel;                // the bar with its opacity curve and ticks, on a dark panel
  double triad_x = 0, triad_y = 0;  // the triad's origin (bottom left)
  double triad_length = 0;          // of an axis lying in the image plane; 0: no triad
};
AnnotationLayout LayOutAnnotation(int width, int height, const ViewAnnotation& a);

// The render (RGBA8; alpha dropped) with, in this order: the box's 12 edges
// projected by ProjectToImage (edges between two faces turned away from the
// eye dashed, the others solid light grey; clipped at the eye), the title
// (white on a dark band), the axes triad (x red, y green, z blue, each
// axis's direction projected by the camera at the focal point, i.e. onto
// right and up; an axis along the view drawn as a circle, with a dot when
// it points at the viewer), and the colour bar: the TF's colours across
// the range, its opacity drawn above the bar as a filled curve, value
// ticks under it. Same size as the render.
engine::Image AnnotateView(const engine::Image& render, const ViewAnnotation& a);

// The colour bar band under a contact sheet's grid (DrawContactSheet).
inline constexpr int kSheetBarBand = 46;

}  // namespace vopt::plot
