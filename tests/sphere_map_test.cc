// The MI sphere map image: layout, nearest-view fill, markers and the
// wrap-aware path.
#include "sphere_map.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

namespace vopt::cli {
namespace {

constexpr double kPi = std::numbers::pi;
using Rgb = std::array<uint8_t, 3>;

Rgb PixelAt(const engine::Image& image, int x, int y) {
  const uint8_t* p = &image.rgba[(static_cast<size_t>(y) * image.width + x) * 4];
  return {p[0], p[1], p[2]};
}

double Luminance(const Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// n points spread evenly over the sphere (a Fibonacci lattice).
std::vector<std::pair<double, double>> Fibonacci(int n) {
  std::vector<std::pair<double, double>> out;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / n;
    const double theta = std::remainder(golden * i, 2.0 * kPi);
    out.emplace_back(theta, std::asin(y));
  }
  return out;
}

SphereMapStyle NoBar(int w = 720, int h = 360) {
  SphereMapStyle style;
  style.width = w;
  style.height = h;
  style.colour_bar = false;
  return style;
}

TEST(Viridis, EndsAndMonotoneLightness) {
  EXPECT_EQ(ViridisColour(0.0), (Rgb{68, 1, 84}));
  EXPECT_EQ(ViridisColour(1.0), (Rgb{253, 231, 37}));
  EXPECT_EQ(ViridisColour(-3.0), ViridisColour(0.0));
  EXPECT_EQ(ViridisColour(7.0), ViridisColour(1.0));
  double last = -1.0;
  for (int i = 0; i <= 100; ++i) {
    const double l = Luminance(ViridisColour(i / 100.0));
    EXPECT_GT(l, last) << i;
    last = l;
  }
}

TEST(SphereMap, PixelLayout) {
  EXPECT_EQ(SphereMapPixel(-kPi, kPi / 2, 720, 360), (std::pair<int, int>{0, 0}));
  EXPECT_EQ(SphereMapPixel(kPi - 1e-9, -kPi / 2, 720, 360), (std::pair<int, int>{719, 359}));
  EXPECT_EQ(SphereMapPixel(0.0, 0.0, 720, 360), (std::pair<int, int>{360, 180}));
  EXPECT_EQ(SphereMapPixel(kPi, 0.0, 720, 360).first, 0);  // +pi wraps to -pi
  EXPECT_EQ(SphereMapPixel(3 * kPi, 0.0, 720, 360).first, 0);
}

TEST(SphereMap, SizeWithAndWithoutColourBar) {
  const std::vector<MapPoint> views = {{0, 0, 1}, {1, 0.5, 2}};
  engine::Image with = DrawSphereMap(views, {}, {});
  EXPECT_EQ(with.width, 720);
  EXPECT_EQ(with.height, 360 + kColourBarHeight);
  EXPECT_EQ(with.rgba.size(), size_t{720} * (360 + kColourBarHeight) * 4);
  // The bar runs from the lowest colour at the left to the highest at the right.
  EXPECT_LT(Luminance(PixelAt(with, 10, 365)), Luminance(PixelAt(with, 710, 365)));
  engine::Image without = DrawSphereMap(views, {}, {}, NoBar(100, 50));
  EXPECT_EQ(without.width, 100);
  EXPECT_EQ(without.height, 50);
  for (size_t i = 3; i < without.rgba.size(); i += 4) ASSERT_EQ(without.rgba[i], 255);
}

TEST(SphereMap, CosPhiIsBrightestAtTheEquator) {
  std::vector<MapPoint> views;
  for (auto [theta, phi] : Fibonacci(1296)) views.push_back({theta, phi, std::cos(phi)});
  const engine::Image image = DrawSphereMap(views, {}, {}, NoBar());
  for (int x = 0; x < image.width; x += 37) {
    int best_row = 0;
    double best = -1.0;
    for (int y = 0; y < image.height; ++y) {
      const double l = Luminance(PixelAt(image, x, y));
      if (l > best) {
        best = l;
        best_row = y;
      }
    }
    EXPECT_NEAR(best_row, image.height / 2, image.height / 20) << "column " << x;
    // The poles are the darkest.
    EXPECT_LT(Luminance(PixelAt(image, x, 0)), best - 100);
    EXPECT_LT(Luminance(PixelAt(image, x, image.height - 1)), best - 100);
  }
}

TEST(SphereMap, NearestViewMatchesBruteForce) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<MapPoint> views;
  for (int i = 0; i < 150; ++i) {
    views.push_back({u(rng) * kPi, std::asin(u(rng)), static_cast<double>(i)});
  }
  const int w = 120, h = 60;
  const engine::Image image = DrawSphereMap(views, {}, {}, NoBar(w, h));
  auto dir = [](double theta, double phi) {
    return std::array<double, 3>{std::cos(phi) * std::sin(theta), std::sin(phi),
                                 std::cos(phi) * std::cos(theta)};
  };
  int mismatches = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const auto q = dir(-kPi + (x + 0.5) * 2 * kPi / w, kPi / 2 - (y + 0.5) * kPi / h);
      size_t best = 0;
      double best_dot = -2.0;
      for (size_t i = 0; i < views.size(); ++i) {
        const auto d = dir(views[i].theta, views[i].phi);
        const double dot = d[0] * q[0] + d[1] * q[1] + d[2] * q[2];
        if (dot > best_dot) {
          best_dot = dot;
          best = i;
        }
      }
      const Rgb want = ViridisColour(views[best].value / (views.size() - 1));
      if (PixelAt(image, x, y) != want) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(SphereMap, MarkersPaintTheirColourAtTheirPixel) {
  const std::vector<MapPoint> views = {{0, 0, 0.0}, {2, 0, 1.0}};
  const std::vector<MapMarker> markers = {
      {1.0, 0.5, {255, 0, 0}, kMarkerCircle},
      {-2.0, -0.7, {0, 0, 255}, kMarkerCross},
      {-kPi + 0.001, 1.0, {0, 255, 0}, kMarkerSquare},  // at the left edge: wraps
  };
  const engine::Image image = DrawSphereMap(views, markers, {}, NoBar());
  for (const MapMarker& m : markers) {
    const auto [x, y] = SphereMapPixel(m.theta, m.phi, image.width, image.height);
    EXPECT_EQ(PixelAt(image, x, y), m.colour) << "marker kind " << m.kind;
    EXPECT_EQ(PixelAt(image, x, std::max(0, y - 2)), m.colour) << "marker kind " << m.kind;
  }
  // The square near the left edge spills over to the right edge.
  const auto [sx, sy] = SphereMapPixel(markers[2].theta, markers[2].phi, 720, 360);
  EXPECT_EQ(sx, 0);
  EXPECT_EQ(PixelAt(image, 719, sy), markers[2].colour);
}

TEST(SphereMap, PathWrapsAcrossTheSeam) {
  const std::vector<MapPoint> views = {{0, 0, 1.0}};
  const Rgb white{255, 255, 255};
  // From near +pi to near -pi along the equator: the short way, across the
  // seam, not across the whole image.
  const std::vector<std::pair<double, double>> path = {{3.0, 0.0}, {-3.0, 0.0}};
  const engine::Image image = DrawSphereMap(views, {}, path, NoBar());
  const int row = SphereMapPixel(0.0, 0.0, 720, 360).second;
  int middle_white = 0;
  for (int x = 60; x < 660; ++x) {
    if (PixelAt(image, x, row) == white) ++middle_white;
  }
  EXPECT_EQ(middle_white, 0);
  EXPECT_EQ(PixelAt(image, 0, row), white);
  EXPECT_EQ(PixelAt(image, 719, row), white);
  EXPECT_EQ(PixelAt(image, SphereMapPixel(3.1, 0.0, 720, 360).first, row), white);
  EXPECT_EQ(PixelAt(image, SphereMapPixel(-3.1, 0.0, 720, 360).first, row), white);

  // An ordinary segment is drawn along its length.
  const engine::Image plain = DrawSphereMap(views, {}, {{-1.0, 0.3}, {1.0, 0.3}}, NoBar());
  const int row2 = SphereMapPixel(0.0, 0.3, 720, 360).second;
  for (double t : {-0.9, -0.5, 0.0, 0.5, 0.9}) {
    EXPECT_EQ(PixelAt(plain, SphereMapPixel(t, 0.3, 720, 360).first, row2), white) << t;
  }
}

TEST(SphereMap, EmptyAndNonFinite) {
  const engine::Image empty = DrawSphereMap({}, {}, {}, NoBar(40, 20));
  EXPECT_EQ(PixelAt(empty, 20, 10), (Rgb{40, 40, 40}));
  const std::vector<MapPoint> views = {{0, 0, std::nan("")}, {kPi / 2, 0, 1.0}};
  const engine::Image image = DrawSphereMap(views, {}, {}, {});
  const auto [x, y] = SphereMapPixel(0.0, 0.0, 720, 360);
  EXPECT_EQ(PixelAt(image, x, y), (Rgb{128, 128, 128}));
}

TEST(SphereMap, TimingOf1296ViewsIsReported) {
  std::vector<MapPoint> views;
  for (auto [theta, phi] : Fibonacci(1296)) {
    views.push_back({theta, phi, std::sin(3 * theta) * std::cos(phi)});
  }
  const auto start = std::chrono::steady_clock::now();
  const engine::Image image = DrawSphereMap(views, {}, {}, {});
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(image.width, 720);
  std::printf("DrawSphereMap: 1296 views, 720x360: %.1f ms\n", ms);  // not asserted
}

}  // namespace
}  // namespace vopt::cli
