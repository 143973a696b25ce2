#include "vopt/engine/view_sets.h"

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
  std::vector<Pose> out;
  auto add = [&](Pose p) {
    for (const Pose& q : out) {
      if (GreatCircleAngle(p, q) < 1e-9) return;
    }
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
