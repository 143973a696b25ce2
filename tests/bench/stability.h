// The stability measures (tests/bench/stability_bench.cc, and the stress
// test tests/stress/stability_test.cc): how much of the metric's answer is
// the sampling grid's rather than the data's.
//  - Axis spike: at each of the six axis views, its MI minus the mean of 8
//    views on a ring of great-circle radius 1 deg around it, as a fraction
//    of the sphere map's range (AxisProbe, Spikes).
//  - Roughness: the MI change under moves of 0.1 and 0.5 deg in 8
//    directions about a view (JitterProbe, RoughnessAt).
// Poses are built from view directions (docs/spec.md §2: the eye lies at
// c + d R (cos phi sin theta, sin phi, cos phi cos theta)).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include "vopt/engine/types.h"
#include "vopt/engine/view_sets.h"

namespace vopt::bench {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

using Vec3 = std::array<double, 3>;

// The unit view direction (centre to eye) of a pose.
inline Vec3 DirectionOf(engine::Pose p) {
  return {std::cos(p.phi) * std::sin(p.theta), std::sin(p.phi), std::cos(p.phi) * std::cos(p.theta)};
}

// The canonical pose looking along unit direction d (theta = 0 at the poles).
inline engine::Pose PoseOf(const Vec3& d) {
  const double y = std::clamp(d[1], -1.0, 1.0);
  const double h = std::hypot(d[0], d[2]);
  return engine::CanonicalPose({h > 1e-15 ? std::atan2(d[0], d[2]) : 0.0, std::asin(y)});
}

// n poses at great-circle angle radius_deg from p, in n evenly spaced
// directions, the first along the camera's right vector (increasing theta).
inline std::vector<engine::Pose> Ring(engine::Pose p, double radius_deg, int n = 8) {
  const Vec3 d = DirectionOf(p);
  const Vec3 e1 = {std::cos(p.theta), 0.0, -std::sin(p.theta)};  // right, perpendicular to d
  const Vec3 e2 = {d[1] * e1[2] - d[2] * e1[1], d[2] * e1[0] - d[0] * e1[2], d[0] * e1[1] - d[1] * e1[0]};
  const double r = radius_deg * kDeg;
  std::vector<engine::Pose> out;
  for (int k = 0; k < n; ++k) {
    const double b = 2 * kPi * k / n;
    Vec3 q;
    for (int a = 0; a < 3; ++a) q[a] = std::cos(r) * d[a] + std::sin(r) * (std::cos(b) * e1[a] + std::sin(b) * e2[a]);
    out.push_back(PoseOf(q));
  }
  return out;
}

// The six axis views: +z, +x, -z, -x (the equator), +y, -y.
inline std::vector<engine::Pose> AxisViews() {
  return {{0, 0}, {kPi / 2, 0}, {-kPi, 0}, {-kPi / 2, 0}, {0, kPi / 2}, {0, -kPi / 2}};
}

constexpr int kRingViews = 8;
constexpr double kSpikeRingDeg = 1.0;

// For each axis view: itself, then its 8 ring views (9 poses per axis).
inline std::vector<engine::Pose> AxisProbe(const std::vector<engine::Pose>& axes = AxisViews()) {
  std::vector<engine::Pose> out;
  for (const engine::Pose& a : axes) {
    out.push_back(a);
    const auto ring = Ring(a, kSpikeRingDeg, kRingViews);
    out.insert(out.end(), ring.begin(), ring.end());
  }
  return out;
}

// Max minus min (0 when empty).
inline double RangeOf(std::span<const double> mi) {
  if (mi.empty()) return 0.0;
  const auto [lo, hi] = std::minmax_element(mi.begin(), mi.end());
  return *hi - *lo;
}

// The spike of each axis of an AxisProbe's MI values (9 per axis), as a
// fraction of `range` (signed: positive when the axis view stands above its
// ring).
inline std::vector<double> Spikes(std::span<const double> probe_mi, double range) {
  std::vector<double> out;
  for (size_t a = 0; a + kRingViews < probe_mi.size(); a += kRingViews + 1) {
    double ring = 0.0;
    for (int k = 1; k <= kRingViews; ++k) ring += probe_mi[a + k] / kRingViews;
    out.push_back(range > 0 ? (probe_mi[a] - ring) / range : 0.0);
  }
  return out;
}

// The 8 views at each of the radii (degrees) around p, radius by radius.
inline std::vector<engine::Pose> JitterProbe(engine::Pose p, std::span<const double> radii_deg) {
  std::vector<engine::Pose> out;
  for (double r : radii_deg) {
    const auto ring = Ring(p, r, kRingViews);
    out.insert(out.end(), ring.begin(), ring.end());
  }
  return out;
}

struct Roughness {
  double mean_abs = 0.0;  // mean |MI(moved) - MI(centre)| / range
  double max_drop = 0.0;  // max (MI(centre) - MI(moved)) / range; < 0 when every move gains
};

// Per radius of a JitterProbe: the changes of its 8 views' MI from centre_mi.
inline std::vector<Roughness> RoughnessAt(double centre_mi, std::span<const double> probe_mi, double range) {
  std::vector<Roughness> out;
  for (size_t r = 0; r + kRingViews <= probe_mi.size(); r += kRingViews) {
    Roughness x{0.0, -INFINITY};
    for (int k = 0; k < kRingViews; ++k) {
      const double d = range > 0 ? (probe_mi[r + k] - centre_mi) / range : 0.0;
      x.mean_abs += std::abs(d) / kRingViews;
      x.max_drop = std::max(x.max_drop, -d);
    }
    out.push_back(x);
  }
  return out;
}

}  // namespace vopt::bench
