// Helpers of the search tests (optimiser_test, search_strategy_test): the
// pre-issue-12 options, analytic landscapes as evaluators, and a recorder of
// every call's poses.
#pragma once

#include <cmath>
#include <functional>
#include <numbers>
#include <span>
#include <vector>

#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"

namespace vopt::optimiser_testing {

using namespace engine;
inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = kPi / 180.0;

// The options of the search before issue 12 (one start from F(32), 68
// Nelder-Mead evaluations, no per-start cap, pruning or polish).
inline OptimiserOptions OldDefault() {
  OptimiserOptions o;
  o.coarse_views = 32;
  o.plane_views = 0;
  o.scan_width = o.scan_height = 0;
  o.starts = 1;
  o.max_evals = 68;
  o.evals_per_start = 0;
  o.prune_rounds = 0;
  o.polish_evals = 0;
  o.basin_sep_deg = 0;
  o.tol_deg = 0.5;
  return o;
}

// The views of `poses` with f as their MI.
inline std::vector<ViewResult> LandscapeViews(std::span<const Pose> poses, const std::function<double(Pose)>& f) {
  std::vector<ViewResult> out;
  for (const Pose& p : poses) {
    ViewResult r;
    r.pose = CanonicalPose(p);
    r.mi.mi_bits = f(p);
    out.push_back(r);
  }
  return out;
}

// metric = cos(angle to a target direction): one maximum, at the target.
inline BatchEvaluator Bump(Pose target, int* calls = nullptr) {
  return [=](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    if (calls) ++*calls;
    return LandscapeViews(poses, [&](Pose p) { return std::cos(GreatCircleAngle(p, target)); });
  };
}

// A bumpy landscape: a broad maximum plus ripples, so searches expand,
// contract and shrink.
inline double Ripples_f(Pose p) {
  const double a = GreatCircleAngle(p, {0.8, 0.4}), b = GreatCircleAngle(p, {-2.0, -0.7});
  return std::cos(a) + 0.3 * std::cos(7.0 * b) + 0.1 * std::sin(5.0 * p.theta);
}

// Ripples_f as an evaluator that counts its calls and views.
inline BatchEvaluator Ripples(int* calls, int* views) {
  return [=](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    ++*calls;
    *views += static_cast<int>(poses.size());
    return LandscapeViews(poses, Ripples_f);
  };
}

// Records every call's poses.
struct Recorder {
  std::vector<std::vector<Pose>> calls;
  std::function<double(Pose)> f;
  BatchEvaluator Evaluator() {
    return [this](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
      calls.emplace_back(poses.begin(), poses.end());
      return LandscapeViews(poses, f);
    };
  }
};

}  // namespace vopt::optimiser_testing
