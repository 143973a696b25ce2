// The MI sphere map: views' values as a raster over (theta, phi) with axes
// in degrees, a colour bar, markers and the search path, and a legend row.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "figure.h"
#include "vopt/plot/plot.h"

namespace vopt::plot {
namespace {

using detail::Figure;

constexpr double kPi = std::numbers::pi;
constexpr Rgb kEmptyColour{90, 90, 90};

// Margins in logical pixels around the map.
constexpr int kLeft = 62;      // phi tick labels and the phi axis label
constexpr int kRight = 98;     // the colour bar, its ticks and label
constexpr int kTopTitle = 38;  // with a title
constexpr int kTopBare = 14;   // without
constexpr int kBottom = 80;    // theta ticks, its label, the legend row
constexpr int kBarGap = 14, kBarWidth = 14;

struct Vec3 {
  double x, y, z;
};

Vec3 Direction(double theta, double phi) {
  const double c = std::cos(phi);
  return {c * std::sin(theta), std::sin(phi), c * std::cos(theta)};
}

// Nearest view by great-circle angle, which on unit vectors is nearest by
// chord length: views are bucketed in a G^3 grid over [-1, 1]^3 and a query
// searches shells of cells outward until no unvisited cell can hold a closer
// view.
class NearestView {
 public:
  explicit NearestView(const std::vector<Vec3>& dirs) : dirs_(dirs) {
    const double n = static_cast<double>(dirs.size());
    grid_ = std::clamp(static_cast<int>(std::lround(std::sqrt(n) / 2.0)), 1, 64);
    cell_ = 2.0 / grid_;
    std::vector<int> count(static_cast<size_t>(grid_) * grid_ * grid_ + 1, 0);
    std::vector<int> cell_of(dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      cell_of[i] = CellIndex(Cell(dirs[i].x), Cell(dirs[i].y), Cell(dirs[i].z));
      ++count[static_cast<size_t>(cell_of[i]) + 1];
    }
    for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    start_ = count;
    members_.resize(dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      members_[static_cast<size_t>(count[static_cast<size_t>(cell_of[i])]++)] = static_cast<int>(i);
    }
  }

  int Find(const Vec3& q) const {
    const int cx = Cell(q.x), cy = Cell(q.y), cz = Cell(q.z);
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int r = 0; r < grid_; ++r) {
      for (int x = std::max(0, cx - r); x <= std::min(grid_ - 1, cx + r); ++x) {
        for (int y = std::max(0, cy - r); y <= std::min(grid_ - 1, cy + r); ++y) {
          const bool edge_xy = std::abs(x - cx) == r || std::abs(y - cy) == r;
          for (int z = std::max(0, cz - r); z <= std::min(grid_ - 1, cz + r); ++z) {
            if (!edge_xy && std::abs(z - cz) != r) {  // only the shell at distance r
              z = (z < cz + r) ? cz + r - 1 : z;       // jump to the far face
              continue;
            }
            const int c = CellIndex(x, y, z);
            for (int k = start_[c]; k < start_[c + 1]; ++k) {
              const int i = members_[static_cast<size_t>(k)];
              const Vec3& d = dirs_[static_cast<size_t>(i)];
              const double dx = d.x - q.x, dy = d.y - q.y, dz = d.z - q.z;
              const double d2 = dx * dx + dy * dy + dz * dz;
              if (d2 < best_d2 || (d2 == best_d2 && i < best)) {
                best_d2 = d2;
                best = i;
              }
            }
          }
        }
      }
      const double reach = r * cell_;  // every unvisited cell is this far away
      if (best >= 0 && best_d2 <= reach * reach) break;
    }
    return best;
  }

 private:
  int Cell(double v) const { return std::clamp(static_cast<int>(std::floor((v + 1.0) / cell_)), 0, grid_ - 1); }
  int CellIndex(int x, int y, int z) const { return (x * grid_ + y) * grid_ + z; }

