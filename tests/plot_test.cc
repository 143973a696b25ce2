// vopt_plot: figure sizes, the sphere map's cells, markers and path, tick
// labels, legends, titles, left-out points, degenerate data, determinism;
// the annotated view's box outline, triad, colour bar and title.
// With VOPT_PLOT_SAMPLES=DIR it also writes sample pictures to DIR.
#include "vopt/plot/plot.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "vopt/engine/camera_terms.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt::plot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Rgb PixelAt(const engine::Image& image, int x, int y) {
  const uint8_t* p = &image.rgba[(static_cast<size_t>(y) * image.width + x) * 4];
  return {p[0], p[1], p[2]};
}

double Luminance(const Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// Pixels in [x0, x1) x [y0, y1) that are not the white background.
int Ink(const engine::Image& image, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) n += PixelAt(image, x, y) != Rgb{255, 255, 255};
  return n;
}

double Deg(double d) { return d * kPi / 180.0; }

// A grid of views every 10 degrees with MI = theta index + phi index.
std::vector<MapPoint> GridViews() {
  std::vector<MapPoint> v;
  for (int i = 0; i < 36; ++i)
    for (int j = 0; j <= 18; ++j) v.push_back({Deg(-180 + 10 * i), Deg(-90 + 10 * j), 0.1 * i + 0.05 * j});
  return v;
}

std::vector<MapPoint> Fibonacci(int n, bool cosine) {
  std::vector<MapPoint> out;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double phi = std::asin(1.0 - 2.0 * (i + 0.5) / n);
    const double theta = std::remainder(golden * i, 2.0 * kPi);
    out.push_back({theta, phi, cosine ? 2.0 + std::cos(phi) * (1.0 + 0.5 * std::sin(2 * theta)) : double(i)});
  }
  return out;
}

TEST(Colours, ViridisEndsAndMonotoneLightness) {
  EXPECT_EQ(ViridisColour(0.0), (Rgb{68, 1, 84}));
  EXPECT_EQ(ViridisColour(1.0), (Rgb{253, 231, 37}));
  EXPECT_EQ(ViridisColour(-3.0), ViridisColour(0.0));
  EXPECT_EQ(ViridisColour(7.0), ViridisColour(1.0));
  EXPECT_EQ(ViridisColour(kNaN), kNonFiniteColour);
  double last = -1.0;
  for (int i = 0; i <= 100; ++i) {
    const double l = Luminance(ViridisColour(i / 100.0));
    EXPECT_GT(l, last) << i;
    last = l;
  }
  EXPECT_EQ(PlotColour(0), PlotColour(10));
  EXPECT_NE(PlotColour(0), PlotColour(1));
}

TEST(SphereMap, DocumentedSizes) {
  const engine::Image image = DrawSphereMap(GridViews(), {}, {});
  EXPECT_EQ(image.width, 1440);
  EXPECT_EQ(image.height, 800);
  EXPECT_EQ(image.rgba.size(), size_t{1440} * 800 * 4);
  const Frame f = SphereMapFrame();
  EXPECT_EQ(f.width, 1120);
  EXPECT_EQ(f.height, 560);
  SphereMapStyle one;
  one.scale = 1;
  const engine::Image small = DrawSphereMap(GridViews(), {}, {}, one);
  EXPECT_EQ(small.width, 720);
  EXPECT_EQ(small.height, 400);
  EXPECT_EQ(SphereMapFrame(one).width * 2, f.width);
}

TEST(SphereMap, PixelLayout) {
  const Frame f = SphereMapFrame();
  EXPECT_EQ(SphereMapPixel(-kPi, kPi / 2), (std::pair<int, int>{f.x, f.y}));
  EXPECT_EQ(SphereMapPixel(kPi - 1e-9, -kPi / 2), (std::pair<int, int>{f.x + f.width - 1, f.y + f.height - 1}));
  EXPECT_EQ(SphereMapPixel(0.0, 0.0), (std::pair<int, int>{f.x + f.width / 2, f.y + f.height / 2}));
  EXPECT_EQ(SphereMapPixel(kPi, 0.0).first, f.x);  // +pi wraps to -pi
  EXPECT_EQ(SphereMapPixel(3 * kPi, 0.0).first, f.x);
}

TEST(SphereMap, CellHasTheColourOfItsMi) {
  const auto views = GridViews();  // values 0 .. 3.5 + 0.9
  const double lo = 0.0, hi = 0.1 * 35 + 0.05 * 18;
  const engine::Image image = DrawSphereMap(views, {}, {});
  for (const auto& [ti, pj] : std::vector<std::pair<int, int>>{{3, 4}, {20, 9}, {30, 15}, {18, 9}}) {
    const MapPoint& v = views[static_cast<size_t>(ti * 19 + pj)];
    const auto [x, y] = SphereMapPixel(v.theta, v.phi);
    EXPECT_EQ(PixelAt(image, x, y), ViridisColour((v.value - lo) / (hi - lo))) << ti << "," << pj;
  }
}

