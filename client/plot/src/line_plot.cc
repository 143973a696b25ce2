// Line plots: series over numeric (or log) axes with a title, axis labels
// and a legend to the right of the data area.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "figure.h"
#include "vopt/plot/plot.h"

namespace vopt::plot {
namespace {

using detail::Figure;

constexpr double kInf = std::numeric_limits<double>::infinity();

bool Usable(const PlotStyle& style, double x, double y) {
  return std::isfinite(x) && std::isfinite(y) && (!style.log_x || x > 0.0) && (!style.log_y || y > 0.0);
}

struct Extent {
  double lo = kInf, hi = -kInf;
  bool integer = true;
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    integer = integer && v == std::round(v);
  }
};

std::vector<detail::LegendEntry> Legend(const std::vector<PlotSeries>& series) {
  std::vector<detail::LegendEntry> out;
  for (const auto& s : series) {
    if (!s.label.empty()) out.push_back({detail::LegendEntry::kLine, s.label, s.colour});
  }
  return out;
}

PlotStyle Clamped(PlotStyle style) {
  style.width = std::clamp(style.width, 240, 8192);
  style.height = std::clamp(style.height, 180, 8192);
  style.scale = std::clamp(style.scale, 1, 8);
  return style;
}

LinePlotLayout LayOut(Figure& fig, const std::vector<PlotSeries>& series, const PlotStyle& style) {
  LinePlotLayout L;
  L.image_width = style.width * style.scale;
  L.image_height = style.height * style.scale;
  Extent ex, ey;
  for (const auto& s : series) {
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!Usable(style, s.x[i], s.y[i])) continue;
      ex.Add(s.x[i]);
      ey.Add(s.y[i]);
    }
  }
  const double top = fig.S(style.title.empty() ? 14 : 40);
  const double bottom = fig.S(8 + detail::kTickSize + 9 + (style.x_label.empty() ? 0 : detail::kLabelSize + 10) + 6);
  const double plot_h = L.image_height - top - bottom;
  L.y = style.log_y ? detail::LogAxis(fig, ey.lo, ey.hi, plot_h, false)
                    : detail::LinearAxis(fig, ey.lo, ey.hi, true, ey.integer, plot_h, false);
  double widest = 0.0;
  for (const auto& l : L.y.labels) widest = std::max(widest, fig.TextWidth(l, detail::kTickSize));
  const double left =
      fig.S(12 + (style.y_label.empty() ? 0 : detail::kLabelSize + 10) + 8) + widest;
  const auto [lw, lh] = detail::LegendBoxSize(fig, Legend(series));
  const double right = lw > 0 ? lw + fig.S(16 + 12) : fig.S(24);
  L.plot = {static_cast<int>(std::round(left)), static_cast<int>(std::round(top)),
            std::max(1, static_cast<int>(std::round(L.image_width - left - right))),
            std::max(1, static_cast<int>(std::round(plot_h)))};
  if (lw > 0) {
    L.legend = {L.plot.x + L.plot.width + static_cast<int>(fig.S(16)), L.plot.y, static_cast<int>(lw),
                static_cast<int>(lh)};
  }
  L.x = style.log_x ? detail::LogAxis(fig, ex.lo, ex.hi, L.plot.width, true)
                    : detail::LinearAxis(fig, ex.lo, ex.hi, true, ex.integer, L.plot.width, true);
  return L;
}

}  // namespace

LinePlotLayout LayOutLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style) {
  const PlotStyle s = Clamped(style);
  Figure fig(s.width, s.height, s.scale, /*measure_only=*/true);
  return LayOut(fig, series, s);
}

engine::Image DrawLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style) {
  const PlotStyle s = Clamped(style);
  Figure fig(s.width, s.height, s.scale);
  const LinePlotLayout L = LayOut(fig, series, s);
  const Frame& f = L.plot;
  cairo_t* cr = fig.cr();

  detail::DrawXAxis(fig, f, L.x, s.x_label, true);
  detail::DrawYAxis(fig, f, L.y, s.y_label, true, fig.S(12));

  // The series, clipped to the data area.
  cairo_save(cr);
  cairo_rectangle(cr, f.x, f.y, f.width, f.height);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (const auto& sr : series) {
    std::vector<std::pair<double, double>> pts;
    for (size_t i = 0; i < std::min(sr.x.size(), sr.y.size()); ++i) {
      if (!Usable(s, sr.x[i], sr.y[i])) continue;
      pts.emplace_back(detail::AxisPos(L.x, sr.x[i], f.x, f.width),
                       detail::AxisPos(L.y, sr.y[i], f.y + f.height, -f.height));
    }
    if (pts.size() >= 2) {
      cairo_move_to(cr, pts[0].first, pts[0].second);
      for (size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].first, pts[i].second);
      fig.SetColour(sr.colour);
      cairo_set_line_width(cr, fig.S(2.0));
      cairo_stroke(cr);
    }
    if (s.point_markers || pts.size() == 1) {
      for (const auto& [x, y] : pts) {
        cairo_arc(cr, x, y, fig.S(3.2), 0, 2 * std::numbers::pi);
        fig.SetColour(sr.colour);
        cairo_fill_preserve(cr);
        fig.SetColour(detail::kBackground);
        cairo_set_line_width(cr, fig.S(1.0));
        cairo_stroke(cr);
      }
    }
  }
  cairo_restore(cr);

  fig.StrokeRect(f.x + 0.5, f.y + 0.5, f.width - 1, f.height - 1, std::max(1.0, fig.S(0.75)), detail::kInk);
  detail::DrawLegendBox(fig, Legend(series), L.legend.x, L.legend.y);
  fig.Title(s.title, fig.width() / 2.0, fig.S(13), fig.width() - fig.S(24));
  return fig.ToImage();
}

}  // namespace vopt::plot
