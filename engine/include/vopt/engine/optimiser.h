// docs/spec.md §6: Nelder-Mead over the unconstrained (theta, phi) plane, from one or
// more starts, with every step's candidates evaluated in one batch.
#pragma once

#include <functional>
#include <span>
#include <vector>

#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

struct OptimiserOptions {
  Objective objective = Objective::kMaximize;
  // Starts from the best views of a coarse Fibonacci scan (0 views: no scan).
  // One start is the "balanced" preset, the default since the accuracy study
  // (docs/accuracy) found it better than three on both time and regret.
  int coarse_views = 32;
  int starts = 1;
  // Extra starts: a given pose and/or the previous best pose (warm start).
  std::vector<Pose> seeds;
  int max_evals = 100;          // every evaluation counts, the scan's too
  double tol_deg = 0.5;         // simplex span, great-circle
  double initial_step_deg = 0;  // 0: half the coarse scan's spacing (or 10 deg without a scan)
  // Evaluate a reflection's possible follow-ups (expansion, both
  // contractions) in the reflection's batch: fewer, wider batches, the same
  // search. The result is identical either way (the follow-ups never used are
  // not counted, recorded or budgeted); worth it where a batch of four views
  // costs little more than one (a GPU), not on the CPU.
  bool speculate = false;
};

// Evaluates a batch of poses; results in order.
using BatchEvaluator = std::function<StatusOr<std::vector<ViewResult>>(std::span<const Pose>)>;

struct BestViewResult {
  Pose pose;                    // canonical
  ViewResult best;              // the best evaluated view
  int evaluations = 0;
  int speculative_unused = 0;   // extra evaluations of speculate = true never used
  int batches = 0;              // evaluator calls
  int starts = 0;               // Nelder-Mead runs
  bool converged = false;       // the best view's run met tol
  std::vector<ViewResult> views;  // every evaluation, in order
  std::vector<int> start_of_view;  // per view: -1 scan, else the start it belongs to
};

// Preconditions: max_evals >= 1, tol_deg > 0, starts >= 0, coarse_views >= 0,
// and at least one start (a seed or coarse_views >= 1 with starts >= 1).
Status ValidateOptimiserOptions(const OptimiserOptions& options);

StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate,
                                      const OptimiserOptions& options);

}  // namespace vopt::engine