TEST(SphereMap, NearestViewMatchesBruteForce) {
  const auto views = Fibonacci(300, false);
  SphereMapStyle style;
  style.scale = 1;
  const engine::Image image = DrawSphereMap(views, {}, {}, style);
  const Frame f = SphereMapFrame(style);
  std::mt19937 rng(7);
  int checked = 0;
  for (int k = 0; k < 400; ++k) {
    const int px = 2 + static_cast<int>(rng() % static_cast<unsigned>(f.width - 4));
    const int py = 2 + static_cast<int>(rng() % static_cast<unsigned>(f.height - 4));
    const double theta = -kPi + (px + 0.5) * 2 * kPi / f.width, phi = kPi / 2 - (py + 0.5) * kPi / f.height;
    size_t best = 0;
    double best_d = 1e9, second = 1e9;
    for (size_t i = 0; i < views.size(); ++i) {
      const double c = std::sin(phi) * std::sin(views[i].phi) +
                       std::cos(phi) * std::cos(views[i].phi) * std::cos(theta - views[i].theta);
      const double d = std::acos(std::clamp(c, -1.0, 1.0));
      if (d < best_d) {
        second = best_d;
        best_d = d;
        best = i;
      } else {
        second = std::min(second, d);
      }
    }
    if (second - best_d < 1e-6) continue;  // a tie: either is right
    EXPECT_EQ(PixelAt(image, f.x + px, f.y + py), ViridisColour(views[best].value / (views.size() - 1)))
        << px << "," << py;
    ++checked;
  }
  EXPECT_GT(checked, 350);
}

TEST(SphereMap, MarkersPaintTheirColourAtTheirPlace) {
  const auto views = GridViews();
  const std::vector<MapMarker> markers = {RoleMarker(MarkerRole::kBestOfMap, 1.0, 0.5),
                                          RoleMarker(MarkerRole::kMedian, -2.0, -0.7),
                                          RoleMarker(MarkerRole::kWorst, 2.5, 0.9)};
  const engine::Image image = DrawSphereMap(views, markers, {});
  const engine::Image bare = DrawSphereMap(views, {}, {});
  for (const MapMarker& m : markers) {
    const auto [x, y] = SphereMapPixel(m.theta, m.phi);
    EXPECT_EQ(PixelAt(image, x, y), m.colour) << m.label;
    // 30 pixels away the map is unchanged.
    EXPECT_EQ(PixelAt(image, x + 30, y), PixelAt(bare, x + 30, y)) << m.label;
  }
  EXPECT_EQ(RoleMarker(MarkerRole::kBestOfMap, 0, 0).label, "best of map");
  EXPECT_EQ(RoleMarker(MarkerRole::kMedian, 0, 0).label, "median");
  EXPECT_EQ(RoleMarker(MarkerRole::kWorst, 0, 0).label, "worst");
  EXPECT_EQ(RoleMarker(MarkerRole::kSearchAnswer, 0, 0).label, "search answer");
  // The hollow search-answer diamond leaves the best-of-map circle visible
  // when both mark the same view.
  const engine::Image both = DrawSphereMap(
      views, {RoleMarker(MarkerRole::kBestOfMap, 0.3, 0.2), RoleMarker(MarkerRole::kSearchAnswer, 0.3, 0.2)}, {});
  const auto [bx, by] = SphereMapPixel(0.3, 0.2);
  EXPECT_EQ(PixelAt(both, bx, by), (Rgb{255, 255, 255}));
  EXPECT_EQ(PixelAt(both, bx + 17, by), RoleMarker(MarkerRole::kSearchAnswer, 0, 0).colour);
}

TEST(SphereMap, MarkerAtTheSeamWrapsToTheOtherEdge) {
  const MapMarker m{-kPi + 0.001, 0.0, {0, 255, 0}, kMarkerSquare, "edge"};
  const engine::Image image = DrawSphereMap(GridViews(), {m}, {});
  const Frame f = SphereMapFrame();
  const int y = SphereMapPixel(0.0, 0.0).second;
  EXPECT_EQ(PixelAt(image, f.x + 2, y), m.colour);
  EXPECT_EQ(PixelAt(image, f.x + f.width - 3, y), m.colour);
}

TEST(SphereMap, PathWrapsAcrossTheSeam) {
  const std::vector<MapPoint> views = {{0, 0, 1.0}};
  SphereMapStyle style;
  style.path_colour = {255, 0, 255};
  // From theta = 170 deg to -170 deg: the short way, across the seam.
  const engine::Image image = DrawSphereMap(views, {}, {{Deg(170), 0.0}, {Deg(-170), 0.0}}, style);
  const int y = SphereMapPixel(0.0, 0.0).second;
  const Frame f = SphereMapFrame();
  EXPECT_EQ(PixelAt(image, f.x + 1, y), style.path_colour);
  EXPECT_EQ(PixelAt(image, f.x + f.width - 2, y), style.path_colour);
  EXPECT_NE(PixelAt(image, SphereMapPixel(0.0, 0.0).first, y), style.path_colour);  // not the long way
  const engine::Image plain = DrawSphereMap(views, {}, {{-1.0, 0.3}, {1.0, 0.3}}, style);
  const int y2 = SphereMapPixel(0.0, 0.3).second;
  for (double t : {-0.9, -0.5, 0.0, 0.5, 0.9}) {
    EXPECT_EQ(PixelAt(plain, SphereMapPixel(t, 0.3).first, y2), style.path_colour) << t;
  }
}

TEST(SphereMap, TickLabelsUnderEveryThetaAndBesideEveryPhiTick) {
  const engine::Image image = DrawSphereMap(GridViews(), {}, {});
  const Frame f = SphereMapFrame();
  const int band0 = f.y + f.height + 14, band1 = band0 + 24;  // theta tick labels
  for (int k = 0; k <= 8; ++k) {
    const int x = f.x + k * f.width / 8;
    EXPECT_GT(Ink(image, x - 12, band0, x + 12, band1), 40) << "theta tick " << k;
  }
  // Between ticks the band is blank (labels are centred on their ticks).
  EXPECT_EQ(Ink(image, f.x + f.width / 16 - 8, band0, f.x + f.width / 16 + 8, band1), 0);
  for (int k = 0; k <= 6; ++k) {
    const int y = f.y + f.height - k * f.height / 6;
    EXPECT_GT(Ink(image, f.x - 50, y - 8, f.x - 14, y + 8), 30) << "phi tick " << k;
  }
  // Axis labels: below the tick labels, and left of the phi tick labels.
  EXPECT_GT(Ink(image, f.x + f.width / 2 - 60, band1 + 4, f.x + f.width / 2 + 60, band1 + 40), 60);
  EXPECT_GT(Ink(image, 0, f.y + f.height / 2 - 60, 60, f.y + f.height / 2 + 60), 60);
  // The colour bar's tick labels.
  EXPECT_GT(Ink(image, f.x + f.width + 70, f.y, f.x + f.width + 150, f.y + f.height), 300);
}

