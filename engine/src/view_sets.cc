#include "vopt/engine/view_sets.h"

#include <array>
#include <cmath>
#include <numbers>

namespace vopt::engine {

std::vector<Pose> GridViews(int n_theta, int n_phi) {
  constexpr double kPi = std::numbers::pi;
  std::vector<Pose> v;
  if (n_theta < 1 || n_phi < 1) return v;
  v.reserve(static_cast<size_t>(n_theta) * n_phi);
  for (int b = 0; b < n_phi; ++b) {
    for (int a = 0; a < n_theta; ++a) {
      v.push_back({-kPi + 2.0 * kPi * (a + 0.5) / n_theta, -kPi / 2 + kPi * (b + 0.5) / n_phi});
    }
  }
  return v;
}

std::vector<Pose> FibonacciViews(int n) {
  constexpr double kPi = std::numbers::pi;
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));
  std::vector<Pose> v;
  if (n < 1) return v;
  v.reserve(n);
  for (int i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / n;
    v.push_back(CanonicalPose({golden_angle * i, std::asin(y)}));
  }
  return v;
}

std::vector<Pose> PlaneViews(int n) {
  // A direction already in the set is skipped: the circles meet at the axis
  // views. Compared as unit vectors (the directions GreatCircleAngle takes;
  // a chord under 1e-9 is an angle under 1e-9), so the n^2 checks are dot
  // products, not trigonometry: 3 x 96 views take ~0.1 ms, not 4.
  std::vector<Pose> out;
  std::vector<std::array<double, 3>> dirs;
  auto add = [&](Pose p) {
    const std::array<double, 3> d{std::cos(p.phi) * std::sin(p.theta), std::sin(p.phi),
                                  std::cos(p.phi) * std::cos(p.theta)};
    for (const auto& e : dirs) {
      const double x = d[0] - e[0], y = d[1] - e[1], z = d[2] - e[2];
      if (x * x + y * y + z * z < 1e-18) return;
    }
    dirs.push_back(d);
    out.push_back(CanonicalPose(p));
  };
  for (int k = 0; k < n; ++k) {
    const double a = -std::numbers::pi + 2.0 * std::numbers::pi * k / n;
    add({a, 0.0});
    add({0.0, a});
    add({0.5 * std::numbers::pi, a});
  }
  return out;
}

}  // namespace vopt::engine