  const std::vector<Vec3>& dirs_;
  int grid_ = 1;
  double cell_ = 2.0;
  std::vector<int> start_;
  std::vector<int> members_;
};

double WrapTheta(double theta) {
  double t = std::fmod(theta + kPi, 2.0 * kPi);
  if (t < 0.0) t += 2.0 * kPi;
  return t - kPi;  // [-pi, pi)
}

SphereMapStyle Clamped(SphereMapStyle style) {
  style.width = std::clamp(style.width, 360, 8192);
  style.height = std::clamp(style.height, 200, 8192);
  style.scale = std::clamp(style.scale, 1, 8);
  return style;
}

// Continuous image coordinates of (theta, phi) over the map frame.
std::pair<double, double> MapCoords(const Frame& f, double theta, double phi) {
  const double x = f.x + (WrapTheta(theta) + kPi) / (2.0 * kPi) * f.width;
  const double p = std::clamp(phi, -kPi / 2.0, kPi / 2.0);
  return {x, f.y + (kPi / 2.0 - p) / kPi * f.height};
}

// A degree axis with ticks every `step` over [lo, hi].
AxisScale DegreeAxis(double lo, double hi, double step) {
  AxisScale a;
  a.lo = lo;
  a.hi = hi;
  for (double v = lo; v <= hi + 1e-9; v += step) {
    a.ticks.push_back(v);
    a.labels.push_back(detail::FormatTick(v, step));
  }
  return a;
}

void FillMap(Figure& fig, const Frame& f, const std::vector<MapPoint>& views, double lo, double hi) {
  fig.BeginPixels();
  if (views.empty()) {
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) fig.SetPixel(f.x + x, f.y + y, kEmptyColour);
    fig.EndPixels();
    return;
  }
  std::vector<Vec3> dirs;
  std::vector<Rgb> colours;
  for (const MapPoint& v : views) {
    dirs.push_back(Direction(v.theta, v.phi));
    colours.push_back(std::isfinite(v.value) ? ViridisColour((v.value - lo) / (hi - lo)) : kNonFiniteColour);
  }
  const NearestView nearest(dirs);
  std::vector<double> sin_t(static_cast<size_t>(f.width)), cos_t(static_cast<size_t>(f.width));
  for (int x = 0; x < f.width; ++x) {
    const double theta = -kPi + (x + 0.5) * (2.0 * kPi / f.width);
    sin_t[static_cast<size_t>(x)] = std::sin(theta);
    cos_t[static_cast<size_t>(x)] = std::cos(theta);
  }
  for (int y = 0; y < f.height; ++y) {
    const double phi = kPi / 2.0 - (y + 0.5) * (kPi / f.height);
    const double sp = std::sin(phi), cp = std::cos(phi);
    for (int x = 0; x < f.width; ++x) {
      const Vec3 q{cp * sin_t[static_cast<size_t>(x)], sp, cp * cos_t[static_cast<size_t>(x)]};
      fig.SetPixel(f.x + x, f.y + y, colours[static_cast<size_t>(nearest.Find(q))]);
    }
  }
  fig.EndPixels();
}