TEST(SphereMap, LegendAndTitle) {
  const auto views = GridViews();
  const Frame f = SphereMapFrame();
  const int legend0 = f.y + f.height + 110;
  SphereMapStyle titled;
  titled.title = "ironprot.nrrd \u00b7 step 3 \u00b7 256\u00d7256 \u00b7 miller-madow";
  const Frame tf = SphereMapFrame(titled);
  const engine::Image bare = DrawSphereMap(views, {}, {}, titled);
  EXPECT_EQ(Ink(bare, 0, tf.y + tf.height + 110, bare.width, bare.height), 0);  // nothing to name
  EXPECT_GT(Ink(bare, 0, 0, bare.width, tf.y - 14), 500);      // the title
  const engine::Image untitled = DrawSphereMap(views, {}, {});
  EXPECT_EQ(Ink(untitled, 0, 0, untitled.width, f.y - 16), 0);
  const engine::Image named = DrawSphereMap(views, {RoleMarker(MarkerRole::kBestOfMap, 0, 0)}, {{0, 0}, {1, 1}});
  EXPECT_GT(Ink(named, 0, legend0, named.width, named.height), 500);
}

TEST(SphereMap, NonFiniteViewsAreGreyAndLeftOutOfTheRange) {
  auto views = GridViews();
  const MapPoint probe = views[100];
  auto with_nan = views;
  with_nan[200].value = kNaN;
  with_nan[201].value = kInf;
  with_nan.push_back({Deg(5), Deg(5), kNaN});
  const engine::Image a = DrawSphereMap(views, {}, {});
  const engine::Image b = DrawSphereMap(with_nan, {}, {});
  const auto [px, py] = SphereMapPixel(probe.theta, probe.phi);
  EXPECT_EQ(PixelAt(a, px, py), PixelAt(b, px, py));
  const auto [nx, ny] = SphereMapPixel(Deg(5), Deg(5));
  EXPECT_EQ(PixelAt(b, nx, ny), kNonFiniteColour);
  // An empty map is drawn (grey, with axes).
  const engine::Image empty = DrawSphereMap({}, {}, {});
  EXPECT_EQ(empty.width, 1440);
  const Frame f = SphereMapFrame();
  EXPECT_EQ(PixelAt(empty, f.x + 100, f.y + 100), PixelAt(empty, f.x + 500, f.y + 300));
  // A constant map: every cell the middle colour.
  const engine::Image flat = DrawSphereMap({{0, 0, 2.0}, {1, 1, 2.0}}, {}, {});
  EXPECT_EQ(PixelAt(flat, f.x + 100, f.y + 100), ViridisColour(0.5));
}

// ---- Line plots.

PlotSeries Series(std::vector<double> x, std::vector<double> y, std::string label = "s", int colour = 0) {
  return {std::move(label), std::move(x), std::move(y), PlotColour(colour)};
}

TEST(LinePlot, DocumentedSize) {
  const engine::Image image = DrawLinePlot({Series({0, 1, 2}, {1, 3, 2})});
  EXPECT_EQ(image.width, 1440);
  EXPECT_EQ(image.height, 880);
  PlotStyle one;
  one.scale = 1;
  EXPECT_EQ(DrawLinePlot({Series({0, 1}, {1, 2})}, one).width, 720);
}

TEST(LinePlot, NiceTicksWithReadableLabels) {
  PlotStyle style;
  const LinePlotLayout L = LayOutLinePlot({Series({0, 1, 2, 3, 4, 5, 6, 7}, {3.1, 3.4, 3.3, 3.9, 4.2, 4.0, 4.4, 4.1})},
                                          style);
  // Integer x (timesteps): integer ticks.
  ASSERT_GE(L.x.ticks.size(), 3u);
  for (double t : L.x.ticks) EXPECT_EQ(t, std::round(t));
  EXPECT_LE(L.x.lo, 0.0);
  EXPECT_GE(L.x.hi, 7.0);
  // 1-2-5 steps.
  ASSERT_GE(L.y.ticks.size(), 3u);
  const double step = L.y.ticks[1] - L.y.ticks[0];
  const double m = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  EXPECT_TRUE(std::abs(m - 1) < 1e-6 || std::abs(m - 2) < 1e-6 || std::abs(m - 5) < 1e-6) << step;
  EXPECT_LE(L.y.lo, 3.1);
  EXPECT_GE(L.y.hi, 4.4);
  EXPECT_LE(L.x.ticks.size(), 11u);
  EXPECT_EQ(L.y.labels.size(), L.y.ticks.size());
  // Labels are drawn: ink under each x tick, beside each y tick.
  const engine::Image image =
      DrawLinePlot({Series({0, 1, 2, 3, 4, 5, 6, 7}, {3.1, 3.4, 3.3, 3.9, 4.2, 4.0, 4.4, 4.1})}, style);
  const Frame& f = L.plot;
  for (double t : L.x.ticks) {
    const int x = f.x + static_cast<int>((t - L.x.lo) / (L.x.hi - L.x.lo) * f.width);
    EXPECT_GT(Ink(image, x - 10, f.y + f.height + 14, x + 10, f.y + f.height + 38), 20) << t;
  }
  for (double t : L.y.ticks) {
    const int y = f.y + f.height - static_cast<int>((t - L.y.lo) / (L.y.hi - L.y.lo) * f.height);
    EXPECT_GT(Ink(image, f.x - 60, y - 8, f.x - 14, y + 8), 20) << t;
  }
}

