#include "vopt/engine/reference.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "vopt/engine/limits.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/view_sets.h"

namespace vopt::engine {

Status ValidateReferenceOptions(const ReferenceOptions& o) {
  if (o.scan_views < 1 || o.scan_views > kMaxReferenceViews) {
    return InvalidArgument("reference scan views " + std::to_string(o.scan_views) + " invalid: must be in [1, " +
                           std::to_string(kMaxReferenceViews) + "]");
  }
  if (o.plane_views < 0 || o.plane_views > 100000 || o.plane_views % 4 != 0) {
    return InvalidArgument("reference plane views " + std::to_string(o.plane_views) +
                           " invalid: must be a multiple of 4 in [0, 100000]");
  }
  if (o.refine_starts < 0) {
    return InvalidArgument("reference refine starts " + std::to_string(o.refine_starts) +
                           " invalid: must be >= 0");
  }
  if (o.refine_starts > 0 && o.refine_max_evals < 3) {
    return InvalidArgument("reference refine max evals " + std::to_string(o.refine_max_evals) +
                           " invalid: must be >= 3 (a simplex)");
  }
  if (!(o.refine_tol_deg > 0.0 && o.refine_tol_deg <= 180.0)) {
    return InvalidArgument("reference refine tol " + std::to_string(o.refine_tol_deg) +
                           " invalid: must be in (0, 180] degrees");
  }
  const bool w = o.setting_width != 0, h = o.setting_height != 0;
  if (w != h || o.setting_width < 0 || o.setting_width > kMaxImageSide || o.setting_height < 0 ||
      o.setting_height > kMaxImageSide) {
    return InvalidArgument("setting reference image " + std::to_string(o.setting_width) + "x" +
                           std::to_string(o.setting_height) + " invalid: both 0 (off) or both in [1, " +
                           std::to_string(kMaxImageSide) + "]");
  }
  if (w && !(o.setting_step_factor > 0.0 && o.setting_step_factor <= 16.0)) {
    return InvalidArgument("setting reference step factor " + NumberText(o.setting_step_factor, 6) +
                           " invalid: must be in (0, 16]");
  }
  return Status::Ok();
}

StatusOr<ReferenceResult> ReferenceScan(const BatchEvaluator& evaluate, const ReferenceOptions& o) {
  VOPT_RETURN_IF_ERROR(ValidateReferenceOptions(o));
  const bool maximise = o.objective == Objective::kMaximize;
  auto better = [&](double a, double b) { return maximise ? a > b : a < b; };
  ReferenceResult out;
  std::vector<Pose> poses = FibonacciViews(o.scan_views);
  for (const Pose& p : PlaneViews(o.plane_views)) poses.push_back(p);
  VOPT_ASSIGN_OR_RETURN(out.scan, evaluate(poses));
  if (out.scan.size() != poses.size()) {
    return Internal("reference scan returned " + std::to_string(out.scan.size()) + " views for " +
                    std::to_string(poses.size()) + " poses");
  }
  out.evaluations = static_cast<int>(out.scan.size());
  out.max_bits = -std::numeric_limits<double>::infinity();
  out.min_bits = std::numeric_limits<double>::infinity();
  size_t best = 0;
  for (size_t i = 0; i < out.scan.size(); ++i) {
    const double b = out.scan[i].mi.mi_bits;
    out.max_bits = std::max(out.max_bits, b);
    out.min_bits = std::min(out.min_bits, b);
    if (better(b, out.scan[best].mi.mi_bits)) best = i;
  }
  out.best = out.scan[best];

  if (o.refine_starts > 0) {
    // Distinct starts: the best scan views, none within 1.5 scan spacings of
    // one already taken.
    const double spacing = std::sqrt(4.0 * std::numbers::pi / o.scan_views);
    std::vector<size_t> order(out.scan.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return better(out.scan[a].mi.mi_bits, out.scan[b].mi.mi_bits);
    });
    OptimiserOptions nm;
    nm.objective = o.objective;
    nm.coarse_views = 0;
    nm.plane_views = 0;
    nm.starts = 0;
    nm.evals_per_start = 0;  // plain local searches: only the total budget
    nm.prune_rounds = 0;
    nm.polish_evals = 0;
    nm.measure_confidence = false;  // a refinement, not an answer
    nm.tol_deg = o.refine_tol_deg;
    nm.initial_step_deg = std::min(90.0, 0.5 * spacing * 180.0 / std::numbers::pi);
    for (size_t idx : order) {
      if (static_cast<int>(nm.seeds.size()) == o.refine_starts) break;
      bool near = false;
      for (const Pose& s : nm.seeds) near = near || GreatCircleAngle(s, out.scan[idx].pose) < 1.5 * spacing;
      if (!near) nm.seeds.push_back(out.scan[idx].pose);
    }
    // The seeds are evaluated again by the optimiser (deterministic engines
    // give the same value); their count is part of the budget.
    nm.max_evals = static_cast<int>(nm.seeds.size()) * (o.refine_max_evals + 1);
    VOPT_ASSIGN_OR_RETURN(auto refined, FindBestView(evaluate, nm));
    out.evaluations += refined.evaluations;
    for (const auto& v : refined.views) {
      out.max_bits = std::max(out.max_bits, v.mi.mi_bits);
      out.min_bits = std::min(out.min_bits, v.mi.mi_bits);
    }
    if (better(refined.best.mi.mi_bits, out.best.mi.mi_bits)) out.best = refined.best;
  }
  out.best.pose = CanonicalPose(out.best.pose);
  out.best_pose = out.best.pose;
  out.best_bits = out.best.mi.mi_bits;
  return out;
}

Regret ComputeRegret(const ReferenceResult& ref, Pose returned, double returned_bits,
                     Objective objective) {
  Regret r;
  r.bits = objective == Objective::kMaximize ? ref.best_bits - returned_bits
                                             : returned_bits - ref.best_bits;
  const double range = ref.range_bits();
  if (range > 0.0) {
    r.fraction = r.bits / range;
  } else {
    r.fraction = r.bits > 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
  }
  r.angle_deg = GreatCircleAngle(CanonicalPose(returned), ref.best_pose) * 180.0 / std::numbers::pi;
  return r;
}

ViewConfig SettingReferenceConfig(const ViewConfig& query, const ReferenceOptions& o) {
  ViewConfig c = query;
  c.camera.width = o.setting_width;
  c.camera.height = o.setting_height;
  c.metric.step_factor = o.setting_step_factor;
  return c;
}

StatusOr<SettingError> MeasureSettingError(const BatchEvaluator& setting_evaluate, Pose returned,
                                           const ReferenceOptions& o) {
  SettingError out;
  auto scan = ReferenceScan(setting_evaluate, o);
  if (!scan.ok()) return scan.status().WithContext("setting reference scan");
  out.reference = std::move(scan).value();
  const Pose one[] = {returned};
  VOPT_ASSIGN_OR_RETURN(auto at, setting_evaluate(one));
  if (at.size() != 1) return Internal("setting reference: " + std::to_string(at.size()) + " views for 1 pose");
  out.returned_bits = at[0].mi.mi_bits;
  out.regret = ComputeRegret(out.reference, returned, out.returned_bits, o.objective);
  return out;
}

}  // namespace vopt::engine
