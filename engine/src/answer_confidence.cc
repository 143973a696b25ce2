#include "answer_confidence.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "nelder_mead.h"

namespace vopt::engine::internal {
namespace {

struct Dir {
  double x, y, z;
};

// docs/spec.md §2's view direction (eye from the centre) and back.
Dir DirOf(Pose p) {
  return {std::cos(p.phi) * std::sin(p.theta), std::sin(p.phi), std::cos(p.phi) * std::cos(p.theta)};
}

Pose PoseOf(Dir d) { return CanonicalPose({std::atan2(d.x, d.z), std::asin(std::clamp(d.y, -1.0, 1.0))}); }

Dir Rotate(Dir v, Dir t, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x + s * t.x, c * v.y + s * t.y, c * v.z + s * t.z};
}

}  // namespace

double BasinSeparation(const OptimiserOptions& o) {
  if (o.basin_sep_deg > 0.0) return o.basin_sep_deg * kDeg;
  if (o.coarse_views > 0) return 1.5 * std::sqrt(4.0 * std::numbers::pi / o.coarse_views);
  return 15.0 * kDeg;
}

std::vector<Pose> NoiseProbes(Pose answer) {
  const Dir v = DirOf(answer);
  // Unit tangents: along increasing theta and along increasing phi.
  const Dir east{std::cos(answer.theta), 0.0, -std::sin(answer.theta)};
  const Dir north{-std::sin(answer.phi) * std::sin(answer.theta), std::cos(answer.phi),
                  -std::sin(answer.phi) * std::cos(answer.theta)};
  const double a = kNoiseProbeDeg * kDeg;
  return {PoseOf(Rotate(v, east, a)), PoseOf(Rotate(v, east, -a)), PoseOf(Rotate(v, north, a)),
          PoseOf(Rotate(v, north, -a))};
}

Status MeasureConfidence(const BatchEvaluator& evaluate, const OptimiserOptions& o, BestViewResult* out) {
  const std::vector<Pose> probes = NoiseProbes(out->pose);
  VOPT_ASSIGN_OR_RETURN(auto rs, evaluate(probes));
  if (rs.size() != probes.size()) {
    return Internal("evaluator returned " + std::to_string(rs.size()) + " views for " +
                    std::to_string(probes.size()) + " noise probes");
  }
  const double answer = out->best.mi.mi_bits;
  out->noise_bits = 0.0;
  for (const ViewResult& r : rs) out->noise_bits = std::max(out->noise_bits, std::abs(r.mi.mi_bits - answer));
  out->noise_evaluations = static_cast<int>(rs.size());
  ++out->batches;
  const double sign = o.objective == Objective::kMaximize ? 1.0 : -1.0;
  const double sep = BasinSeparation(o);
  out->margin_bits.reset();
  for (size_t i = 0; i < out->views.size(); ++i) {
    if (out->start_of_view[i] == -2 || GreatCircleAngle(out->views[i].pose, out->pose) < sep) continue;
    const double m = sign * (answer - out->views[i].mi.mi_bits);
    if (!out->margin_bits || m < *out->margin_bits) out->margin_bits = m;
  }
  return Status::Ok();
}

}  // namespace vopt::engine::internal