TEST(LinePlot, LegendTitleAndAxisLabels) {
  PlotStyle style;
  style.title = "best-view MI over time";
  style.x_label = "timestep";
  style.y_label = "MI (bits)";
  const std::vector<PlotSeries> series = {Series({0, 1, 2}, {1, 2, 3}, "best MI", 0),
                                          Series({0, 1, 2}, {2, 1, 0.5}, "median MI", 1)};
  const LinePlotLayout L = LayOutLinePlot(series, style);
  ASSERT_GT(L.legend.width, 0);
  EXPECT_GE(L.legend.x, L.plot.x + L.plot.width);
  const engine::Image image = DrawLinePlot(series, style);
  EXPECT_GT(Ink(image, L.legend.x + 4, L.legend.y + 4, L.legend.x + L.legend.width - 4,
                L.legend.y + L.legend.height - 4),
            400);
  EXPECT_GT(Ink(image, 0, 0, image.width, L.plot.y - 4), 500);                     // title
  EXPECT_GT(Ink(image, 0, L.plot.y, L.plot.x - 70, L.plot.y + L.plot.height), 150);  // y label
  EXPECT_GT(Ink(image, L.plot.x, L.plot.y + L.plot.height + 44, L.plot.x + L.plot.width, image.height), 150);
  // Unlabelled series: no legend, a wider plot.
  const LinePlotLayout bare = LayOutLinePlot({Series({0, 1}, {1, 2}, "")}, style);
  EXPECT_EQ(bare.legend.width, 0);
  EXPECT_GT(bare.plot.width, L.plot.width);
}

TEST(LinePlot, NonFinitePointsAreLeftOut) {
  const LinePlotLayout clean = LayOutLinePlot({Series({1, 2, 3}, {1, 2, 3})});
  const LinePlotLayout dirty =
      LayOutLinePlot({Series({1, 2, kNaN, 3, 4, kInf}, {1, 2, 5, 3, kNaN, 1e9}), Series({kNaN}, {kInf})});
  EXPECT_DOUBLE_EQ(dirty.x.lo, clean.x.lo);
  EXPECT_DOUBLE_EQ(dirty.x.hi, clean.x.hi);
  EXPECT_DOUBLE_EQ(dirty.y.lo, clean.y.lo);
  EXPECT_DOUBLE_EQ(dirty.y.hi, clean.y.hi);
  const engine::Image image = DrawLinePlot({Series({1, kNaN, 3}, {1, 2, kInf})});
  EXPECT_EQ(image.width, 1440);
}

TEST(LinePlot, LogAxesLeaveOutNonPositiveValues) {
  PlotStyle style;
  style.log_x = true;
  style.log_y = true;
  const LinePlotLayout L = LayOutLinePlot({Series({-1, 0, 2, 30, 400}, {0.5, 0.02, 0.03, 0.2, -4})}, style);
  EXPECT_TRUE(L.x.log);
  EXPECT_DOUBLE_EQ(L.x.lo, 1.0);  // from 2 (not -1 or 0) ..
  EXPECT_DOUBLE_EQ(L.x.hi, 100.0);  // .. to 30 (400's y is negative)
  EXPECT_NEAR(L.y.lo, 0.01, 1e-12);
  EXPECT_NEAR(L.y.hi, 1.0, 1e-12);
  for (double t : L.y.ticks) EXPECT_GT(t, 0.0);
  // Two decades: 1, 2 and 5 times each are labelled.
  const std::vector<std::string> want = {"0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"};
  EXPECT_EQ(L.y.labels, want);
  // Five decades: decades only.
  const LinePlotLayout wide = LayOutLinePlot({Series({1, 2}, {1e-5, 0.5})}, style);
  EXPECT_EQ(wide.y.labels.front(), "10\u207b\u2075");
  EXPECT_EQ(wide.y.labels.back(), "1");
  for (const auto& l : wide.y.labels) EXPECT_EQ(l.find("2"), std::string::npos) << l;
  const engine::Image image = DrawLinePlot({Series({-1, 0, 2, 30}, {0.5, 0.02, 0.03, 0.2})}, style);
  EXPECT_EQ(image.height, 880);
}

TEST(LinePlot, OnePointConstantAndEmptySeriesHaveFiniteRanges) {
  const std::vector<std::vector<PlotSeries>> cases = {
      {Series({3}, {2.5})}, {Series({0, 1, 2, 3}, {1.25, 1.25, 1.25, 1.25})}, {}, {Series({}, {})},
      {Series({5, 5}, {0, 0})}};
  for (const auto& c : cases) {
    for (bool log : {false, true}) {
      PlotStyle style;
      style.log_x = style.log_y = log;
      const LinePlotLayout L = LayOutLinePlot(c, style);
      EXPECT_TRUE(std::isfinite(L.x.lo) && std::isfinite(L.x.hi) && L.x.lo < L.x.hi);
      EXPECT_TRUE(std::isfinite(L.y.lo) && std::isfinite(L.y.hi) && L.y.lo < L.y.hi);
      EXPECT_FALSE(L.y.ticks.empty());
      const engine::Image image = DrawLinePlot(c, style);
      EXPECT_EQ(image.width, 1440);
    }
  }
  const LinePlotLayout one = LayOutLinePlot({Series({3}, {2.5})});
  EXPECT_LT(one.y.lo, 2.5);
  EXPECT_GT(one.y.hi, 2.5);
}