// The path as one polyline unwrapped across the seam, drawn at every shift
// by the map width that reaches the frame (clipped to it).
void DrawPath(Figure& fig, const Frame& f, const std::vector<std::pair<double, double>>& path, const Rgb& colour) {
  if (path.empty()) return;
  std::vector<std::pair<double, double>> pts;
  for (const auto& [theta, phi] : path) {
    auto [x, y] = MapCoords(f, theta, phi);
    if (!pts.empty()) {  // the short way round
      while (x - pts.back().first > f.width / 2.0) x -= f.width;
      while (pts.back().first - x > f.width / 2.0) x += f.width;
    }
    pts.emplace_back(x, y);
  }
  double min_x = pts[0].first, max_x = pts[0].first;
  for (const auto& p : pts) min_x = std::min(min_x, p.first), max_x = std::max(max_x, p.first);
  cairo_t* cr = fig.cr();
  cairo_save(cr);
  cairo_rectangle(cr, f.x, f.y, f.width, f.height);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  const int k0 = static_cast<int>(std::floor((f.x - max_x) / f.width));
  const int k1 = static_cast<int>(std::ceil((f.x + f.width - min_x) / f.width));
  for (int k = k0; k <= k1; ++k) {
    const double shift = k * static_cast<double>(f.width);
    cairo_new_path(cr);
    cairo_move_to(cr, pts[0].first + shift, pts[0].second);
    for (size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].first + shift, pts[i].second);
    if (pts.size() == 1) cairo_line_to(cr, pts[0].first + shift, pts[0].second);
    fig.SetColour({0, 0, 0});
    cairo_set_line_width(cr, fig.S(3.6));
    cairo_stroke_preserve(cr);
    fig.SetColour(colour);
    cairo_set_line_width(cr, fig.S(1.8));
    cairo_stroke(cr);
    for (const auto& p : pts) {  // the evaluated views
      cairo_arc(cr, p.first + shift, p.second, fig.S(2.2), 0, 2 * kPi);
      fig.SetColour(colour);
      cairo_fill(cr);
    }
  }
  cairo_restore(cr);
}

void DrawColourBar(Figure& fig, const Frame& f, const AxisScale& bar, bool have_range, const std::string& label) {
  const int x0 = f.x + f.width + static_cast<int>(fig.S(kBarGap));
  const int w = static_cast<int>(fig.S(kBarWidth));
  fig.BeginPixels();
  for (int y = 0; y < f.height; ++y) {
    const Rgb c = ViridisColour(1.0 - (y + 0.5) / f.height);
    for (int x = 0; x < w; ++x) fig.SetPixel(x0 + x, f.y + y, c);
  }
  fig.EndPixels();
  fig.StrokeRect(x0 + 0.5, f.y + 0.5, w - 1, f.height - 1, std::max(1.0, fig.S(0.75)), detail::kInk);
  const double right = x0 + w;
  double widest = 0.0;
  if (have_range) {
    for (size_t i = 0; i < bar.ticks.size(); ++i) {
      const double y = std::round(detail::AxisPos(bar, bar.ticks[i], f.y + f.height, -f.height)) + 0.5;
      fig.Line(right, y, right + fig.S(5), y, fig.S(1), detail::kTickInk);
      fig.Text(bar.labels[i], right + fig.S(8), y, detail::kTickSize, detail::HAlign::kLeft, detail::VAlign::kMiddle,
               detail::kTickInk);
      widest = std::max(widest, fig.TextWidth(bar.labels[i], detail::kTickSize));
    }
  }
  // The label reads bottom to top beside the ticks (at least at a fixed
  // offset, so short tick labels do not pull it in).
  const double lx = right + fig.S(8) + std::max(widest, fig.S(30)) + fig.S(8);
  fig.Text(label, lx, f.y + f.height / 2.0, detail::kLabelSize, detail::HAlign::kCentre, detail::VAlign::kTop,
           detail::kInk, false, true);
}

}  // namespace

MapMarker RoleMarker(MarkerRole role, double theta, double phi) {
  switch (role) {
    case MarkerRole::kBestOfMap:
      return {theta, phi, {255, 255, 255}, kMarkerCircle, "best of map"};
    case MarkerRole::kMedian:
      return {theta, phi, {80, 220, 255}, kMarkerSquare, "median"};
    case MarkerRole::kWorst:
      return {theta, phi, {240, 40, 40}, kMarkerCross, "worst"};
    case MarkerRole::kSearchAnswer:
    default:
      return {theta, phi, {255, 60, 200}, kMarkerDiamond, "search answer"};
  }
}

