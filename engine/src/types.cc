#include "vopt/engine/types.h"

#include <cmath>
#include <numbers>

namespace vopt::engine {

const char* ToString(CountMode m) { return m == CountMode::kAll ? "all" : "visible"; }
const char* ToString(ColourMode m) { return m == ColourMode::kSample ? "sample" : "composite"; }
const char* ToString(Estimator m) {
  return m == Estimator::kPlugin ? "plugin" : m == Estimator::kAuto ? "auto" : "miller-madow";
}
const char* ToString(NanPolicy m) { return m == NanPolicy::kEmpty ? "empty" : "reject"; }
const char* ToString(Sampling m) { return m == Sampling::kFast ? "fast" : "exact"; }
const char* ToString(Objective m) { return m == Objective::kMinimize ? "minimize" : "maximize"; }
const char* ToString(Binning m) { return m == Binning::kLinear ? "linear" : "nearest"; }
const char* ToString(SampleOffset m) { return m == SampleOffset::kR2 ? "r2" : "centre"; }
const char* ToString(ViewMetric m) {
  switch (m) {
    case ViewMetric::kDataColourMi: return "data_colour_mi";
    case ViewMetric::kViewpointEntropy: return "viewpoint_entropy";
    case ViewMetric::kDepthEntropy: return "depth_entropy";
    case ViewMetric::kDataEntropy: return "data_entropy";
    case ViewMetric::kDds: return "dds";
    case ViewMetric::kVmi: return "vmi";
  }
  return "?";
}

Estimator EffectiveEstimator(const MetricOptions& m) {
  if (m.estimator != Estimator::kAuto) return m.estimator;
  return m.binning == Binning::kLinear ? Estimator::kPlugin : Estimator::kMillerMadow;
}

TransferFunctionSpec DefaultTransferFunctionSpec() {
  TransferFunctionSpec s;
  s.table_size = 256;
  s.density = 1.0;
  s.points = {{0.00, {0.0, 0.0, 0.0, 0.0}},  {0.15, {0.1, 0.1, 0.6, 0.0}},
              {0.30, {0.1, 0.4, 1.0, 0.02}}, {0.55, {0.1, 0.9, 0.3, 0.08}},
              {0.75, {1.0, 0.8, 0.1, 0.25}}, {1.00, {1.0, 0.1, 0.1, 0.6}}};
  return s;
}

Pose CanonicalPose(Pose p) {
  constexpr double kPi = std::numbers::pi;
  if (!std::isfinite(p.theta) || !std::isfinite(p.phi)) return p;
  // phi into [-pi, pi), then fold |phi| > pi/2 over the pole.
  double phi = std::remainder(p.phi, 2.0 * kPi);  // [-pi, pi]
  double theta = p.theta;
  if (phi > kPi / 2) {
    phi = kPi - phi;
    theta += kPi;
  } else if (phi < -kPi / 2) {
    phi = -kPi - phi;
    theta += kPi;
  }
  theta = theta - 2.0 * kPi * std::floor((theta + kPi) / (2.0 * kPi));  // [-pi, pi)
  if (theta >= kPi) theta -= 2.0 * kPi;
  if (theta < -kPi) theta = -kPi;
  return {theta, phi};
}

double GreatCircleAngle(Pose a, Pose b) {
  const double ax = std::cos(a.phi) * std::sin(a.theta), ay = std::sin(a.phi),
               az = std::cos(a.phi) * std::cos(a.theta);
  const double bx = std::cos(b.phi) * std::sin(b.theta), by = std::sin(b.phi),
               bz = std::cos(b.phi) * std::cos(b.theta);
  // atan2 of |a x b| and a.b is accurate for tiny and near-pi angles alike.
  const double cx = ay * bz - az * by, cy = az * bx - ax * bz, cz = ax * by - ay * bx;
  return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz);
}

}  // namespace vopt::engine