// ---- The annotated view (vopt render / best --png).

engine::Image Black(int w, int h) {
  engine::Image im;
  im.width = w;
  im.height = h;
  im.rgba.assign(static_cast<size_t>(w) * h * 4, 0);
  for (size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
  return im;
}

bool Bright(const Rgb& c) { return c[0] >= 180 && c[1] >= 180 && c[2] >= 180; }
bool Dark(const Rgb& c) { return c[0] < 40 && c[1] < 40 && c[2] < 40; }

// A box of dims (nx, ny, nz), spacing s, origin o, seen from pose (theta,
// phi) at distance d (in bounding radii), fov_y degrees: docs/spec.md §2's
// frame computed here, on its own, and the pixel a world point lands on by
// inverting its pixel rays.
struct SpecCamera {
  std::array<double, 3> c{}, eye{}, fwd{}, right{}, up{};
  double a = 0;
  int w = 0, h = 0;

  SpecCamera(std::array<int, 3> n, std::array<double, 3> s, std::array<double, 3> o, double theta, double phi,
             double d, double fov_deg, int width, int height)
      : w(width), h(height) {
    double r2 = 0;
    for (int k = 0; k < 3; ++k) {
      c[k] = 0.5 * (n[k] - 1) * s[k];
      r2 += c[k] * c[k];
    }
    const double radius = std::sqrt(r2);
    const std::array<double, 3> dir{std::cos(phi) * std::sin(theta), std::sin(phi), std::cos(phi) * std::cos(theta)};
    for (int k = 0; k < 3; ++k) eye[k] = c[k] + d * radius * dir[k];
    double len = 0;
    for (int k = 0; k < 3; ++k) len += (c[k] - eye[k]) * (c[k] - eye[k]);
    for (int k = 0; k < 3; ++k) fwd[k] = (c[k] - eye[k]) / std::sqrt(len);
    right = {std::cos(theta), 0.0, -std::sin(theta)};
    up = {right[1] * fwd[2] - right[2] * fwd[1], right[2] * fwd[0] - right[0] * fwd[2],
          right[0] * fwd[1] - right[1] * fwd[0]};
    a = std::tan(fov_deg * kPi / 360.0);
    for (int k = 0; k < 3; ++k) {  // into world coordinates
      c[k] += o[k];
      eye[k] += o[k];
    }
  }
  // u = (2(i+0.5)/W - 1) a W/H, w = (1 - 2(j+0.5)/H) a, solved for i + 0.5
  // and j + 0.5 with u, w the point's offsets along right and up per unit
  // along fwd.
  std::array<double, 2> Pixel(const std::array<double, 3>& p) const {
    double z = 0, x = 0, y = 0;
    for (int k = 0; k < 3; ++k) {
      z += (p[k] - eye[k]) * fwd[k];
      x += (p[k] - eye[k]) * right[k];
      y += (p[k] - eye[k]) * up[k];
    }
    const double u = x / z, v = y / z;
    return {(u / (a * w / h) + 1.0) * w / 2.0, (1.0 - v / a) * h / 2.0};
  }
  engine::CameraTerms Terms(double fov_deg) const {
    return {eye, c, up, fov_deg};
  }
};

std::array<std::array<double, 3>, 2> Box(std::array<int, 3> n, std::array<double, 3> s, std::array<double, 3> o) {
  std::array<std::array<double, 3>, 2> b{};
  for (int k = 0; k < 3; ++k) {
    b[0][k] = o[k];
    b[1][k] = o[k] + (n[k] - 1) * s[k];
  }
  return b;
}

TEST(Annotation, ProjectionInvertsTheSpecsPixelRaysForTheEnginesCamera) {
  // The engine's camera terms (what the CLI annotates with) against §2's
  // frame built here, at poses off the axes and an origin away from 0.
  const std::array<int, 3> n{40, 25, 16};
  const std::array<double, 3> s{0.5, 1.0, 2.0}, o{-3.0, 7.0, 100.0};
  engine::Volume v;
  v.nx = n[0];
  v.ny = n[1];
  v.nz = n[2];
  v.sx = 0.5f;
  v.sy = 1.0f;
  v.sz = 2.0f;
  v.ox = o[0];
  v.oy = o[1];
  v.oz = o[2];
  engine::CameraOptions cam;
  cam.width = 320;
  cam.height = 200;
  cam.fov_y_deg = 35.0;
  cam.distance = 3.0;
  const auto box = Box(n, s, o);
  for (const auto& [theta, phi] : {std::pair{0.7, 0.3}, std::pair{-2.5, -1.1}, std::pair{3.0, 1.5}}) {
    const engine::CameraTerms terms = engine::ComputeCameraTerms(cam, v, {theta, phi});
    const SpecCamera spec(n, s, o, theta, phi, cam.distance, cam.fov_y_deg, cam.width, cam.height);
    for (int corner = 0; corner < 8; ++corner) {
      const std::array<double, 3> p{box[corner & 1][0], box[(corner >> 1) & 1][1], box[(corner >> 2) & 1][2]};
      const auto got = ProjectToImage(terms, cam.width, cam.height, p);
      ASSERT_TRUE(got.has_value()) << theta << " " << phi << " corner " << corner;
      const auto want = spec.Pixel(p);
      EXPECT_NEAR((*got)[0], want[0], 1e-4) << theta << " " << phi << " corner " << corner;
      EXPECT_NEAR((*got)[1], want[1], 1e-4) << theta << " " << phi << " corner " << corner;
    }
  }
  // Behind the eye: no pixel.
  const engine::CameraTerms t = engine::ComputeCameraTerms(cam, v, {0.0, 0.0});
  EXPECT_FALSE(ProjectToImage(t, 320, 200, {t.eye[0], t.eye[1], t.eye[2] + 1.0}).has_value());
}

TEST(Annotation, OutlineCornersLandWhereTheProjectionSays) {
  // theta = phi = 0: the box's front face (z = zmax) is an axis-aligned
  // rectangle; its corners are drawn at the pixels §2 gives them.
  const std::array<int, 3> n{9, 7, 5};
  const std::array<double, 3> s{1.0, 1.0, 1.0}, o{2.0, -1.0, 5.0};
  const int w = 320, h = 240;
  const SpecCamera spec(n, s, o, 0.0, 0.0, 5.0, 30.0, w, h);
  ViewAnnotation a;
  a.camera = spec.Terms(30.0);
  a.box = Box(n, s, o);
  a.triad = false;
  const engine::Image im = AnnotateView(Black(w, h), a);
  ASSERT_EQ(im.width, w);
  ASSERT_EQ(im.height, h);
  const double z = o[2] + (n[2] - 1) * s[2];
  const double x0 = o[0], x1 = o[0] + (n[0] - 1) * s[0], y0 = o[1], y1 = o[1] + (n[1] - 1) * s[1];
  const auto tl = spec.Pixel({x0, y1, z}), br = spec.Pixel({x1, y0, z});
  ASSERT_LT(tl[0] + 20, br[0]);
  ASSERT_LT(tl[1] + 20, br[1]);
  for (const auto& [p, out] : {std::pair{tl, std::array<int, 2>{-1, -1}}, std::pair{br, std::array<int, 2>{1, 1}},
                               std::pair{spec.Pixel({x1, y1, z}), std::array<int, 2>{1, -1}},
                               std::pair{spec.Pixel({x0, y0, z}), std::array<int, 2>{-1, 1}}}) {
    const int x = static_cast<int>(std::floor(p[0])), y = static_cast<int>(std::floor(p[1]));
    EXPECT_TRUE(Bright(PixelAt(im, x, y))) << "corner " << p[0] << ", " << p[1];
    // Along both edges from the corner (inward), and nothing 4 px outside it.
    EXPECT_TRUE(Bright(PixelAt(im, x - 6 * out[0], y))) << "edge from " << p[0] << ", " << p[1];
    EXPECT_TRUE(Bright(PixelAt(im, x, y - 6 * out[1]))) << "edge from " << p[0] << ", " << p[1];
    EXPECT_TRUE(Dark(PixelAt(im, x + 4 * out[0], y + 4 * out[1]))) << "outside " << p[0] << ", " << p[1];
  }
  // The front face's inside is not drawn on, but for the dashed (hidden)
  // back edges, which are dimmer than the front ones.
  const auto centre = spec.Pixel({0.5 * (x0 + x1), 0.5 * (y0 + y1), z});
  EXPECT_TRUE(Dark(PixelAt(im, static_cast<int>(centre[0]), static_cast<int>(centre[1]))));
  const auto back = spec.Pixel({x0, 0.5 * (y0 + y1), o[2]});
  int back_ink = 0;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -8; dy <= 8; ++dy) {
      const Rgb c = PixelAt(im, static_cast<int>(back[0]) + dx, static_cast<int>(back[1]) + dy);
      back_ink += !Dark(c);
      EXPECT_LT(c[0], 200) << "a hidden edge drawn as a visible one";
    }
  }
  EXPECT_GT(back_ink, 0) << "no dashed back edge";
  // Without a camera nothing is drawn.
  ViewAnnotation none;
  EXPECT_EQ(AnnotateView(Black(w, h), none).rgba, Black(w, h).rgba);
}