Frame SphereMapFrame(const SphereMapStyle& style) {
  const SphereMapStyle s = Clamped(style);
  const int top = s.title.empty() ? kTopBare : kTopTitle;
  const int avail_w = s.width - kLeft - kRight, avail_h = s.height - top - kBottom;
  const int w = std::max(2, std::min(avail_w, 2 * avail_h) / 2 * 2);
  Frame f;
  f.x = (kLeft + (avail_w - w) / 2) * s.scale;
  f.y = top * s.scale;
  f.width = w * s.scale;
  f.height = w / 2 * s.scale;
  return f;
}

std::pair<int, int> SphereMapPixel(double theta, double phi, const SphereMapStyle& style) {
  const Frame f = SphereMapFrame(style);
  const auto [x, y] = MapCoords(f, theta, phi);
  return {std::clamp(static_cast<int>(std::floor(x)), f.x, f.x + f.width - 1),
          std::clamp(static_cast<int>(std::floor(y)), f.y, f.y + f.height - 1)};
}

engine::Image DrawSphereMap(const std::vector<MapPoint>& views, const std::vector<MapMarker>& markers,
                            const std::vector<std::pair<double, double>>& path, const SphereMapStyle& style) {
  const SphereMapStyle s = Clamped(style);
  Figure fig(s.width, s.height, s.scale);
  const Frame f = SphereMapFrame(s);
  cairo_t* cr = fig.cr();

  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  bool non_finite = false;
  for (const MapPoint& v : views) {
    if (!std::isfinite(v.value)) {
      non_finite = true;
      continue;
    }
    lo = std::min(lo, v.value);
    hi = std::max(hi, v.value);
  }
  const bool have_range = lo <= hi;
  // The colour bar's range is the values' (a constant widened around it);
  // a value v is coloured at (v - bar.lo) / (bar.hi - bar.lo).
  const AxisScale bar = detail::LinearAxis(fig, have_range ? lo : 0.0, have_range ? hi : 1.0, false, false,
                                           f.height, false);

  FillMap(fig, f, views, bar.lo, bar.hi);
  fig.StrokeRect(f.x - 0.5, f.y - 0.5, f.width + 1, f.height + 1, std::max(1.0, fig.S(0.75)), detail::kInk);

  detail::DrawXAxis(fig, f, DegreeAxis(-180, 180, 45), "\u03b8 (deg)", false);
  detail::DrawYAxis(fig, f, DegreeAxis(-90, 90, 30), "\u03c6 (deg)", false, fig.S(12));
  DrawColourBar(fig, f, bar, have_range, s.value_label);

  DrawPath(fig, f, path, s.path_colour);
  // Markers wrap across the seam: drawn at their place and one map width
  // either side, clipped to the map's columns.
  cairo_save(cr);
  cairo_rectangle(cr, f.x, f.y - fig.S(7), f.width, f.height + fig.S(14));
  cairo_clip(cr);
  for (const MapMarker& m : markers) {
    const auto [x, y] = MapCoords(f, m.theta, m.phi);
    for (int k = -1; k <= 1; ++k) detail::DrawMarkerShape(fig, m.kind, x + k * f.width, y, m.colour);
  }
  cairo_restore(cr);

  std::vector<detail::LegendEntry> legend;
  for (const MapMarker& m : markers) {
    if (!m.label.empty()) legend.push_back({detail::LegendEntry::kMarker, m.label, m.colour, m.kind});
  }
  if (!path.empty() && !s.path_label.empty()) {
    legend.push_back({detail::LegendEntry::kPath, s.path_label, s.path_colour});
  }
  if (non_finite) legend.push_back({detail::LegendEntry::kSwatch, "no value", kNonFiniteColour});
  // The legend row sits under the theta axis label.
  const double legend_y = f.y + f.height + fig.S(8 + detail::kTickSize + 9 + detail::kLabelSize + 22);
  detail::DrawLegendRow(fig, legend, fig.width() / 2.0, legend_y, fig.width() - fig.S(16));

  fig.Title(s.title, fig.width() / 2.0, fig.S(13), fig.width() - fig.S(24));
  return fig.ToImage();
}

}  // namespace vopt::plot
