// The CLI's line plots (report, the accuracy study).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vopt/engine/types.h"

namespace vopt::cli {

// Pictures the CLI and the accuracy study write: a line plot with axes,
// tick labels, axis titles and a legend, drawn in a built-in 3x5 font
// (letters, digits, . , - + : % ( ) / = x), scaled by 2.
struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // non-finite points (and <= 0 on a log axis) are left out
  std::array<uint8_t, 3> colour{31, 119, 180};
};

struct PlotStyle {
  int width = 720;
  int height = 440;
  bool log_x = false;
  bool log_y = false;
  std::string title, x_label, y_label;
};

engine::Image DrawLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style);

// A categorical palette (tab10-like); i wraps.
std::array<uint8_t, 3> PlotColour(int i);

}  // namespace vopt::cli