TEST(Annotation, TriadXAxisIsRedAndPointsRightAtThetaZero) {
  const int w = 256, h = 256;
  const SpecCamera spec({9, 9, 9}, {1, 1, 1}, {0, 0, 0}, 0.0, 0.0, 4.0, 30.0, w, h);
  ViewAnnotation a;
  a.camera = spec.Terms(30.0);
  const AnnotationLayout l = LayOutAnnotation(w, h, a);
  ASSERT_GT(l.triad_length, 10);
  const engine::Image im = AnnotateView(Black(w, h), a);
  const int ox = static_cast<int>(l.triad_x), oy = static_cast<int>(l.triad_y);
  const int half = static_cast<int>(l.triad_length / 2);
  auto red = [](const Rgb& c) { return c[0] > 180 && c[1] < 90 && c[2] < 90; };
  auto green = [](const Rgb& c) { return c[1] > 160 && c[0] < 120 && c[2] < 120; };
  EXPECT_TRUE(red(PixelAt(im, ox + half, oy))) << "x axis to the right";
  EXPECT_FALSE(red(PixelAt(im, ox - half, oy))) << "x axis to the left";
  EXPECT_TRUE(green(PixelAt(im, ox, oy - half))) << "y axis up";
  EXPECT_FALSE(green(PixelAt(im, ox, oy + half))) << "y axis down";
  // theta = 90 degrees: the eye on +x, right = -z: x points at the viewer,
  // z to the left.
  const SpecCamera side({9, 9, 9}, {1, 1, 1}, {0, 0, 0}, kPi / 2, 0.0, 4.0, 30.0, w, h);
  a.camera = side.Terms(30.0);
  const engine::Image turned = AnnotateView(Black(w, h), a);
  auto blue = [](const Rgb& c) { return c[2] > 180 && c[0] < 120; };
  EXPECT_TRUE(blue(PixelAt(turned, ox - half, oy))) << "z axis to the left";
  EXPECT_FALSE(red(PixelAt(turned, ox + half, oy)));
}

