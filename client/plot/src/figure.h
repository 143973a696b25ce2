// The plotting module's shared core (internal): a cairo-backed figure with
// text in DejaVu Sans, tick choice and labels, axes, markers, legends and
// titles. Coordinates are device pixels; `S(v)` turns logical into device.
#pragma once

#include <cairo.h>

#include <functional>
#include <string>
#include <vector>

#include "vopt/engine/types.h"
#include "vopt/plot/plot.h"

namespace vopt::plot::detail {

// Text sizes and colours every figure uses (logical pixels).
inline constexpr double kTitleSize = 14.0;
inline constexpr double kLabelSize = 12.0;
inline constexpr double kTickSize = 11.0;
inline constexpr double kLegendSize = 11.0;
inline constexpr Rgb kInk{30, 30, 30};        // text, frames
inline constexpr Rgb kTickInk{70, 70, 70};    // tick labels and marks
inline constexpr Rgb kGridInk{228, 228, 228};
inline constexpr Rgb kMinorGridInk{242, 242, 242};
inline constexpr Rgb kBackground{255, 255, 255};

enum class HAlign { kLeft, kCentre, kRight };
enum class VAlign { kTop, kMiddle, kBaseline };

class Figure {
 public:
  // A figure of width x height logical pixels at `scale`, painted white.
  // measure_only: a 1x1 surface, for text measurement alone.
  Figure(int width, int height, int scale, bool measure_only = false);
  ~Figure();
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;

  cairo_t* cr() { return cr_; }
  double S(double logical) const { return logical * scale_; }
  int scale() const { return scale_; }
  int width() const { return width_; }    // device pixels
  int height() const { return height_; }  // device pixels

  // Text of `size` logical pixels.
  double TextWidth(const std::string& text, double size, bool bold = false);
  // Draws text anchored at (x, y); vertical text reads bottom to top with
  // (x, y) its anchor in the rotated frame.
  void Text(const std::string& text, double x, double y, double size, HAlign h, VAlign v,
            const Rgb& colour, bool bold = false, bool vertical = false);
  // A title centred at x over at most max_width pixels: shrunk (to 70 %)
  // and then cut with an ellipsis to fit. `size` logical pixels, bold;
  // kLeft: x is its left end.
  void Title(const std::string& text, double x, double y, double max_width, double size = kTitleSize,
             const Rgb& colour = kInk, HAlign h = HAlign::kCentre, VAlign v = VAlign::kTop);

  void SetColour(const Rgb& c, double alpha = 1.0);
  void Line(double x0, double y0, double x1, double y1, double width, const Rgb& colour);
  void FillRect(double x, double y, double w, double h, const Rgb& colour);
  void StrokeRect(double x, double y, double w, double h, double width, const Rgb& colour);

  // Direct pixel writes (for rasters): flush before, mark dirty after.
  void BeginPixels();
  void SetPixel(int x, int y, const Rgb& c, uint8_t alpha = 255);  // straight colour
  void EndPixels();

  // Straight (un-premultiplied) RGBA8.
  engine::Image ToImage();

 private:
  void Font(double size, bool bold);

  int scale_, width_, height_;
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
  unsigned char* data_ = nullptr;
  int stride_ = 0;
};

// Shape of a marker centred at (x, y), `r` its logical size, filled with
// `colour` and outlined in black.
void DrawMarkerShape(Figure& fig, int kind, double x, double y, const Rgb& colour);

// The colour bar of a transfer function (plot.h TfBar) with its strip at
// `bar` (column bar.x: the range's low end, the last column its high end;
// the TF's colours copied, opacity left out), its opacity as a filled
// curve in TF colours over a `curve_height` px strip above it, and value
// ticks and labels of `tick_size` px under it in `ink`. Nothing without a
// table.
void DrawTfBar(Figure& fig, const TfBar& tf, const Frame& bar, double curve_height, double tick_size,
               const Rgb& ink);

// ---- Ticks.

// A tick label for v on a 1-2-5 grid of the given step ("−" for minus).
std::string FormatTick(double v, double step);
// 10^e as "0.01", "1", "1000" or "10⁻⁵".
std::string FormatDecade(int e);
// m x 10^e (m in 2..9) as "0.02", "500" or "2×10⁻⁵".
std::string FormatDecadeMultiple(int m, int e);

// A linear axis over [lo, hi] (pad: widen by 5 % each side; a degenerate or
// non-finite range becomes a finite one). Ticks are the finest 1-2-5 step
// whose labels fit `length` pixels: horizontal labels need their width plus
// a gap, vertical ones about two text heights. integer: steps >= 1.
AxisScale LinearAxis(Figure& fig, double lo, double hi, bool pad, bool integer, double length,
                     bool horizontal);
// A log axis over whole decades covering [lo, hi] (> 0), labelled at 1, 2
// and 5 times each decade over at most two decades where they fit, else
// every k-th decade so labels fit.
AxisScale LogAxis(Figure& fig, double lo, double hi, double length, bool horizontal);

// Position of v along [start, start + length] (y axes: start at the bottom
// and length negative).
double AxisPos(const AxisScale& a, double v, double start, double length);

// Ticks, tick labels and the axis label of a frame's bottom (x) or left (y)
// axis; `grid` draws grid lines across the frame (and minor decades on log
// axes). Returns nothing; label offsets are fixed by the text sizes.
void DrawXAxis(Figure& fig, const Frame& f, const AxisScale& a, const std::string& label, bool grid);
void DrawYAxis(Figure& fig, const Frame& f, const AxisScale& a, const std::string& label, bool grid,
               double label_x);

// ---- Legends.

struct LegendEntry {
  enum Kind { kLine, kMarker, kPath, kSwatch } kind = kLine;
  std::string label;
  Rgb colour{0, 0, 0};
  int marker = kMarkerCircle;
};

// A vertical legend box: its size in pixels, and drawing it at (x, y).
std::pair<double, double> LegendBoxSize(Figure& fig, const std::vector<LegendEntry>& entries);
void DrawLegendBox(Figure& fig, const std::vector<LegendEntry>& entries, double x, double y);
// A one-row legend centred at (cx, cy), shrunk to fit max_width.
void DrawLegendRow(Figure& fig, const std::vector<LegendEntry>& entries, double cx, double cy,
                   double max_width);

}  // namespace vopt::plot::detail
