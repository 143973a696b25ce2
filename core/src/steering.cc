#include "vopt/core/steering.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace vopt::core {

using engine::Pose;
using engine::Status;
using engine::StatusOr;
using engine::ViewResult;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
// The local refinement's budget and first step.
constexpr int kLocalEvals = 40;
constexpr double kLocalStepDeg = 10.0;
// How far the previous pose's basin is looked for among the global search's views.
constexpr double kNeighbourDeg = 45.0;

std::array<double, 3> Direction(Pose p) {
  return {std::cos(p.phi) * std::sin(p.theta), std::sin(p.phi), std::cos(p.phi) * std::cos(p.theta)};
}

Pose FromDirection(const std::array<double, 3>& d) {
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return engine::CanonicalPose({std::atan2(d[0], d[2]), std::asin(std::clamp(d[1] / n, -1.0, 1.0))});
}

std::string Percent(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f%%", 100.0 * v);
  return b;
}

std::string Bits(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%+.4f bits", v);
  return b;
}

}  // namespace

Pose Slerp(Pose a, Pose b, double t) {
  const auto u = Direction(a), v = Direction(b);
  const double omega = engine::GreatCircleAngle(a, b);
  if (omega < 1e-12) return engine::CanonicalPose(a);
  const double s = std::sin(omega);
  if (s < 1e-9) {  // antipodal: any great circle; turn about the vertical through a
    const Pose mid = engine::CanonicalPose({a.theta + std::numbers::pi / 2, 0.0});
    return t <= 0.5 ? Slerp(a, mid, 2 * t) : Slerp(mid, b, 2 * t - 1);
  }
  const double wa = std::sin((1 - t) * omega) / s, wb = std::sin(t * omega) / s;
  return FromDirection({wa * u[0] + wb * v[0], wa * u[1] + wb * v[1], wa * u[2] + wb * v[2]});
}

std::vector<Pose> GreatCirclePath(Pose a, Pose b, int n) {
  std::vector<Pose> out;
  for (int i = 1; i <= n; ++i) out.push_back(Slerp(a, b, static_cast<double>(i) / (n + 1)));
  return out;
}