TEST(Annotation, ColourBarEndsAreTheTfColoursAtTheRangeEnds) {
  engine::TransferFunctionSpec spec;
  spec.points = {{0.0, {0.2, 0.4, 0.8, 0.0}}, {0.5, {0.1, 0.9, 0.1, 0.3}}, {1.0, {1.0, 0.6, 0.2, 0.8}}};
  auto tf = engine::BuildTransferFunction(spec);
  ASSERT_TRUE(tf.ok());
  ViewAnnotation a;
  a.bar.table = tf->table;
  a.bar.range = std::make_pair(10.0, 250.0);
  for (const auto& [w, h] : {std::pair{256, 256}, std::pair{640, 400}, std::pair{1600, 1200}}) {
    const AnnotationLayout l = LayOutAnnotation(w, h, a);
    ASSERT_GT(l.bar.width, 20) << w;
    const engine::Image im = AnnotateView(Black(w, h), a);
    const int y = l.bar.y + l.bar.height / 2;
    EXPECT_EQ(PixelAt(im, l.bar.x, y), (Rgb{51, 102, 204})) << w;  // round(255 * (0.2, 0.4, 0.8))
    EXPECT_EQ(PixelAt(im, l.bar.x + l.bar.width - 1, y), (Rgb{255, 153, 51})) << w;
    EXPECT_EQ(PixelAt(im, l.bar.x, y), TfColour(tf->table, 0.0));
    EXPECT_EQ(PixelAt(im, l.bar.x + l.bar.width / 2, y), TfColour(tf->table, (l.bar.width / 2) / (l.bar.width - 1.0)));
    // Tick labels under the bar, the opacity curve over it (rising to 0.8
    // at the high end: ink above the bar's right end, none over its left).
    int labels = 0;
    for (int yy = l.bar.y + l.bar.height + 2; yy < l.bar_panel.y + l.bar_panel.height; ++yy)
      for (int x = l.bar_panel.x; x < l.bar_panel.x + l.bar_panel.width; ++x) labels += Bright(PixelAt(im, x, yy));
    EXPECT_GT(labels, 10) << w;
    EXPECT_FALSE(Dark(PixelAt(im, l.bar.x + l.bar.width - 2, l.bar.y - 3))) << w;
    EXPECT_TRUE(Dark(PixelAt(im, l.bar.x + 2, l.bar.y - static_cast<int>(4 * l.k)))) << w;
  }
}

TEST(Annotation, TitleIsInkedAndWhatDoesNotFitIsLeftOut) {
  ViewAnnotation a;
  a.title = "ironprot.nrrd \u00b7 step 3 \u00b7 \u03b8 30.0\u00b0 \u03c6 20.0\u00b0 \u00b7 mi 3.1234 bits";
  a.bar.table = {{0, 0, 0, 0}, {1, 1, 1, 1}};
  a.camera = SpecCamera({9, 9, 9}, {1, 1, 1}, {0, 0, 0}, 0.3, 0.2, 4.0, 30.0, 320, 200).Terms(30.0);
  const AnnotationLayout l = LayOutAnnotation(320, 200, a);
  ASSERT_GT(l.title.height, 8);
  const engine::Image im = AnnotateView(Black(320, 200), a);
  int inked = 0;
  for (int y = l.title.y; y < l.title.y + l.title.height; ++y)
    for (int x = 0; x < 320; ++x) inked += Bright(PixelAt(im, x, y));
  EXPECT_GT(inked, 50) << "no title";
  // A 60 x 40 picture keeps only the outline: no title, triad or bar.
  const AnnotationLayout small = LayOutAnnotation(60, 40, a);
  EXPECT_EQ(small.title.width, 0);
  EXPECT_EQ(small.bar.width, 0);
  EXPECT_EQ(small.triad_length, 0);
  a.camera.reset();
  EXPECT_EQ(AnnotateView(Black(60, 40), a).rgba, Black(60, 40).rgba);
  // Determinism.
  EXPECT_EQ(AnnotateView(Black(320, 200), a).rgba, AnnotateView(Black(320, 200), a).rgba);
}

TEST(Figures, DeterministicAndUnicodeText) {
  SphereMapStyle ms;
  ms.title = "ironprot.nrrd \u00b7 step 3 \u00b7 256\u00d7256 \u00b7 miller-madow";
  const auto views = Fibonacci(500, true);
  const std::vector<MapMarker> marks = {RoleMarker(MarkerRole::kBestOfMap, 0.2, 0.1)};
  const std::vector<std::pair<double, double>> path = {{0, 0}, {0.1, 0.05}, {0.2, 0.1}};
  EXPECT_EQ(DrawSphereMap(views, marks, path, ms).rgba, DrawSphereMap(views, marks, path, ms).rgba);
  PlotStyle ps;
  ps.title = "MI over time \u00b7 \u03b8 \u03c6 \u00b2";
  const std::vector<PlotSeries> s = {Series({0, 1, 2}, {1, 2, 1.5}, "best MI")};
  EXPECT_EQ(DrawLinePlot(s, ps).rgba, DrawLinePlot(s, ps).rgba);
  // Greek letters are drawn as glyphs, not as empty boxes of one shape.
  PlotStyle a = ps, b = ps;
  a.title = "\u03b8";
  b.title = "\u03c6";
  EXPECT_NE(DrawLinePlot(s, a).rgba, DrawLinePlot(s, b).rgba);
}

