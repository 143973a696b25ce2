// The MI sphere map: every view's value drawn as a heat map over
// (theta, phi), theta across (-pi at the left edge to pi at the right) and
// phi up (-pi/2 at the bottom row to pi/2 at the top row).
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "vopt/engine/types.h"

namespace vopt::cli {

// One evaluated view. Non-finite values are drawn grey.
struct MapPoint {
  double theta = 0.0;
  double phi = 0.0;
  double value = 0.0;
};

enum MarkerKind : int { kMarkerCircle = 0, kMarkerCross = 1, kMarkerSquare = 2 };

// A marked view (best, start, ...). Every kind paints `colour` at its own
// pixel and around it, with a thin black outline.
struct MapMarker {
  double theta = 0.0;
  double phi = 0.0;
  std::array<uint8_t, 3> colour{255, 255, 255};
  int kind = kMarkerCircle;  // 0 = circle, 1 = cross, 2 = square
};

struct SphereMapStyle {
  // The map itself: rows [0, height) of the image.
  int width = 720;
  int height = 360;
  // A colour bar strip below the map (rows [height, height + 24)) with the
  // minimum value at its left end and the maximum at its right, written in
  // a built-in 5x7 digit font.
  bool colour_bar = true;
  // The optimiser path's colour.
  std::array<uint8_t, 3> path_colour{255, 255, 255};
};

// Height of the colour bar strip when style.colour_bar is on.
inline constexpr int kColourBarHeight = 24;

// A viridis-like colour map: t in [0, 1] (clamped; NaN gives grey).
std::array<uint8_t, 3> ViridisColour(double t);

// Pixel column and row of (theta, phi) in a map of the given size (theta
// wrapped to [-pi, pi), phi clamped to [-pi/2, pi/2]).
std::pair<int, int> SphereMapPixel(double theta, double phi, int width, int height);

// Each pixel takes the value of the nearest view by great-circle angle, from
// any view set (grid or scattered); colours span the finite values' range.
// `path` is the optimiser's path of (theta, phi), drawn as a polyline that
// wraps across the theta = +-pi seam instead of crossing the image.
// An empty `views` gives a dark grey map (markers and path still drawn).
engine::Image DrawSphereMap(const std::vector<MapPoint>& views,
                            const std::vector<MapMarker>& markers,
                            const std::vector<std::pair<double, double>>& path,
                            const SphereMapStyle& style = {});

}  // namespace vopt::cli