StatusOr<SteeringAnswer> SteerBestView(const engine::BatchEvaluator& evaluate,
                                       const engine::OptimiserOptions& options,
                                       const std::optional<Pose>& previous, const SteeringOptions& steering,
                                       const std::optional<engine::ReferenceOptions>& reference,
                                       const engine::BatchEvaluator& scan_evaluate) {
  SteeringAnswer out;
  const bool maximise = options.objective == engine::Objective::kMaximize;
  // gain(a, b): how much better a is than b under the objective.
  auto gain = [maximise](double a, double b) { return maximise ? a - b : b - a; };

  if (!previous) {
    VOPT_ASSIGN_OR_RETURN(out.global, engine::AnswerBestView(evaluate, options, reference, scan_evaluate));
    out.chosen = out.global.search.best;
    out.pose = out.global.search.pose;
    out.evaluations = out.global.search.evaluations;
    out.move.global_bits = out.move.local_bits = out.chosen.mi.mi_bits;
    out.move.reason = "no previous pose: the global best";
    return out;
  }

  // 1. The global search, as without a previous pose.
  VOPT_ASSIGN_OR_RETURN(out.global, engine::AnswerBestView(evaluate, options, reference, scan_evaluate));
  const engine::BestViewResult& far = out.global.search;

  // 2. The previous pose's basin: its best view near the previous pose (the
  // previous pose itself, or a view of the global search within
  // kNeighbourDeg of it: the field may have moved), refined by Nelder-Mead.
  VOPT_ASSIGN_OR_RETURN(auto at_previous, evaluate(std::span<const Pose>(&*previous, 1)));
  if (at_previous.size() != 1) return engine::Internal("steering: the evaluator returned no view for the previous pose");
  ViewResult start = at_previous[0];
  // A scan at another image size (start_of_view -2) measures another metric.
  auto comparable = [&](size_t i) { return i >= far.start_of_view.size() || far.start_of_view[i] != -2; };
  for (size_t i = 0; i < far.views.size(); ++i) {
    const ViewResult& v = far.views[i];
    if (comparable(i) && engine::GreatCircleAngle(*previous, v.pose) * kDeg <= kNeighbourDeg &&
        gain(v.mi.mi_bits, start.mi.mi_bits) > 0) {
      start = v;
    }
  }
  engine::OptimiserOptions local = options;
  local.coarse_views = 0;
  local.starts = 0;
  local.seeds = {start.pose};
  local.max_evals = std::min(options.max_evals, kLocalEvals);
  local.initial_step_deg = kLocalStepDeg;
  local.plane_views = 0;  // one plain Nelder-Mead run: none of the global search's additions
  local.evals_per_start = 0;
  local.prune_rounds = 0;
  local.polish_evals = 0;
  local.scan_width = local.scan_height = 0;
  VOPT_ASSIGN_OR_RETURN(engine::BestViewResult near, engine::FindBestView(evaluate, local));
  out.evaluations = far.evaluations + 1 + near.evaluations;

  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& v : near.views) {
    lo = std::min(lo, v.mi.mi_bits);
    hi = std::max(hi, v.mi.mi_bits);
  }
  for (size_t i = 0; i < far.views.size(); ++i) {
    if (!comparable(i)) continue;
    lo = std::min(lo, far.views[i].mi.mi_bits);
    hi = std::max(hi, far.views[i].mi.mi_bits);
  }
  const double range = hi > lo ? hi - lo : 0.0;
  SteeringMove& m = out.move;
  m.warm = true;
  m.previous = engine::CanonicalPose(*previous);
  m.local_bits = near.best.mi.mi_bits;
  m.global_bits = far.best.mi.mi_bits;
  m.range_bits = range;

  // 3. Among the basin's views within the noise of its best, the one
  // nearest the previous pose (a quarter of the margin is taken as noise).
  const double noise = 0.25 * steering.switch_margin * range;
  ViewResult kept = near.best;
  double kept_angle = engine::GreatCircleAngle(*previous, kept.pose);
  for (const auto& v : near.views) {
    if (gain(near.best.mi.mi_bits, v.mi.mi_bits) > noise) continue;
    const double a = engine::GreatCircleAngle(*previous, v.pose);
    if (a < kept_angle) {
      kept = v;
      kept_angle = a;
    }
  }

  const double g = gain(far.best.mi.mi_bits, kept.mi.mi_bits);
  const bool other_basin = engine::GreatCircleAngle(far.best.pose, kept.pose) * kDeg > kSameBasinDeg;
  const double fraction = range > 0 ? g / range : 0.0;
  if (g > steering.switch_margin * range && g > 0) {
    out.chosen = far.best;
    m.switched_basin = other_basin;
    m.reason = other_basin ? "switched basin: the global best is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range) over the current one, above the margin " +
                                 Percent(steering.switch_margin)
                           : "refined in the current basin";
  } else {
    out.chosen = kept;
    m.reason = other_basin ? "kept basin: the best other is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range), within the margin " + Percent(steering.switch_margin)
                           : "kept basin: it holds the global best";
  }

  // 4. The turn limit: stop short on the great circle and measure there.
  const double angle = engine::GreatCircleAngle(*previous, out.chosen.pose) * kDeg;
  if (steering.max_turn_deg > 0 && angle > steering.max_turn_deg) {
    const Pose held = Slerp(*previous, out.chosen.pose, steering.max_turn_deg / angle);
    VOPT_ASSIGN_OR_RETURN(auto views, evaluate(std::span<const Pose>(&held, 1)));
    if (views.size() != 1) return engine::Internal("steering: the evaluator returned no view for the held pose");
    out.chosen = views[0];
    ++out.evaluations;
    m.turn_limited = true;
    char b[96];
    std::snprintf(b, sizeof b, "; turn held to %.1f deg of %.1f", steering.max_turn_deg, angle);
    m.reason += b;
  }
  out.pose = engine::CanonicalPose(out.chosen.pose);
  if (out.global.reference) {  // the regret of the pose returned, not of the global search's
    out.global.regret = engine::ComputeRegret(*out.global.reference, out.pose, out.chosen.mi.mi_bits, options.objective);
  }
  m.moved_deg = engine::GreatCircleAngle(*previous, out.pose) * kDeg;
  m.path = GreatCirclePath(*previous, out.pose, steering.path_points);
  return out;
}

}  // namespace vopt::core