// Sample pictures for a person to look at (not a check).
// Every kind of figure, written as PNG and read back at its documented size
// (into $VOPT_PLOT_SAMPLES to keep them for a look, else a temporary folder).
TEST(Figures, WriteSamples) {
  const char* dir = std::getenv("VOPT_PLOT_SAMPLES");
  const bool keep = dir != nullptr && *dir != '\0';
  const std::string d = keep ? std::string(dir)
                             : (std::filesystem::temp_directory_path() /
                                ("vopt_plot_samples_" + std::to_string(::getpid())))
                                   .string();
  std::filesystem::create_directories(d);
  const auto views = Fibonacci(1296, true);
  std::vector<std::pair<double, double>> path;
  for (int i = 0; i <= 24; ++i) path.emplace_back(2.6 + 0.05 * i + 0.1 * std::sin(i), -0.6 + 0.05 * i);
  path.emplace_back(-2.9, 0.55);
  SphereMapStyle ms;
  ms.title = "ironprot.nrrd \u00b7 step 3 \u00b7 256\u00d7256 \u00b7 miller-madow";
  const std::vector<MapMarker> marks = {
      RoleMarker(MarkerRole::kBestOfMap, Deg(45), 0.0), RoleMarker(MarkerRole::kMedian, Deg(-20), Deg(50)),
      RoleMarker(MarkerRole::kWorst, Deg(0), Deg(-88)), RoleMarker(MarkerRole::kSearchAnswer, -2.9, 0.55)};
  ASSERT_TRUE(engine::WritePng(d + "/sphere_map.png", DrawSphereMap(views, marks, path, ms)).ok());
  auto nan_views = GridViews();
  for (size_t i = 0; i < 60; ++i) nan_views[i].value = kNaN;
  SphereMapStyle small = ms;
  small.scale = 1;
  ASSERT_TRUE(engine::WritePng(d + "/sphere_map_scale1.png", DrawSphereMap(nan_views, marks, {}, small)).ok());
  PlotStyle ps;
  ps.title = "ironprot.nrrd \u00b7 best-view MI over time \u00b7 256\u00d7256 \u00b7 miller-madow";
  ps.x_label = "timestep";
  ps.y_label = "MI (bits)";
  ASSERT_TRUE(engine::WritePng(d + "/mi_over_time.png",
                               DrawLinePlot({Series({0, 1, 2, 3, 4, 5, 6, 7, 8, 9},
                                                    {2.31, 2.35, 2.42, 2.40, 2.51, 2.62, 2.58, 2.71, 2.69, 2.75},
                                                    "best MI")},
                                            ps))
                  .ok());
  PlotStyle ls;
  ls.log_x = ls.log_y = true;
  ls.title = "MI error against time";
  ls.x_label = "best-view query time (ms, mean over volumes)";
  ls.y_label = "MI error (fraction of range)";
  std::vector<PlotSeries> knobs;
  const char* names[] = {"value_bins", "colour_levels", "step_factor", "image size", "presets"};
  for (int k = 0; k < 5; ++k) {
    PlotSeries s = Series({}, {}, names[k], k);
    for (int i = 0; i < 5; ++i) {
      s.x.push_back(3.0 * std::pow(2.2, i + 0.3 * k));
      s.y.push_back(0.2 * std::pow(0.45, i) * (1 + 0.3 * k));
    }
    knobs.push_back(s);
  }
  knobs.push_back({"defaults", {12.0}, {0.01}, {0, 0, 0}});
  ASSERT_TRUE(engine::WritePng(d + "/log_plot.png", DrawLinePlot(knobs, ls)).ok());
  PlotStyle bs;
  bs.title = "bent tube (bent-tube) \u00b7 best-view MI over time \u00b7 128\u00d7128 \u00b7 miller-madow";
  bs.x_label = "timestep (simulation step)";
  bs.y_label = "MI (bits)";
  PlotSeries steps = Series({}, {}, "best-view MI", 1);
  for (int i = 1; i <= 8; ++i) {
    steps.x.push_back(40.0 * i);
    steps.y.push_back(0.8 + 0.3 * std::sin(0.7 * i));
  }
  ASSERT_TRUE(engine::WritePng(d + "/bent_tube_mi.png", DrawLinePlot({steps}, bs)).ok());
  PlotStyle flat;
  flat.title = "one point and a constant series";
  flat.x_label = "timestep";
  flat.y_label = "MI (bits)";
  ASSERT_TRUE(engine::WritePng(d + "/degenerate.png", DrawLinePlot({Series({3}, {2.5}, "one point", 0),
                                                                     Series({0, 1, 2, 3}, {2.5, 2.5, 2.5, 2.5},
                                                                            "constant", 1)},
                                                                    flat))
                  .ok());
  const std::pair<const char*, std::pair<int, int>> sizes[] = {
      {"sphere_map.png", {1440, 800}},   {"sphere_map_scale1.png", {720, 400}}, {"mi_over_time.png", {1440, 880}},
      {"log_plot.png", {1440, 880}},     {"bent_tube_mi.png", {1440, 880}},     {"degenerate.png", {1440, 880}}};
  for (const auto& [name, wh] : sizes) {
    auto img = engine::ReadPng(d + "/" + name);
    ASSERT_TRUE(img.ok()) << name << ": " << img.status().ToString();
    EXPECT_EQ(img->width, wh.first) << name;
    EXPECT_EQ(img->height, wh.second) << name;
  }
  if (!keep) std::filesystem::remove_all(d);
}

}  // namespace
}  // namespace vopt::plot
